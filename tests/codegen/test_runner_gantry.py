"""The gantry on the real-time path: one C runner and one C stage for both axes.

``servogantry codegen --runner`` of a two-axis scenario drives both axes in one
loop (protocol version 3); ``virtual-hw --backend c`` of it simulates both. In
lockstep they reproduce :func:`servogantry.simulate_gantry` on ``circle``
sample by sample (tolerances: the logged positions 1e-9 m, the commands 1e-6 V;
they agree bit for bit here), the run's ``contour_rms`` that of
``contour_metrics`` on the measured points (1e-6 relative). No timing
assertion; loopback only; timeouts bound waits only.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from servogantry.cli.codegen import build_runner
from servogantry.cli.lockstep import build_lockstep, run_lockstep, simulate_gantry_reference
from servogantry.models.base import ParameterError
from servogantry.realtime import protocol as wire
from servogantry.realtime.supervisor import SupervisorConfig, TripReason
from servogantry.simulation.contour import contour_metrics
from servogantry.simulation.engine import Integrator
from servogantry.simulation.paths.lissajous import Lissajous
from servogantry.simulation.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import LOOPBACK, Process

#: Reference length [s]: 5000 samples at the design rate of 10 kHz.
DURATION = 0.5
#: The supervisor's rate limit out of the way (it would shape the simulator's commands).
SUPERVISOR = "supervisor:\n  rate_max: 1.0e9\n"
#: Bound of every wait [s] (never a timing assertion).
WAIT = 10.0
#: Bound of a CLI process' run [s] (a cold numba cache compiles first).
STARTUP = 180.0


def _scenario_file(folder: Path, name: str, supervisor: str = SUPERVISOR, **changes) -> Path:
    rk4 = Integrator(method="rk4")
    sc = load_scenario("circle").replace(name=name, duration=DURATION, integrator=rk4, **changes)
    path = folder / f"{name}.yaml"
    path.write_text(sc.to_yaml() + supervisor)
    return path


@pytest.fixture(scope="module")
def gantry(tmp_path_factory):
    """Lockstep gantry builds (runner and C stage, both axes) by controller and variant."""
    folder = tmp_path_factory.mktemp("gantry")
    files = {
        "plain": _scenario_file(folder, "circle-gantry"),
        "coupled": _scenario_file(folder, "circle-coupled", coupling={"xy": 0.05, "yx": 0.08}),
        "tight": _scenario_file(folder, "circle-tight", SUPERVISOR + "  contour_error: 3.0e-7\n"),
        # x starts at the circle's (R, 0) = (2 mm, 0): beyond a 1.5 mm soft limit at once
        "soft": _scenario_file(folder, "circle-soft", SUPERVISOR + "  position_max: 1.5e-3\n"),
    }
    cache = {}

    def get(controller: str, variant: str = "plain"):
        key = (controller, variant)
        if key not in cache:
            out = folder / f"{controller}-{variant}"
            cache[key] = build_lockstep(controller, files[variant], out, DURATION)
        return cache[key]

    get.files = files
    return get


def _points(result) -> np.ndarray:
    return np.column_stack([result.x["measured_position"], result.y["measured_position"]])


@pytest.mark.parametrize("controller", ["pid", "asmc"])
def test_the_gantry_in_lockstep_reproduces_simulate_gantry(gantry, tmp_path, controller):
    build = gantry(controller)
    assert build.axis == "xy" and build.code.record["axes"] == 2
    run = run_lockstep(build, tmp_path / "run.bin")
    ref = simulate_gantry_reference(build)
    n = round(DURATION * build.rate)
    s = run.summary
    assert s["status"] == "finished" and s["axes"] == 2 and len(run.log) == n == len(ref.time)
    np.testing.assert_array_equal(run.log["hw_seq"].to_numpy(), np.arange(n))  # no stale sample
    for a in "xy":
        r = ref.axis(a)
        dy = np.max(np.abs(run.log[f"position_{a}"].to_numpy() - r["measured_position"]))
        du = np.max(np.abs(run.log[f"command_{a}"].to_numpy() - r["command"]))
        assert dy <= 1e-9 and du <= 1e-6, (a, dy, du)
        assert np.ptp(r["measured_position"]) > 1e-3  # the axis went round the 2 mm circle
        e = r["measured_position"] - r["reference"]  # the simulator's error, recomputed
        assert s[f"rms_error_{a}"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-6)
    metrics = contour_metrics(ref.trajectory, ref.time, _points(ref))
    assert s["contour_rms"] == pytest.approx(metrics["contour_rms"], rel=1e-6)
    assert s["contour_max"] == pytest.approx(metrics["contour_max"], rel=1e-6)
    exact = ref.trajectory.contour_error(_points(ref))  # | |p - c| - R | per sample
    np.testing.assert_allclose(run.log["contour_error"].to_numpy(), exact, rtol=0, atol=1e-12)
    ex, ey = run.log["error_x"].to_numpy(), run.log["error_y"].to_numpy()
    assert s["rms_error"] == pytest.approx(np.sqrt(np.mean(ex**2 + ey**2)), rel=1e-9)
    assert run.stage["samples"] == n + 4  # and the three disabling commands'


def test_the_coupled_gantry_stage_reproduces_the_coupled_simulator(gantry, tmp_path):
    build = gantry("pid", "coupled")
    run = run_lockstep(build, tmp_path / "run.bin")
    ref = simulate_gantry_reference(build)
    assert ref.coupling.active and run.summary["status"] == "finished"
    uncoupled = simulate_gantry_reference(gantry("pid"))
    for a in "xy":
        logged = run.log[f"position_{a}"].to_numpy()
        assert np.max(np.abs(logged - ref.axis(a)["measured_position"])) <= 1e-9
        assert np.max(np.abs(run.log[f"command_{a}"].to_numpy() - ref.axis(a)["command"])) <= 1e-6
    # the coupling matters: without it the commands differ by far more than the tolerance
    assert np.max(np.abs(ref.x["command"] - uncoupled.x["command"])) > 1e-3


def test_a_contour_error_beyond_the_limit_trips_both_axes(gantry, tmp_path):
    build = gantry("pid", "tight")
    assert build.code.record["contour_error"] == 3.0e-7
    run = run_lockstep(build, tmp_path / "run.bin")
    s = run.summary
    assert s["status"] == "tripped" and s["trip_reason"] == "CONTOUR_ERROR"
    assert s["trip_axis"] == "xy" and "contour" in s["trip_message"]
    contour = run.log["contour_error"].to_numpy()
    k = int(np.argmax(contour > 3.0e-7))  # the first sample beyond the limit
    assert contour[k] > 3.0e-7 and np.all(contour[:k] <= 3.0e-7)
    assert s["trip_time"] == pytest.approx(k / build.rate, abs=1e-12)
    tripped = run.log["tripped"].to_numpy()
    assert np.all(tripped[:k] == 0) and np.all(tripped[k:] == 1)
    reasons = run.log["trip_reason"].to_numpy()[k:]
    assert np.all(reasons == int(TripReason.CONTOUR_ERROR))


def test_a_trip_of_one_axis_trips_the_other(gantry, tmp_path):
    run = run_lockstep(gantry("pid", "soft"), tmp_path / "run.bin")
    s = run.summary
    assert (s["status"], s["trip_reason"], s["trip_axis"]) == ("tripped", "SOFT_LIMIT", "x")
    assert s["trip_time"] == 0.0  # x's first sample, 2 mm > 1.5 mm
    assert np.all(run.log["tripped"] == 1)  # the gantry's state, from the sample x tripped
    # y trips at the next sample (its supervisor before its step): no controller after it
    assert np.all(run.log["controller_command_y"].to_numpy()[1:] == 0.0)
    assert np.all(run.log["controller_command_x"].to_numpy()[1:] == 0.0)


def test_the_runner_log_cli_gives_the_contour_column(gantry, tmp_path):
    import pandas as pd
    from typer.testing import CliRunner

    from servogantry.cli.main import app

    run = run_lockstep(gantry("pid"), tmp_path / "run.bin")
    out = tmp_path / "run.parquet"
    result = CliRunner().invoke(app, ["runner-log", str(tmp_path / "run.bin"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    frame = pd.read_parquet(out)
    assert {"contour_error", "position_x", "position_y", "command_y"} <= set(frame.columns)
    np.testing.assert_array_equal(frame["contour_error"], run.log["contour_error"])


# --- the generated folder -------------------------------------------------------------------------


def test_one_runner_for_both_axes_each_with_its_own_model():
    sc = load_scenario("circle")
    T = 1e-4
    code = build_runner("pid", "circle", duration=0.05)
    path = sc.trajectory.sample(np.arange(500) * T)
    np.testing.assert_array_equal(code.reference, path.reshape(500, 6))
    assert code.reference_columns[:3] == ("reference_x", "reference_velocity_x",
                                          "reference_acceleration_x")  # fmt: skip
    np.testing.assert_array_equal(code.supervisor_params, SupervisorConfig().to_array(T, sc.axis))
    config = code.files["sg_runner_config.h"]
    assert "#define SG_N_AXES 2" in config and "SG_CONTOUR_MAX 0.0005" in config
    assert code.record["axis"] == "xy" and code.record["path"] == "circle"
    # the y axis' controller: the parameters of the y axis' own runner (its nominal model)
    single = build_runner("pid", "circle", duration=0.05, axis="y")
    assert single.record["axes"] == 1 and "#define SG_N_AXES 1" in single.files[
        "sg_runner_config.h"]  # fmt: skip
    body = re.compile(r"#define (?:PID_PARAMS_INIT|SG_CTRL_PARAMS_INIT_1) (\{.*?^\})",
                      re.MULTILINE | re.DOTALL)  # fmt: skip
    y_init = body.search(single.controller.header).group(1)
    assert body.search(config).group(1) == y_init
    assert body.search(code.controller.header).group(1) != y_init  # x's model is another


def test_a_path_without_a_closed_form_contour_is_refused(tmp_path):
    sc = load_scenario("circle").replace(name="liss", trajectory=Lissajous())
    path = tmp_path / "liss.yaml"
    path.write_text(sc.to_yaml())
    with pytest.raises(ParameterError, match=r"path 'lissajous' has no closed-form contour"):
        build_runner("pid", path, duration=0.05)
    assert build_runner("pid", path, duration=0.05, axis="x").record["axes"] == 1


def test_the_codegen_cli_writes_one_gantry_runner_or_names_the_path(tmp_path):
    from typer.testing import CliRunner

    from servogantry.cli.main import app

    out = tmp_path / "runner"
    args = ["codegen", "pid", "--runner", "--duration", "0.05", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--scenario", "circle"])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "runner.json").read_text())
    assert (record["axes"], record["axis"], record["samples"]) == (2, "xy", 500)
    liss = tmp_path / "liss.yaml"
    liss.write_text(load_scenario("circle").replace(name="liss", trajectory=Lissajous()).to_yaml())
    result = CliRunner().invoke(app, [*args, "--scenario", str(liss)], terminal_width=400)
    words = " ".join(result.output.split())  # the message wrapped to the terminal
    assert result.exit_code == 2 and "'lissajous' has no closed-form contour error" in words


def test_the_virtual_hw_cli_serves_both_axes_of_a_gantry_in_c(gantry):
    scenario = str(gantry.files["plain"])
    proc = Process(["virtual-hw", "--backend", "c", "--scenario", scenario, "--port", "0",
                    "--lockstep", "--rate", "10000", "--duration", "60"])  # fmt: skip
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(WAIT)
    try:
        found = proc.wait_for(r"listening on udp://127\.0\.0\.1:(\d+) .*gantry: axes x and y")
        address = (LOOPBACK, int(found.group(1)))
        sock.sendto(wire.encode_hello(version=wire.VERSION_AXES), address)
        fields = wire.decode(sock.recv(2048), wire.VERSION_AXES)
        assert fields[0] == wire.POSITION and len(fields[3]) == 2  # both axes' positions
        sock.sendto(wire.encode_hello(wire.BYE, wire.VERSION_AXES), address)
    finally:
        sock.close()
        proc.stop()
    faults = Process(["virtual-hw", "--backend", "c", "--scenario", "circle", "--port", "0",
                      "--fault", "stale@1"])  # fmt: skip
    assert faults.finish(STARTUP) == 2
    assert "injects no faults" in faults.stdout + "".join(faults.err)


def test_the_contour_limit_is_checked():
    with pytest.raises(ValueError, match="contour_error"):
        SupervisorConfig(contour_error=-1e-3)
    assert SupervisorConfig().contour_error is None  # the runner: following_error_max


# --- protocol version 3 against the C gantry stage ------------------------------------------------


class _Stage:
    def __init__(self, program: Path, rate: float) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((LOOPBACK, 0))
        self.address = sock.getsockname()
        self.proc = subprocess.Popen([str(program), "--fd", str(sock.fileno()), "--rate",
                                      repr(rate), "--lockstep", "--duration", "120",
                                      "--session-timeout", "30"], pass_fds=(sock.fileno(),),
                                     stdout=subprocess.PIPE, text=True)  # fmt: skip
        sock.close()

    def stop(self) -> str:
        self.proc.terminate()
        return self.proc.communicate(timeout=WAIT)[0]


def test_protocol_version_3_with_the_gantry_stage(gantry):
    build = gantry("pid")
    T = 1.0 / build.rate
    stage = _Stage(build.stage_program, build.rate)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    sock.settimeout(WAIT)
    v3 = wire.VERSION_AXES
    try:
        sock.sendto(wire.encode_hello(), stage.address)  # version 2: refused, both named
        kind, code, version, message = wire.decode(sock.recv(2048), v3)
        assert (kind, code, version) == (wire.REFUSE, wire.REFUSE_VERSION, 3)
        assert "version 2 not supported" in wire.refuse_message(message)
        sock.sendto(wire.encode_hello(version=v3), stage.address)
        start = build.scenario.trajectory.sample(np.zeros(1))[0, :, 0]  # the path's start
        kind, seq, t, y, u, flags = wire.decode(sock.recv(2048), v3)
        assert (kind, seq, t, u, flags) == (wire.POSITION, 0, 0.0, (0.0, 0.0), wire.FLAG_LOCKSTEP)
        np.testing.assert_allclose(y, start, rtol=0, atol=1e-12)  # quantised to 0.1 um
        both = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP
        sock.sendto(wire.encode_command_axes(0, 0.0, (1.0,), both), stage.address)  # one axis
        kind, code, _, message = wire.decode(sock.recv(2048), v3)
        assert (kind, code) == (wire.REFUSE, wire.REFUSE_AXES)
        assert "n_axes = 1" in wire.refuse_message(message)
        sock.sendto(wire.encode_command_axes(0, 0.0, (2.0, -3.0), both), stage.address)
        kind, seq, t, y, u, flags = wire.decode(sock.recv(2048), v3)
        assert (kind, seq, t, u, flags) == (wire.POSITION, 1, T, (2.0, -3.0), both)
        assert y[0] > start[0] - 1e-6 and y[1] < start[1] + 1e-6  # pushed +x, -y
        sock.sendto(wire.encode_hello(wire.BYE, v3), stage.address)
    finally:
        sock.close()
        stage.stop()


def test_a_runner_and_a_stage_of_other_axis_counts_name_both_versions(gantry, tmp_path):
    single = build_lockstep("pid", gantry.files["plain"], tmp_path / "x", DURATION, "x")
    both = gantry("pid")
    for runner, stage_program, theirs, ours in (
        (single.runner, both.stage_program, 3, 2),
        (both.runner, single.stage_program, 2, 3),
    ):
        stage = _Stage(stage_program, single.rate)
        try:
            proc = subprocess.run([str(runner), "--hw", "udp://{}:{}".format(*stage.address),
                                   "--lockstep"], capture_output=True, text=True,
                                  timeout=60)  # fmt: skip
        finally:
            stage.stop()
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert "refused the session" in proc.stderr
        assert f"it speaks protocol version {theirs}, this client speaks version {ours}" in (
            proc.stderr)  # fmt: skip


def test_the_gantry_runs_on_the_free_running_stage(gantry, tmp_path):
    """Real time (0.3 s at 10 kHz): finished, or a trip reported with its reason (a loaded
    machine may miss deadlines); the log holds both axes and the contour error."""
    build = gantry("pid")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOOPBACK, 0))
    port = sock.getsockname()[1]
    stage = subprocess.Popen([str(build.stage_program), "--fd", str(sock.fileno()), "--rate",
                              repr(build.rate), "--exit-on-bye", "--duration", "60"],
                             pass_fds=(sock.fileno(),), stdout=subprocess.PIPE,
                             text=True)  # fmt: skip
    sock.close()
    log = tmp_path / "rt.bin"
    try:
        proc = subprocess.run([str(build.runner), "--hw", f"udp://{LOOPBACK}:{port}",
                               "--duration", "0.3", "--log", str(log), "--force-platform"],
                              capture_output=True,
                              text=True, timeout=60)  # fmt: skip
        stats = stage.communicate(timeout=WAIT)[0]
    finally:
        if stage.poll() is None:
            stage.kill()
            stage.wait()
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert proc.returncode in (0, 1), proc.stderr
    if summary["status"] == "tripped":
        assert summary["trip_reason"] in {r.name for r in TripReason} and summary["trip_message"]
    else:
        assert summary["status"] == "finished" and summary["samples"] >= 1
    assert summary["axes"] == 2 and summary["hardware"]["packets_received"] > 0
    assert "gantry" in stats  # the stage said it simulates both axes
    from servogantry.codegen.runner import read_runner_log

    frame = read_runner_log(log)
    assert len(frame) == summary["samples"] and np.isfinite(frame["contour_error"]).all()
