"""``servogantry virtual-hw --backend c``: the virtual stage generated in C.

Checked: the generated C builds warning-free (``-Werror``); its deterministic
replay mode gives the positions of the Python :class:`VirtualStage` for the
same command sequence; protocol version 2 on loopback (sessions, REFUSE busy
and version, ENABLE, ``u_applied``, the command watchdog, a new session from
the initial state); clear CLI errors; the Python real-time loop against it.
Loopback only; no timing assertions (shared cores): timeouts bound waits only.
"""

from __future__ import annotations

import itertools
import json
import re
import socket
import subprocess
import time

import numpy as np
import pytest
from rt_helpers import LOOPBACK, STALL_TRIPS, Process, run_pid_loop
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.codegen import stage as c_stage
from servogantry.codegen.build import STRICT_FLAGS
from servogantry.codegen.wire import WIRE_HEADER, wire_header
from servogantry.models.friction import LuGre, Stribeck
from servogantry.models.parameters import Disturbance
from servogantry.realtime import (
    LoopStatus,
    VirtualStage,
    load_supervised_scenario,
)
from servogantry.realtime import protocol as wire
from servogantry.realtime.virtual_hw import c_backend

#: Generous bound of every wait for a packet [s] (never a timing assertion).
WAIT = 10.0


@pytest.fixture(scope="module")
def sine():
    return load_supervised_scenario("sine")[0]


def _build(stage, out):
    """The CLI's composition: the realtime side's values, the codegen side's build."""
    return c_stage.build_stage(**c_backend.c_stage_values(stage), out=out)


@pytest.fixture(scope="module")
def program(sine, tmp_path_factory):
    return _build(VirtualStage(sine), tmp_path_factory.mktemp("c_stage"))


# --- build ----------------------------------------------------------------------------------------


def test_generated_c_builds_warning_free(program):
    source = program.parent / c_stage.SOURCE_NAME
    proc = subprocess.run(
        ["gcc", *STRICT_FLAGS, *c_stage.C_FLAGS, "-fsyntax-only", str(source)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    text = source.read_text()
    assert "plant_friction_state_rate" in text  # the friction translated from numba
    assert "clock_nanosleep" in text and "TIMER_ABSTIME" in text
    # the wire format's C, shared with the runner, written beside the source
    assert (program.parent / WIRE_HEADER).read_text() == wire_header()
    assert f'#include "{WIRE_HEADER}"' in text


def test_a_change_of_the_wire_header_rebuilds_the_stage(sine, tmp_path, monkeypatch):
    values = c_backend.c_stage_values(VirtualStage(sine))
    exe = c_stage.build_stage(**values, out=tmp_path)
    stamp = tmp_path / f"{c_stage.PROGRAM_NAME}.sha256"
    first = stamp.read_text()
    changed = wire_header() + "/* changed */\n"
    monkeypatch.setattr(c_stage.generator, "wire_header", lambda: changed)
    assert c_stage.build_stage(**values, out=tmp_path) == exe
    assert stamp.read_text() != first  # another cache key: built again
    assert (tmp_path / WIRE_HEADER).read_text() == changed


def test_plant_c_is_shared_with_the_fmu():
    from servogantry.codegen.fmu import plant_model
    from servogantry.codegen.plant_c import plant_c

    assert plant_c("input") in plant_model().c_model


# --- numerics: replay mode against VirtualStage ---------------------------------------------------


def _events(seed: int, n: int = 1500, period: float = 5e-4):
    """Samples on a grid; commands at random instants between them (some disabled)."""
    rng = np.random.default_rng(seed)
    events = []
    for k in range(n):
        events.append(("S", k * period))
        if rng.random() < 0.6:
            t = (k + 0.999 * rng.random()) * period
            events.append(("C", t, float(rng.normal(0.0, 3.0)), int(rng.random() < 0.9)))
    return events


def _replay(program, events) -> np.ndarray:
    lines = [f"C {e[1]!r} {e[2]!r} {e[3]}" if e[0] == "C" else f"S {e[1]!r}" for e in events]
    out = subprocess.run([str(program), "--replay", "--command-timeout", "0"],
                         input="\n".join(lines) + "\n", capture_output=True, text=True,
                         check=True, timeout=60).stdout  # fmt: skip
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def _python(stage: VirtualStage, events) -> np.ndarray:
    rows = []
    for e in events:
        stage.advance(e[1])
        if e[0] == "C":
            stage.apply(e[2] if e[3] else 0.0)
        else:
            rows.append((e[1], stage.measure(), stage.u_applied, *stage.x))
    return np.array(rows)


def _variant(sine):
    """Static friction, steps and ripple: the general right-hand side, not LuGre + sines."""
    dist = Disturbance(step_times=(0.1, 0.4), step_forces=(0.5, -1.0), ripple_amplitude=0.3,
                       ripple_period=2e-3, ripple_phase=0.2)  # fmt: skip
    return sine.model_copy(update={"friction": Stribeck(), "disturbance": dist})


#: Direction-dependent levels and an offset (LuGre: the specialised right-hand side).
ASYMMETRIC = {"Fc": 1.0, "Fs": 1.5, "sigma2": 0.4, "F0": 0.3, "Fc_neg": 0.7, "Fs_neg": 1.1,
              "sigma2_neg": 0.8}  # fmt: skip


def _asymmetric(sine, which):
    """The sine scenario with an asymmetric LuGre plus offset, or the static variant's
    general right-hand side with an asymmetric Stribeck plus offset."""
    if which == "asymmetric-offset":
        return sine.model_copy(update={"friction": LuGre(**ASYMMETRIC)})
    return _variant(sine).model_copy(update={"friction": Stribeck(**ASYMMETRIC)})


VARIANTS = ["sine", "static-friction-steps-ripple", "asymmetric-offset",
            "asymmetric-offset-static"]  # fmt: skip


@pytest.mark.parametrize("which", VARIANTS)
def test_replay_matches_the_python_stage(sine, program, tmp_path, which):
    # The C performs the float64 operations of the numba kernels in the same order
    # (-ffp-contract=off, numba without fastmath, exp and sin from the same libm): the
    # result is bit-exact here; the assertion allows 1e-12 relative for another libm.
    if which == "sine":
        sc = sine
    elif which == "static-friction-steps-ripple":
        sc = _variant(sine)
    else:
        sc = _asymmetric(sine, which)
    exe = program if which == "sine" else _build(VirtualStage(sc), tmp_path)
    events = _events(seed={"sine": 3}.get(which, 4))
    c = _replay(exe, events)
    py = _python(VirtualStage(sc), events)
    assert c.shape == (len(py), 8)
    np.testing.assert_array_equal(c[:, 0], py[:, 0])  # sample instants
    np.testing.assert_array_equal(c[:, 2], py[:, 2])  # u_applied (clipped, disabled = 0)
    np.testing.assert_allclose(c[:, 3:6], py[:, 3:6], rtol=1e-12, atol=1e-18)
    # the encoder: the same quantisation (a 1e-12 difference may flip one count at most)
    assert np.max(np.abs(c[:, 1] - py[:, 1])) <= 1.0001 * sc.sensor.resolution
    assert np.ptp(py[:, 3]) > 100 * sc.sensor.resolution  # the stage did move
    if which.startswith("asymmetric"):
        # both directions' levels are exercised, and the printed friction force is the
        # model's: eq. (5) (or the static map) with the levels of the direction, plus F0
        v, z = c[:, 4], c[:, 5]
        assert v.max() > 1e-3 and v.min() < -1e-3
        neg = v < 0.0
        fc = np.where(neg, ASYMMETRIC["Fc_neg"], ASYMMETRIC["Fc"])
        fs = np.where(neg, ASYMMETRIC["Fs_neg"], ASYMMETRIC["Fs"])
        s2 = np.where(neg, ASYMMETRIC["sigma2_neg"], ASYMMETRIC["sigma2"])
        f = sc.friction
        g = fc + (fs - fc) * np.exp(-((v / f.vs) ** 2))
        if f.is_dynamic:
            zdot = v - f.sigma0 * np.abs(v) / g * z
            ff = f.beta0 * z + f.beta1 * zdot + s2 * v + ASYMMETRIC["F0"]
        else:
            ff = g * np.sign(v) + s2 * v + ASYMMETRIC["F0"]
        np.testing.assert_allclose(c[:, 7], ff, rtol=1e-9, atol=1e-9)


def test_the_gantry_stage_replays_both_axes_as_their_python_stages(tmp_path):
    # one program for both axes of circle (uncoupled): each axis as its own VirtualStage,
    # the commands of one event for both (the same instants); tolerance as above
    circle = load_supervised_scenario("circle")[0]
    exe = c_stage.build_stage(**c_backend.c_gantry_values(circle), out=tmp_path)
    events = _events(seed=5, n=800)
    lines = [f"C {e[1]!r} {e[2]!r} {-0.5 * e[2]!r} {e[3]}" if e[0] == "C" else f"S {e[1]!r}"
             for e in events]  # fmt: skip
    out = subprocess.run([str(exe), "--replay", "--command-timeout", "0"],
                         input="\n".join(lines) + "\n", capture_output=True, text=True,
                         check=True, timeout=60).stdout  # fmt: skip
    c = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    assert c.shape == (800, 14)  # t, (y u x1 x2 z) per axis, enabled, friction per axis
    for i, (axis, gain) in enumerate((("x", 1.0), ("y", -0.5))):
        scaled = [e if e[0] == "S" else (*e[:2], gain * e[2], e[3]) for e in events]
        py = _python(VirtualStage(circle, axis=axis), scaled)
        cols = c[:, 1 + 5 * i : 6 + 5 * i]
        np.testing.assert_array_equal(cols[:, 1], py[:, 2])  # u_applied
        np.testing.assert_allclose(cols[:, 2:5], py[:, 3:6], rtol=1e-12, atol=1e-18)
        assert np.max(np.abs(cols[:, 0] - py[:, 1])) <= 1.0001 * circle.sensor.resolution
        assert np.ptp(py[:, 3]) > 100 * circle.sensor.resolution  # the axis did move


# --- protocol on loopback -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def c_server(tmp_path_factory):
    out = tmp_path_factory.mktemp("c_cli")
    proc = Process(["virtual-hw", "--host", LOOPBACK, "--port", "0", "--backend", "c",
                    "--out", str(out), "--session-timeout", "2"])  # fmt: skip
    try:
        m = proc.wait_for(r"listening on udp://127\.0\.0\.1:(\d+) .*backend c")
        yield proc, (LOOPBACK, int(m.group(1)))
    finally:
        proc.stop()


def _client() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    sock.settimeout(WAIT)
    return sock


def _recv(sock: socket.socket, kind: int) -> tuple:
    """The next packet of type ``kind`` (others skipped), within WAIT."""
    end = time.monotonic() + WAIT
    while time.monotonic() < end:
        fields = wire.decode(sock.recv(2048))
        if fields[0] == kind:
            return fields
    raise AssertionError(f"no packet of type {kind} within {WAIT} s")


def _until(sock: socket.socket, address, check, command=None) -> tuple:
    """POSITION packets until ``check(fields)``; sends ``command(i)`` (packet bytes) between."""
    end = time.monotonic() + WAIT
    i = 0
    while time.monotonic() < end:
        if command is not None:
            sock.sendto(command(i), address)
            i += 1
        fields = _recv(sock, wire.POSITION)
        if check(fields):
            return fields
    raise AssertionError(f"condition not met within {WAIT} s")


def _hello(address) -> tuple[socket.socket, list[tuple]]:
    sock = _client()
    sock.sendto(wire.encode_hello(), address)
    return sock, [_recv(sock, wire.POSITION) for _ in range(20)]


def _bye(sock, address) -> None:
    sock.sendto(wire.encode_hello(wire.BYE), address)
    sock.close()


def test_protocol_sessions_refusals_and_commands(c_server, sine):
    proc, address = c_server
    a, first = _hello(address)
    seqs = [f[1] for f in first]
    assert seqs[0] == 0 and all(b > s for s, b in itertools.pairwise(seqs))
    _, _, t_sample, position, u_applied, flags = first[0]
    assert (t_sample, position, u_applied, flags) == (0.0, 0.0, 0.0, 0)
    assert all(f[2] < g[2] for f, g in itertools.pairwise(first))  # t_sample rises

    b = _client()  # another client while A's session is active: REFUSE busy
    for packet in (wire.encode_hello(), wire.encode_command(0, 0.0, 1.0, wire.FLAG_ENABLED)):
        b.sendto(packet, address)
        _, code, version, message = _recv(b, wire.REFUSE)
        assert (code, version) == (wire.REFUSE_BUSY, wire.VERSION)
        assert "busy" in wire.refuse_message(message)
    b.sendto(b"SG\x01" + bytes([wire.HELLO]) + bytes(8), address)  # version 1
    _, code, version, message = _recv(b, wire.REFUSE)
    assert (code, version) == (wire.REFUSE_VERSION, wire.VERSION)
    assert "version 1 not supported" in wire.refuse_message(message)

    # COMMAND with ENABLE: the amplifier applies it and the stage moves
    def command(u):
        return lambda i: wire.encode_command(i, 0.0, u, wire.FLAG_ENABLED)

    moved = _until(a, address, lambda f: f[4] == 1.0 and f[5] == 1 and f[3] > 1e-5, command(1.0))
    assert moved[3] > 1e-5
    clipped = _until(a, address, lambda f: f[4] == sine.axis.u_max, command(1e9))
    assert clipped[5] == wire.FLAG_ENABLED
    # ENABLE clear: switched off, u_applied 0
    seq0 = 10**6
    off = _until(a, address, lambda f: f[5] == 0,
                 lambda i: wire.encode_command(seq0 + i, 0.0, 1.0, 0))  # fmt: skip
    assert off[4] == 0.0
    # silence after an enabled command: the drive's watchdog switches the amplifier off
    a.sendto(wire.encode_command(2 * seq0, 0.0, 1.0, wire.FLAG_ENABLED), address)
    _until(a, address, lambda f: f[5] == 1)
    tripped = _until(a, address, lambda f: f[5] == 0)
    assert tripped[4] == 0.0

    # BYE: the next client starts a fresh session from the initial state
    _bye(a, address)
    c, fresh = _hello(address)
    assert fresh[0][1:] == (0, 0.0, 0.0, 0.0, 0)
    # the session of a silent client expires (2 s): another may then take over
    d = _client()
    end = time.monotonic() + WAIT + 5.0
    while True:
        d.sendto(wire.encode_hello(), address)
        fields = wire.decode(d.recv(2048))
        if fields[0] == wire.POSITION:
            break
        assert time.monotonic() < end, "the silent session never expired"
        time.sleep(0.3)
    assert fields[1] == 0 and fields[3] == 0.0
    _bye(d, address)
    c.close()
    b.close()
    # a COMMAND without a session is refused
    e = _client()
    e.sendto(wire.encode_command(0, 0.0, 1.0, wire.FLAG_ENABLED), address)
    assert "no session" in wire.refuse_message(_recv(e, wire.REFUSE)[3])
    e.close()

    proc.popen.send_signal(2)  # Ctrl-C: a clean stop with the counters
    assert proc.finish(timeout=30) == 0, proc.stderr
    stats = re.search(r"virtual-hw stopped: (\{.*\})", proc.stdout)
    assert stats, proc.stdout
    counts = json.loads(stats.group(1))
    assert counts["backend"] == "c" and counts["clients"] == 3
    assert counts["clients_refused"] >= 2 and counts["watchdog_trips"] >= 1
    assert counts["packets_wrong_version"] == 1 and counts["sessions_expired"] == 1


# --- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--backend", "c", "--fault", "stale@1"], "--backend c injects no faults"),
        (["--backend", "rust"], "--backend = 'rust': must be one of python, c"),
        (["--out", "x"], "--out is the build folder of --backend c"),
        (["--scenario", "circle"], "or --backend c for both"),  # the Python stage: one axis
    ],
)
def test_cli_errors(args, words):
    res = CliRunner().invoke(app, ["virtual-hw", "--host", LOOPBACK, "--port", "0", *args],
                             terminal_width=200)  # fmt: skip
    assert res.exit_code == 2, res.output
    assert words in flat(res.output)


def test_encoder_noise_is_refused(tmp_path):
    path = tmp_path / "noisy.yaml"
    path.write_text("sensor: {noise_rms: 1.0e-8}\n")
    res = CliRunner().invoke(app, ["virtual-hw", "--host", LOOPBACK, "--port", "0",
                                   "--backend", "c", "--scenario", str(path)],
                             terminal_width=200)  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "no encoder noise" in flat(res.output)


# --- end to end: the Python real-time loop against the C stage ------------------------------------


def test_realtime_loop_against_the_c_stage(program, sine):
    stage = subprocess.Popen([str(program), "--host", LOOPBACK, "--port", "0", "--rate", "2000",
                              "--exit-on-bye", "--duration", "60"],
                             stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        line = stage.stdout.readline()
        port = int(re.search(r"udp://127\.0\.0\.1:(\d+)", line).group(1))
        n = 1500
        r = run_pid_loop(port, sine, n, 1000.0)  # its BYE: the stage exits
        assert stage.wait(timeout=30) == 0
    finally:
        if stage.poll() is None:
            stage.kill()
            stage.wait()
    summary = r.summary()
    np.testing.assert_array_equal(r.log["seq"], np.arange(r.samples))  # every sample logged
    assert r.hardware["packets_malformed"] == 0
    if r.status is not LoopStatus.FINISHED:
        # a late loop: a trip the machine's load explains (rt_helpers.STALL_TRIPS)
        assert summary["deadline_misses"] > 0 or summary["skipped_ticks"] > 0, summary
        assert r.supervisor.reason.name in STALL_TRIPS, r.supervisor.message
        return
    assert summary["ticks"] == n and r.samples + summary["skipped_ticks"] == n
    assert r.hardware["packets_received"] > 0.5 * n
    assert r.max_error < 1e-3  # the stage tracks the 1 mm sine
    applied = r.log["applied_command"].dropna()
    assert (applied.abs() <= sine.axis.u_max).all() and (applied != 0.0).any()
