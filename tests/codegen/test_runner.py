"""The generated C real-time runner (``servogantry codegen --runner``, docs/runner.md).

Builds warning-free; its replay of recorded inputs (faults injected) commands and
trips exactly as the Python kernels (``control_sample``) do; it runs end to end
against the Python virtual stage on loopback (no timing assertion: a trip a loaded
machine explains is accepted); bad input exits with code 2 and a message.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from servogantry.cli.codegen import build_runner
from servogantry.cli.main import app
from servogantry.codegen import runner as crunner
from servogantry.codegen.runner import (
    REPLAY_INPUT_COLUMNS,
    REPLAY_OUTPUT_COLUMNS,
    RUNNER_LOG_COLUMNS,
    read_runner_log,
    read_runner_table,
    write_runner_table,
)
from servogantry.models.base import ParameterError
from servogantry.realtime.loop import overrun
from servogantry.realtime.loop.log import INT_COLUMNS, LOG_COLUMNS
from servogantry.realtime.supervisor import TripReason

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import LOOPBACK, STALL_TRIPS
from runner_helpers import RATE, loopback_url, python_replay

#: Replay and end-to-end controllers (the three kernels PID, SMC, ASMC, and the drive cascade).
CONTROLLERS = ("pid", "smc", "asmc", "cascade")


# --- build ---


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_generated_folder_builds_warning_free(built, controller):
    code, out, output = built(controller)
    assert "warning" not in output.lower()
    for flag in ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off",
                 "-pthread"):  # fmt: skip
        assert flag in output
    assert (out / code.program).is_file()
    names, ref = read_runner_table(out / "reference.bin")
    assert names == ("reference", "reference_velocity", "reference_acceleration")
    assert ref.shape == (code.samples, 3) == (1500, 3)
    np.testing.assert_array_equal(ref, code.reference)
    # the defines the supervisor needs are the only POSIX/GNU request, in the runner alone
    assert "_GNU_SOURCE" in (out / "sg_runner.c").read_text()
    for other in ("sg_supervisor.c", f"{code.name}.c"):
        assert "_SOURCE" not in (out / other).read_text()


def test_the_runner_shares_the_python_loops_columns_and_limits():
    assert RUNNER_LOG_COLUMNS == LOG_COLUMNS
    assert crunner.INT_COLUMNS == INT_COLUMNS
    assert crunner.MAX_RATE == overrun.MAX_RATE
    # the generator's own default budget: 10 periods, as the Python loop's
    assert crunner.DEFAULT_MAX_LATE_PERIODS == overrun.DEFAULT_MAX_LATE_PERIODS == 10
    assert crunner.check_max_late(None, 2000.0) == 10 / 2000.0
    # codegen's default: the controller's tolerated hold, from its simulation
    code = build_runner("pid", "sine", rate=2000.0, duration=0.01, force_rate=True)
    hold = code.record["supervisor_check"]["hold_budget"]
    assert hold["source"] == code.record["max_late_source"] == "simulation"
    assert code.record["max_late"] == hold["max_late"] == hold["held_periods"] / 2000.0
    assert f"#define SG_DEFAULT_MAX_LATE {hold['max_late']!r}" in code.files["sg_runner_config.h"]
    assert f"#define SGT_MAX_LATE_MAX {crunner.MAX_LATE}" in code.files["sg_timing.h"]


def test_the_runner_table_round_trips(tmp_path):
    data = np.array([[0.0, math.nan, -math.inf], [1.0, 5e-324, 2.0**53]])
    path = write_runner_table(tmp_path / "t.bin", ("seq", "a", "b"), data)
    names, rows = read_runner_table(path)
    assert names == ("seq", "a", "b")
    np.testing.assert_array_equal(rows, data)
    frame = read_runner_log(path)
    assert frame["seq"].dtype == np.int64
    path.write_bytes(path.read_bytes()[:-3])
    with pytest.raises(ParameterError, match="truncated"):
        read_runner_table(path)


# --- replay: the C supervisor and controller against the Python kernels ---


def _c_replay(out: Path, program: str, frame: pd.DataFrame, tmp: Path) -> pd.DataFrame:
    inp, res = tmp / "replay_in.bin", tmp / "replay_out.bin"
    write_runner_table(inp, tuple(frame.columns), frame.to_numpy(dtype=np.float64))
    proc = subprocess.run([str(out / program), "--replay", str(inp), "--out", str(res)],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    names, rows = read_runner_table(res)
    assert names == REPLAY_OUTPUT_COLUMNS
    return pd.DataFrame(rows, columns=list(names))


def _inputs(code, fault: str) -> pd.DataFrame:
    """Recorded-like inputs: the reference tracked within encoder noise, then a fault."""
    n = 600
    T = 1.0 / RATE
    k = np.arange(n)
    ref = code.reference[:n].copy()
    rng = np.random.default_rng(7)
    y = np.round((ref[:, 0] + rng.normal(0.0, 2e-7, n)) / 1e-7) * 1e-7
    t = k * T + rng.uniform(0.0, 5e-5, n)  # wake-up lateness
    t_y = k * T - 2e-4
    applied = np.full(n, math.nan)
    request = np.zeros(n)
    request_t = t.copy()
    at = 300
    if fault == "following_error":
        y[at:] += 2e-5 * (k[at:] - at)
    elif fault == "stale_sensor":
        y[at:] = y[at]
        t_y[at:] = t_y[at]
    elif fault == "position_limit":
        ramp = 0.0195 + 2e-5 * np.maximum(k - at, 0)
        ref[:, 0], ref[:, 1], ref[:, 2] = ramp, np.where(k >= at, 0.02, 0.0), 0.0
        y = np.round(ramp / 1e-7) * 1e-7
    elif fault == "nan_position":
        y[at] = math.nan
    elif fault == "encoder_jump":
        y[at:] += 1e-3
    elif fault == "non_finite_reference":
        ref[at, 0] = math.nan
    elif fault == "amplifier_mismatch":
        applied[at:] = 7.5  # reported from here: an amplifier stuck at 7.5 V
    elif fault == "stop_request":
        request[at] = int(TripReason.STOP_REQUESTED)
    elif fault == "overrun":
        request[at] = int(TripReason.OVERRUN)
        request_t[at] = t[at] - 3e-4
    elif fault == "lost_packets":
        for i in range(200, 260, 3):  # repeated samples (not fresh)
            y[i], t_y[i] = y[i - 1], t_y[i - 1]
    frame = pd.DataFrame(
        {"time": t, "position": y, "sample_time": t_y, "reference": ref[:, 0],
         "reference_velocity": ref[:, 1], "reference_acceleration": ref[:, 2],
         "applied_command": applied, "trip_request": request, "trip_request_time": request_t}
    )  # fmt: skip
    assert tuple(frame.columns[: len(REPLAY_INPUT_COLUMNS)]) == REPLAY_INPUT_COLUMNS
    return frame


FAULTS = {
    "none": None, "lost_packets": None, "following_error": "FOLLOWING_ERROR",
    "stale_sensor": "STALE_SENSOR", "position_limit": "SOFT_LIMIT",
    "nan_position": "NON_FINITE_MEASUREMENT", "encoder_jump": "ENCODER_JUMP",
    "non_finite_reference": "NON_FINITE_REFERENCE", "amplifier_mismatch": "AMPLIFIER_MISMATCH",
    "stop_request": "STOP_REQUESTED", "overrun": "OVERRUN",
}  # fmt: skip


def _assert_same(c_out: pd.DataFrame, py_out: pd.DataFrame) -> None:
    for col in REPLAY_OUTPUT_COLUMNS:  # bit for bit (NaN where NaN)
        np.testing.assert_array_equal(c_out[col].to_numpy(), py_out[col].to_numpy(), err_msg=col)


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("fault", FAULTS)
def test_replay_commands_and_trips_as_the_python_kernels(built, controller, fault, tmp_path):
    code, out, _ = built(controller)
    frame = _inputs(code, fault)
    py_out = python_replay(code, frame)
    c_out = _c_replay(out, code.program, frame, tmp_path)
    _assert_same(c_out, py_out)
    expected = FAULTS[fault]
    tripped = c_out["tripped"].to_numpy() != 0.0
    if expected is None:
        assert not tripped.any(), TripReason(int(c_out["trip_reason"].max())).name
        return
    assert tripped.any()
    first = int(np.argmax(tripped))
    assert first >= 200  # the fault tripped it, not the lead-in
    assert TripReason(int(c_out["trip_reason"].iloc[-1])).name == expected
    assert c_out["trip_time"].iloc[-1] == py_out["trip_time"].iloc[-1]
    assert np.abs(c_out["command"]).max() <= code.supervisor_params[0]


def test_replay_refuses_an_input_without_its_columns(built, tmp_path):
    code, out, _ = built("pid")
    bad = write_runner_table(tmp_path / "bad.bin", ("time",), np.zeros((3, 1)))
    proc = subprocess.run([str(out / code.program), "--replay", str(bad), "--out",
                           str(tmp_path / "o.bin")], capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2
    assert "no column position" in proc.stderr


# --- end to end against the Python virtual stage on loopback ---


def _check_log_and_replay(code, out: Path, summary: dict, log: Path, tmp_path: Path, runner):
    """The log holds every sample, round-trips to Parquet, and replays to its commands."""
    frame = read_runner_log(log)
    assert list(frame.columns) == list(LOG_COLUMNS)
    assert frame.attrs == {"closed": True, "partial_row_bytes": 0}  # a normal end closes it
    assert len(frame) == summary["log_rows"] == summary["samples"] > 0
    assert summary["log_dropped"] == 0  # the writer thread kept up (its ring holds 1 s)
    np.testing.assert_array_equal(frame["seq"].to_numpy(), np.arange(len(frame)))
    assert np.isfinite(frame.drop(columns=["applied_command"]).to_numpy()).all()
    assert (np.diff(frame["tick"]) >= 1).all()
    # the Parquet conversion keeps every sample
    parquet = tmp_path / "run.parquet"
    result = runner.invoke(app, ["runner-log", str(log), "--out", str(parquet)])
    assert result.exit_code == 0, result.output
    pd.testing.assert_frame_equal(pd.read_parquet(parquet), frame)
    # the recorded inputs replayed through the Python kernels give the logged commands; a
    # stale row (fresh 0) steps the supervisor alone on the held controller output
    # (--stale hold), in the Python replay as in the loop
    replay_in = frame[[*REPLAY_INPUT_COLUMNS, "fresh"]].copy()
    replay_in["trip_request"] = 0.0
    replay_in["trip_request_time"] = replay_in["time"]
    if summary["trip_reason"] in ("OVERRUN", "STOP_REQUESTED"):  # tripped from outside
        first = int(np.argmax(frame["tripped"].to_numpy() != 0))
        replay_in.loc[first, "trip_request"] = int(TripReason[summary["trip_reason"]])
        replay_in.loc[first, "trip_request_time"] = summary["trip_time"]
    assert summary["stale_samples"] == int((frame["fresh"] == 0).sum())
    py_out = python_replay(code, replay_in)
    for col, logged in (("controller_command", "controller_command"), ("command", "command"),
                        ("velocity_estimate", "velocity_estimate"), ("tripped", "tripped"),
                        ("trip_reason", "trip_reason")):  # fmt: skip
        np.testing.assert_array_equal(py_out[col].to_numpy(), frame[logged].to_numpy(), col)
    # the program's replay holds the stale rows itself (its input's fresh column)
    c_out = _c_replay(out, code.program, replay_in, tmp_path)
    _assert_same(c_out, py_out)
    for col in ("controller_command", "command", "velocity_estimate"):
        np.testing.assert_array_equal(c_out[col].to_numpy(), frame[col].to_numpy(), col)


def test_end_to_end_on_loopback(built, virtual_stage, tmp_path, runner):
    code, out, _ = built("pid")
    host, port = virtual_stage.address
    log = tmp_path / "run.bin"
    # the OS may grant or refuse these: either way the run goes on (a warning if refused)
    options = [
        "--priority",
        "1",
        "--cpu",
        "0",
        "--lock-memory",
        "--force-platform",
    ]  # a loaded machine's pre-check: run, the figures recorded
    proc = subprocess.run([str(out / code.program), "--hw", loopback_url(host, port), "--log",
                           str(log), *options], capture_output=True, text=True,
                          timeout=60)  # fmt: skip
    for granted, refused in (("SCHED_FIFO priority 1", "warning: --priority 1"),
                             ("pinned to CPU 0", "warning: --cpu 0"),
                             ("memory locked", "warning: --lock-memory")):  # fmt: skip
        assert granted in proc.stderr or refused in proc.stderr, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    assert lines, proc.stdout + proc.stderr
    summary = json.loads(lines[-1])
    if proc.returncode == 1:  # a trip a stalled (shared, loaded) machine explains
        assert summary["trip_reason"] in STALL_TRIPS, summary
    else:
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert summary["status"] == "finished"
        assert summary["ticks"] == code.samples
    for key in ("jitter_p50", "jitter_p99", "jitter_max", "compute_p50", "compute_p99",
                "compute_max", "rate_achieved"):  # fmt: skip
        assert isinstance(summary[key], float) and math.isfinite(summary[key]), key
    assert summary["jitter_p50"] <= summary["jitter_p99"] <= summary["jitter_max"]
    assert 0 < summary["compute_p50"] <= summary["compute_p99"] <= summary["compute_max"]
    assert summary["deadline_misses"] >= 0 and summary["skipped_ticks"] >= 0
    assert summary["longest_miss_streak"] >= 0
    assert summary["hardware"]["packets_received"] > 0
    _check_log_and_replay(code, out, summary, log, tmp_path, runner)


@pytest.mark.parametrize("event", ["stall", "interrupt"])
def test_a_stall_trips_overrun_and_ctrl_c_stops(built, virtual_stage, tmp_path, runner, event):
    """SIGSTOP for 150 ms: releases skipped, the overrun policy trips; SIGINT: a stop."""
    code, out, _ = built("pid")
    host, port = virtual_stage.address
    log = tmp_path / "run.bin"
    proc = subprocess.Popen([str(out / code.program), "--hw", loopback_url(host, port), "--log",
                             str(log), "--force-platform"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        line = proc.stderr.readline()  # a priority line may come first: none asked here
        assert line.startswith(f"{code.program}: running"), line
        time.sleep(0.3)
        if event == "stall":
            proc.send_signal(signal.SIGSTOP)
            time.sleep(0.15)
            proc.send_signal(signal.SIGCONT)
        else:
            proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = json.loads([x for x in stdout.splitlines() if x.startswith("{")][-1])
    if event == "stall":
        assert proc.returncode == 1, stderr
        assert summary["trip_reason"] in STALL_TRIPS
        if summary["trip_time"] > 0.3:  # not a load-explained trip before the stall (~0.28 s)
            assert summary["skipped_ticks"] >= 10 and summary["longest_miss_streak"] >= 10
            assert summary["deadline_misses"] >= 1
    else:
        assert proc.returncode in (130, 1), stderr
        if proc.returncode == 1:  # a load-explained trip came first
            assert summary["trip_reason"] in STALL_TRIPS
        else:
            assert summary["status"] == "interrupted"
            assert summary["trip_reason"] == "STOP_REQUESTED"
    assert summary["samples"] < code.samples
    _check_log_and_replay(code, out, summary, log, tmp_path, runner)


# --- bad input ---


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--rate", "2e5"], "--rate"),
        (["--rate", "0"], "--rate"),
        (["--rate", "-5"], "--rate"),
        (["--rate", "fast"], "--rate"),
        (["--rate", "500"], "generated for 1000 Hz"),
        (["--hw", "udp://127.0.0.1"], "--hw"),
        (["--hw", "udp://127.0.0.1:0"], "port in 1-65535"),
        (["--hw", "udp://127.0.0.1:70000"], "port in 1-65535"),
        (["--hw", "tcp://127.0.0.1:5555"], "udp://"),
        (["--hw", "udp://:5555"], "--hw"),
        (["--hw", "udp://192.0.2.1:5555"], "not a loopback address"),
        (["--max-consecutive-misses", "10"], "give --max-late SECONDS"),
        (["--max-late", "-1"], "--max-late = '-1': must be a number in [0, 3600] s"),
        (["--max-late", "nan"], "--max-late"),
        (["--sync", "fast"], "--sync = 'fast': must be hardware"),
        (["--stale", "skip"], "--stale = 'skip': must be hold"),
        (["--platform-check", "61"], "--platform-check = '61': must be a number in [0, 60] s"),
        (["--priority", "0"], "--priority"),
        (["--cpu", "100000"], "--cpu"),
        (["--duration", "0"], "--duration"),
        (["--duration", "60"], "regenerate with a longer --duration"),
        (["--bogus"], "unknown option --bogus"),
        (
            ["--hw", "udp://255.255.255.255:5555", "--allow-remote"],
            "255.255.255.255 is a broadcast or multicast address",
        ),
        (["--hw", "udp://239.1.2.3:5555", "--allow-remote"], "broadcast or multicast address"),
        (
            ["--log", "/nonexistent-folder/run.bin"],
            "--log /nonexistent-folder/run.bin: cannot write it (No such file or directory)",
        ),
    ],
)
def test_the_program_refuses_bad_input(built, args, message):
    code, out, _ = built("pid")
    proc = subprocess.run([str(out / code.program), *args], capture_output=True, text=True,
                          timeout=30)  # fmt: skip
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr
    assert proc.stdout == ""


@pytest.mark.parametrize("case", ["missing-folder", "a-folder", "under-a-file"])
def test_the_program_checks_the_log_before_touching_the_hardware(built, tmp_path, case):
    code, out, _ = built("pid")
    (tmp_path / "file").write_text("")
    log = {"missing-folder": tmp_path / "none" / "run.bin", "a-folder": tmp_path,
           "under-a-file": tmp_path / "file" / "run.bin"}[case]  # fmt: skip
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stage:  # it hears any HELLO
        stage.bind((LOOPBACK, 0))
        url = loopback_url(LOOPBACK, stage.getsockname()[1])
        proc = subprocess.run([str(out / code.program), "--hw", url, "--connect-timeout", "0.3",
                               "--log", str(log)], capture_output=True, text=True,
                              timeout=30)  # fmt: skip
        stage.setblocking(False)
        with pytest.raises(BlockingIOError):  # not one packet was sent to the stage
            stage.recv(64)
    assert proc.returncode == 2 and proc.stdout == ""
    assert f"--log {log}:" in proc.stderr and "no position packet" not in proc.stderr


def test_the_log_check_leaves_no_file(built, tmp_path):
    code, out, _ = built("pid")
    log = tmp_path / "run.bin"
    proc = subprocess.run([str(out / code.program), "--hw", "udp://127.0.0.1:9",
                           "--connect-timeout", "0.2", "--log", str(log), "--platform-check",
                           "0"], capture_output=True, text=True, timeout=30)  # fmt: skip
    assert proc.returncode == 2 and "no position packet" in proc.stderr
    assert not log.exists()  # created to check it, removed; the run wrote nothing


def _damaged(path: Path, offset: int, data: bytes) -> Path:
    raw = bytearray(path.read_bytes())
    raw[offset : offset + len(data)] = data
    path.write_bytes(bytes(raw))
    return path


@pytest.mark.parametrize(
    ("offset", "data", "message"),
    [
        (24 + 32, b"time".ljust(32, b"\0"), "column name time given twice"),
        (16, (16).to_bytes(4, "little"), "the header's name size is not 32 bytes (a damaged"),
        (
            8,
            (2).to_bytes(4, "little"),
            "runner table of another version (this program reads version 1 only)",
        ),
        (24 + 32 + 1, b"\0", "a column name has a NUL inside"),
        (24, b"\0\0\0\0", "a column has an empty name"),
    ],
    ids=["duplicate", "name-size", "version", "nul-inside", "empty-name"],
)
@pytest.mark.parametrize("option", ["--replay", "--reference"])
def test_the_program_names_what_is_wrong_in_a_table(built, tmp_path, offset, data, message,
                                                    option):  # fmt: skip
    code, out, _ = built("pid")
    frame = _inputs(code, "none").iloc[:5]
    table = write_runner_table(tmp_path / "in.bin", tuple(frame.columns), frame.to_numpy())
    _damaged(table, offset, data)
    args = ["--replay", str(table), "--out", str(tmp_path / "o.bin")] if option == "--replay" \
        else ["--reference", str(table), "--hw", "udp://127.0.0.1:9"]  # fmt: skip
    proc = subprocess.run([str(out / code.program), *args], capture_output=True, text=True,
                          timeout=30)  # fmt: skip
    assert proc.returncode == 2
    assert f"{option} {table}: {message}" in proc.stderr
    assert "no position packet" not in proc.stderr


@pytest.mark.parametrize("kind", ["dev-zero", "fifo", "folder"])
def test_the_program_reads_regular_files_only(built, tmp_path, kind):
    code, out, _ = built("pid")
    path = tmp_path / "in.bin"
    if kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(path)  # opening it would block: the subprocess timeout catches a hang
    else:
        path.mkdir()
    proc = subprocess.run([str(out / code.program), "--replay", str(path), "--out",
                           str(tmp_path / "o.bin")], capture_output=True, text=True,
                          timeout=30)  # fmt: skip
    assert proc.returncode == 2
    assert f"--replay {path}: not a regular file" in proc.stderr


def test_replay_checks_its_output_before_reading_the_input(built, tmp_path):
    code, out, _ = built("pid")
    fifo = tmp_path / "in.bin"
    os.mkfifo(fifo)  # never opened when --out is refused first (else: blocks, timeout)
    proc = subprocess.run([str(out / code.program), "--replay", str(fifo), "--out",
                           str(tmp_path / "none" / "o.bin")], capture_output=True, text=True,
                          timeout=30)  # fmt: skip
    assert proc.returncode == 2
    assert "--out " in proc.stderr and "cannot write it (No such file or directory)" in proc.stderr


def test_the_program_without_hardware_fails_clearly(built):
    code, out, _ = built("pid")
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port nobody serves
        s.bind((LOOPBACK, 0))
        port = s.getsockname()[1]
        proc = subprocess.run([str(out / code.program), "--hw", loopback_url(LOOPBACK, port),
                               "--connect-timeout", "0.3", "--platform-check", "0"],
                              capture_output=True, text=True, timeout=30)  # fmt: skip
    assert proc.returncode == 2
    assert "no position packet" in proc.stderr


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="needs setpriv (util-linux)")
def test_a_refused_priority_is_a_warning_and_the_run_goes_on(built):
    code, out, _ = built("pid")
    # without CAP_SYS_NICE (and RLIMIT_RTPRIO 0, the default) SCHED_FIFO is refused
    proc = subprocess.run(["setpriv", "--bounding-set", "-sys_nice", str(out / code.program),
                           "--priority", "50", "--hw", "udp://127.0.0.1:9",
                           "--connect-timeout", "0.2", "--platform-check", "0"],
                          capture_output=True, text=True,
                          timeout=30)  # fmt: skip
    if "SCHED_FIFO priority 50" in proc.stderr:  # RLIMIT_RTPRIO allows it here
        return
    assert "warning: --priority 50: the OS refused SCHED_FIFO" in proc.stderr
    assert "running without it" in proc.stderr
    assert "no position packet" in proc.stderr  # it went on to connect
    assert proc.returncode == 2


def test_the_tests_use_loopback_only():
    with pytest.raises(AssertionError, match=r"127\.0\.0\.1"):
        loopback_url("192.0.2.1", 5555)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nope", "--runner"], "CONTROLLER"),
        (["pid", "--runner", "--rate", "200000"], "--rate"),
        (["pid", "--runner", "--rate", "0"], "--rate"),
        (["pid", "--runner", "--rate", "-1"], "--rate"),
        (["pid", "--runner", "--hw", "udp://127.0.0.1"], "--hw"),
        (["pid", "--runner", "--hw", "udp://127.0.0.1:65536"], "port in 1-65535"),
        (["pid", "--runner", "--hw", "http://127.0.0.1:5555"], "udp://"),
        (["pid", "--runner", "--max-consecutive-misses", "10"], "give --max-late SECONDS"),
        (
            ["pid", "--runner", "--max-late", "-1"],
            "--max-late = -1.0: must be a number in [0, 3600]",
        ),
        (["pid", "--runner", "--float32"], "--float32"),
        (["pid", "--runner", "--duration", "0"], "--duration"),
        (["pid", "--runner", "--axis", "y"], "has one axis"),
        (["pid", "--runner", "--axis", "z"], "--axis"),
        (["pid", "--rate", "1000"], "give --runner"),
    ],
)
def test_the_cli_refuses_bad_input(runner, tmp_path, args, message):
    out = tmp_path / "gen"
    result = runner.invoke(app, ["codegen", *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "error" in result.output and message in result.output
    assert not out.exists()


def test_the_cli_writes_the_runner_folder(runner, tmp_path, scenario_file):
    out = tmp_path / "gen"
    result = runner.invoke(app, ["codegen", "pid", "--runner", "--scenario", str(scenario_file),
                              "--rate", "500", "--duration", "0.5", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    for name in ("pid.h", "pid.c", "sg_supervisor.h", "sg_supervisor.c", "sg_runner.c",
                 "sg_timing.h", "sg_runner_config.h", "sg_wire.h", "Makefile", "reference.bin",
                 "runner.json"):  # fmt: skip
        assert (out / name).is_file(), name
    record = json.loads((out / "runner.json").read_text())
    assert record["rate"] == 500.0 and record["samples"] == 250
    assert read_runner_table(out / "reference.bin")[1].shape == (250, 3)


def test_the_cli_has_the_max_memory_its_message_suggests(runner, tmp_path):
    out = tmp_path / "gen"
    args = ["codegen", "pid", "--runner", "--duration", "1e6", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "raise it with --max-memory" in result.output
    result = runner.invoke(app, [*args, "--max-memory", "1e-3"])  # the option exists
    assert result.exit_code == 2 and "beyond the limit of 1.02 MiB" in result.output
    assert not out.exists()


def test_runner_log_refuses_what_is_not_a_log(runner, tmp_path):
    bad = tmp_path / "x.bin"
    bad.write_bytes(b"hello")
    result = runner.invoke(app, ["runner-log", str(bad), "--out", str(tmp_path / "x.parquet")])
    assert result.exit_code == 2 and "not a runner table" in result.output


def test_a_gantry_runner_drives_one_axis_of_the_path():
    from servogantry.realtime.supervisor import SupervisorConfig
    from servogantry.simulation.scenario import load_scenario

    sc = load_scenario("circle")
    T = 1e-3
    t = np.arange(500) * T
    path = sc.trajectory.sample(t)
    for axis, i, stage in (("x", 0, sc.axis), ("y", 1, sc.axis_y)):
        code = build_runner("pid", "circle", rate=1000.0, duration=0.5, axis=axis)
        np.testing.assert_array_equal(code.reference, path[:, i, :])
        np.testing.assert_array_equal(code.supervisor_params,
                                      SupervisorConfig().to_array(T, stage))  # fmt: skip
        assert code.record["axis"] == axis
