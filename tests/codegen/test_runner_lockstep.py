"""Lockstep hardware-in-the-loop: the runner's ``--lockstep`` against ``virtual-hw --lockstep``.

The runner and the stage advance one sample per command, whatever the wall
clock: at the design rate, with the stage's RK4 step ``Ts`` and an RK4
scenario, they reproduce ``servogantry.simulate`` (a gantry's
``simulate_gantry``, each axis by its own runner and stage) sample by sample
(tolerances: the logged position 1e-9 m, the command 1e-6 V; they agree bit
for bit here); so does the Python loop, ``servogantry realtime --lockstep``.
No timing assertion: a loaded machine changes nothing but the
wall time. Loopback only; timeouts bound waits only.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from servogantry.cli.lockstep import build_lockstep, run_lockstep, simulate_reference
from servogantry.models.base import ParameterError
from servogantry.realtime import VirtualStage
from servogantry.realtime import protocol as wire
from servogantry.realtime.virtual_hw import VirtualHardwareServer
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import LOOPBACK

#: Reference length [s] (10 000 samples at the design rate of 10 kHz; past t = 0.5 s, where
#: the rounding of k Ts grows beyond 1e-12 Ts: lockstep integrates exactly Ts all the same).
DURATION = 1.0
#: The supervisor out of the way: its rate limit would shape the simulator's commands.
SUPERVISOR = "supervisor:\n  rate_max: 1.0e9\n"
#: Bound of every wait for a packet [s] (never a timing assertion).
WAIT = 10.0


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory) -> dict[str, Path]:
    """``sine`` and ``circle`` with RK4 (the stage's integrator), as YAML files."""
    folder = tmp_path_factory.mktemp("lockstep-scenarios")
    files = {}
    for name in ("sine", "circle"):
        sc = load_scenario(name).replace(name=f"{name}-lockstep", duration=1.0,
                                         integrator=Integrator(method="rk4"))  # fmt: skip
        files[name] = folder / f"{name}.yaml"
        files[name].write_text(sc.to_yaml() + SUPERVISOR)
    return files


@pytest.fixture(scope="module")
def built(scenarios, tmp_path_factory):
    """Lockstep builds by (controller, scenario, axis), built once."""
    cache = {}

    def get(controller: str, scenario: str, axis: str = "x"):
        key = (controller, scenario, axis)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"lockstep-{controller}-{scenario}-{axis}")
            cache[key] = build_lockstep(controller, scenarios[scenario], out, DURATION, axis)
        return cache[key]

    return get


def _assert_reproduces(build, run) -> None:
    ref = simulate_reference(build)
    n = round(DURATION * build.rate)
    assert run.summary["status"] == "finished" and run.summary["lockstep"] is True
    assert len(run.log) == len(ref) == n
    np.testing.assert_array_equal(run.log["tick"].to_numpy(), np.arange(n))
    np.testing.assert_array_equal(run.log["hw_seq"].to_numpy(), np.arange(n))  # no stale sample
    dy = np.max(np.abs(run.log["position"].to_numpy() - ref["measured_position"].to_numpy()))
    du = np.max(np.abs(run.log["command"].to_numpy() - ref["command"].to_numpy()))
    assert dy <= 1e-9 and du <= 1e-6, (dy, du)
    assert np.ptp(ref["measured_position"]) > 1e-4  # the stage did move


@pytest.mark.parametrize(
    ("controller", "scenario", "axis"),
    [("pid", "sine", "x"), ("asmc", "sine", "x"), ("pid", "circle", "x"), ("pid", "circle", "y")],
)
def test_lockstep_reproduces_the_simulator(built, tmp_path, controller, scenario, axis):
    build = built(controller, scenario, axis)
    run = run_lockstep(build, tmp_path / "run.bin")
    _assert_reproduces(build, run)
    assert run.stage["samples"] == len(run.log) + 4  # and the three disabling commands'


def test_lockstep_under_load_is_still_exact(built, tmp_path):
    build = built("pid", "sine")
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        run = run_lockstep(build, tmp_path / "run.bin")
    finally:
        for proc in spinners:
            proc.kill()
            proc.wait()
    _assert_reproduces(build, run)


def test_the_python_stage_in_lockstep_reproduces_the_simulator(built, tmp_path):
    build = built("pid", "circle", "y")
    _assert_reproduces(build, run_lockstep(build, tmp_path / "run.bin", backend="python"))


# --- the protocol in lockstep ---------------------------------------------------------------------


class _CStage:
    """The C stage program on a loopback socket (``lockstep`` or on its clock)."""

    def __init__(self, program: Path, rate: float, lockstep: bool) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((LOOPBACK, 0))
        self.address = sock.getsockname()
        mode = ["--lockstep"] if lockstep else []
        args = [str(program), "--fd", str(sock.fileno()), "--rate", repr(rate), "--duration",
                "120", "--session-timeout", "30", *mode]  # fmt: skip
        self.proc = subprocess.Popen(args, pass_fds=(sock.fileno(),), stdout=subprocess.PIPE,
                                     text=True)  # fmt: skip
        sock.close()

    def stop(self) -> str:
        self.proc.terminate()
        return self.proc.communicate(timeout=WAIT)[0]


class _PyStage:
    """:class:`VirtualHardwareServer` in a thread (``lockstep`` or on its clock)."""

    def __init__(self, stage: VirtualStage, rate: float, lockstep: bool) -> None:
        import threading

        self.server = VirtualHardwareServer(stage, host=LOOPBACK, port=0, rate=rate,
                                            lockstep=lockstep, session_timeout=30.0)  # fmt: skip
        self.address = self.server.address
        self.thread = threading.Thread(target=self.server.serve, kwargs={"duration": 120.0},
                                       daemon=True)  # fmt: skip
        self.thread.start()

    def stop(self) -> dict:
        self.server.stop()
        self.thread.join(WAIT)
        self.server.close()
        return self.server.stats()


def _stage(backend, build, lockstep=True):
    if backend == "c":
        return _CStage(build.stage_program, build.rate, lockstep)
    return _PyStage(build.stage(), build.rate, lockstep)


def _recv(sock: socket.socket) -> tuple:
    return wire.decode(sock.recv(2048))


@pytest.mark.parametrize("backend", ["c", "python"])
def test_lockstep_protocol(built, backend):
    build = built("pid", "sine")
    T = 1.0 / build.rate
    stage = _stage(backend, build)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    sock.settimeout(WAIT)
    try:
        sock.sendto(wire.encode_hello(), stage.address)
        both = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP
        assert _recv(sock) == (wire.POSITION, 0, 0.0, 0.0, 0.0, wire.FLAG_LOCKSTEP)
        time.sleep(0.05)  # no sample clock: nothing more until a command
        sock.settimeout(0.05)
        with pytest.raises(TimeoutError):
            sock.recv(2048)
        sock.settimeout(WAIT)
        # a command without the flag: REFUSE_MODE, the stage does not advance
        sock.sendto(wire.encode_command(0, 0.0, 1.0, wire.FLAG_ENABLED), stage.address)
        kind, code, _, message = _recv(sock)
        assert (kind, code) == (wire.REFUSE, wire.REFUSE_MODE)
        assert "LOCKSTEP flag" in wire.refuse_message(message)
        answers = []
        for k, u in enumerate((2.0, -1.0, 0.5)):
            sock.sendto(wire.encode_command(k, 0.0, u, both), stage.address)
            answers.append(_recv(sock))
            assert answers[-1][:3] == (wire.POSITION, k + 1, (k + 1) * T)
            assert answers[-1][4:] == (u, both)  # held over the period just ended
        q = build.scenario.sensor.resolution
        assert all(abs(a[3] / q - round(a[3] / q)) < 1e-6 for a in answers)  # quantised
        # command 2 again (as if its answer were lost): the same answer, no advance
        sock.sendto(wire.encode_command(2, 0.0, 0.5, both), stage.address)
        assert _recv(sock) == answers[-1]
        sock.sendto(wire.encode_command(7, 0.0, 0.5, both), stage.address)  # out of order
        sock.sendto(wire.encode_command(3, 0.0, 0.0, wire.FLAG_LOCKSTEP), stage.address)
        assert _recv(sock)[:2] == (wire.POSITION, 4)
        sock.sendto(wire.encode_hello(wire.BYE), stage.address)
    finally:
        sock.close()
        stats = stage.stop()
    if backend == "c":
        assert '"positions_resent": 1' in stats and '"commands_out_of_order": 1' in stats
    else:
        assert stats["positions_resent"] == 1 and stats["commands_out_of_order"] == 1


@pytest.mark.parametrize("backend", ["c", "python"])
def test_a_free_running_stage_refuses_a_lockstep_command(built, backend):
    build = built("pid", "sine")
    stage = _stage(backend, build, lockstep=False)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    sock.settimeout(WAIT)
    try:
        sock.sendto(wire.encode_hello(), stage.address)
        assert _recv(sock)[-1] & wire.FLAG_LOCKSTEP == 0
        flags = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP
        sock.sendto(wire.encode_command(0, 0.0, 1.0, flags), stage.address)
        while (fields := _recv(sock))[0] != wire.REFUSE:
            pass
        assert fields[1] == wire.REFUSE_MODE and "--lockstep" in wire.refuse_message(fields[3])
        sock.sendto(wire.encode_hello(wire.BYE), stage.address)
    finally:
        sock.close()
        stage.stop()


@pytest.mark.parametrize("lockstep_runner", [True, False])
def test_the_runner_refuses_a_stage_of_the_other_mode(built, lockstep_runner):
    build = built("pid", "sine")
    stage = _CStage(build.stage_program, build.rate, lockstep=not lockstep_runner)
    try:
        proc = subprocess.run([str(build.runner), "--hw", "udp://{}:{}".format(*stage.address),
                               *(["--lockstep"] if lockstep_runner else
                                 ["--platform-check", "0"])],  # the mode, not the platform
                              capture_output=True, text=True, timeout=60)  # fmt: skip
    finally:
        stage.stop()
    assert proc.returncode == 2, proc.stdout + proc.stderr
    words = "is not in lockstep" if lockstep_runner else "is in lockstep"
    assert words in proc.stderr and "--lockstep" in proc.stderr


# --- one axis of a gantry -------------------------------------------------------------------------


def test_the_stage_of_a_gantry_axis():
    circle = load_scenario("circle")
    x, y = VirtualStage(circle, axis="x"), VirtualStage(circle, axis="y")
    start = circle.trajectory.sample(np.zeros(1))[0, :, 0]
    assert (x.initial_state[0], y.initial_state[0]) == tuple(start)  # the path's start
    assert x.ap[0] == circle.axis.M and y.ap[0] == circle.axis_y.M
    assert y.sensor == circle.sensor_y
    for scenario, axis, words in (
        (circle, None, "choose it (--axis x|y)"),
        (load_scenario("sine"), "y", "has one axis"),
        (circle.replace(coupling={"xy": 0.1, "yx": 0.1}, integrator=Integrator(method="rk4")),
         "x", "cannot reproduce the coupled gantry"),
    ):  # fmt: skip
        with pytest.raises(ParameterError, match=words.replace("(", r"\(").replace(")", r"\)")):
            VirtualStage(scenario, axis=axis)


def test_lockstep_refuses_network_faults():
    from servogantry.realtime.faults import FaultSchedule, parse_fault

    schedule = FaultSchedule(faults=(parse_fault("loss:0.5@0"),))
    with pytest.raises(ParameterError, match="loss faults"):
        VirtualHardwareServer(VirtualStage(load_scenario("sine")), lockstep=True, faults=schedule)


# --- the Python loop in lockstep ------------------------------------------------------------------


def test_the_python_loop_in_lockstep_reproduces_the_simulator(built, scenarios, tmp_path):
    import pandas as pd
    from typer.testing import CliRunner

    from servogantry.cli.main import app

    build = built("pid", "sine")
    stage = _CStage(build.stage_program, build.rate, lockstep=True)
    log = tmp_path / "loop.parquet"
    try:
        result = CliRunner().invoke(app, [
            "realtime", str(scenarios["sine"]), "--hw", "udp://{}:{}".format(*stage.address),
            "--rate", repr(build.rate), "--duration", repr(DURATION), "--lockstep", "--log",
            str(log), "--json",
        ])  # fmt: skip
    finally:
        stage.stop()
    assert result.exit_code == 0, result.output
    frame = pd.read_parquet(log)
    ref = simulate_reference(build)
    assert len(frame) == len(ref) == round(DURATION * build.rate)
    np.testing.assert_array_equal(frame["hw_seq"].to_numpy(), np.arange(len(ref)))
    dy = np.max(np.abs(frame["position"].to_numpy() - ref["measured_position"].to_numpy()))
    du = np.max(np.abs(frame["command"].to_numpy() - ref["command"].to_numpy()))
    assert dy <= 1e-9 and du <= 1e-6, (dy, du)


@pytest.mark.parametrize("lockstep_client", [True, False])
def test_the_python_client_refuses_hardware_of_the_other_mode(built, lockstep_client):
    from servogantry.realtime.hardware import HardwareError, UdpHardware
    from servogantry.realtime.lockstep_hw import LockstepUdpHardware

    build = built("pid", "sine")
    stage = _CStage(build.stage_program, build.rate, lockstep=not lockstep_client)
    host, port = stage.address
    hw = LockstepUdpHardware(host, port, 1.0 / build.rate) if lockstep_client else (
        UdpHardware(host, port))  # fmt: skip
    try:
        words = "is not in lockstep" if lockstep_client else "is in lockstep"
        with pytest.raises(HardwareError, match=words):
            hw.open()
    finally:
        stage.stop()
