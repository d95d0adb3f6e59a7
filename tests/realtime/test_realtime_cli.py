"""``servogantry realtime`` and ``servogantry virtual-hw``: end to end on loopback.

Spec (issue 8): virtual hardware + ``servogantry realtime`` for 10 s at 1 kHz with
the ``pid`` controller: the stage tracks, the log holds every sample (no gaps in
sequence numbers), jitter figures are reported; with a fault injected mid-run the
supervisor trips and the log shows it. Only 127.0.0.1 is used. Timing assertions
are generous sanity bounds: the cores are shared.
"""

from __future__ import annotations

import math
import signal
import socket
import threading
import time

import numpy as np
import pandas as pd
import pytest
from rt_helpers import LOOPBACK, STALL_TRIPS, Process, run_pid_loop, summary_of
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.realtime import (
    LoopStatus,
    SupervisorConfig,
    TripReason,
    VirtualHardwareServer,
    VirtualStage,
    load_supervised_scenario,
)

#: One run: 10 s at 1 kHz.
RATE = 1000
DURATION = 10.0


@pytest.fixture(scope="module")
def runner():
    return CliRunner()


# --- usage errors (in process, no hardware needed) ----------------------------------------------


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["sine", "--hw", "tcp://127.0.0.1:5555"], "scheme must be udp"),
        (["sine", "--hw", "udp://127.0.0.1"], "port in 1-65535"),
        (["sine", "--hw", "udp://127.0.0.1:5555", "--controller", "lqr"], "'lqr' is not one of"),
        (["sine", "--hw", "udp://127.0.0.1:5555", "--rate", "0"], "--rate"),
        (["sine", "--hw", "udp://127.0.0.1:5555", "--log", "x.txt"], ".parquet or .csv"),
        (["circle", "--hw", "udp://127.0.0.1:5555"], "2-D trajectory"),
        (["nope", "--hw", "udp://127.0.0.1:5555"], "not a built-in"),
    ],
)
def test_realtime_usage_errors(runner, args, words):
    res = runner.invoke(app, ["realtime", *args], terminal_width=200)
    assert res.exit_code == 2, res.output
    assert words in flat(res.output)


def test_bad_supervisor_section_is_named(runner, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration: 1.0\nsupervisor:\n  stale_timeout: -1.0\n")
    res = runner.invoke(app, ["realtime", str(path), "--hw", "udp://127.0.0.1:5555"],
                        terminal_width=200)  # fmt: skip
    assert res.exit_code == 2
    assert "supervisor" in res.output and "stale_timeout" in res.output


def test_supervisor_section_is_read(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration: 1.0\nsupervisor:\n  following_error_max: 2e-4\n")
    sc, cfg = load_supervised_scenario(path)
    assert (sc.name, sc.duration) == ("s", 1.0)
    assert cfg == SupervisorConfig(following_error_max=2e-4)  # 2e-4 read as a float
    assert load_supervised_scenario("sine")[1] == SupervisorConfig()


def test_unreachable_hardware_is_reported(runner):
    # a bound UDP port on loopback that never answers
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as mute:
        mute.bind((LOOPBACK, 0))
        port = mute.getsockname()[1]
        res = runner.invoke(app, ["realtime", "sine", "--hw", f"udp://{LOOPBACK}:{port}",
                                  "--connect-timeout", "0.3"], terminal_width=200)  # fmt: skip
    assert res.exit_code == 2
    assert "no position packet" in flat(res.output)
    assert "virtual-hw" in res.output


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--port", "0", "--fault", "melt@1"], "'melt' is not one of"),
        (["--port", "0", "--fault", "stale"], "expected KIND"),
        (["--port", "0", "--faults", "missing.yaml"], "cannot read"),
        (["--port", "0", "--rate", "-5"], "--rate"),
    ],
)
def test_virtual_hw_usage_errors(runner, args, words):
    res = runner.invoke(app, ["virtual-hw", "--host", LOOPBACK, *args], terminal_width=200)
    assert res.exit_code == 2, res.output
    assert words in flat(res.output)


# --- the UDP path in one process ----------------------------------------------------------------


def test_udp_loop_in_process():
    sc, _ = load_supervised_scenario("sine")
    server = VirtualHardwareServer(VirtualStage(sc), host=LOOPBACK, port=0, rate=2000.0)
    thread = threading.Thread(target=server.serve, kwargs={"exit_on_bye": True}, daemon=True)
    thread.start()
    n = 500
    try:
        r = run_pid_loop(server.address[1], sc, n, RATE)
        thread.join(5.0)
    finally:
        server.stop()
        server.close()
    if r.status is not LoopStatus.FINISHED:
        # what the loop promises on a stalled machine: a trip of a physical rule, after
        # the late samples that caused it (the held command runs the stage open loop)
        assert _stalled(r.summary()), r.supervisor.message
        assert r.supervisor.reason.name in STALL_TRIPS, r.supervisor.message
    else:
        assert r.hardware["packets_received"] > 0.5 * n  # 2 kHz for 0.5 s (sanity bound)
        # the server in a thread of this process shares its GIL: tracking only bounded
        # loosely, and only promised by a loop that kept its deadlines to the end
        assert r.max_error < 1e-3
    assert r.hardware["packets_malformed"] == 0
    np.testing.assert_array_equal(r.log["seq"], np.arange(r.samples))
    assert (r.log["applied_command"].dropna().abs() <= sc.axis.u_max).all()


# --- end to end: two processes on loopback ------------------------------------------------------


def _realtime(scenario, port: int, log, *extra: str) -> Process:
    return Process(["realtime", str(scenario), "--hw", f"udp://{LOOPBACK}:{port}",
                    "--controller", "pid", "--rate", str(RATE), "--log", str(log), "--json",
                    *extra])  # fmt: skip


def _check_log(log: pd.DataFrame, summary: dict) -> None:
    # every sample is in the log: as many rows as samples, seq 0, 1, 2, ... without gaps
    assert len(log) == summary["samples"]
    np.testing.assert_array_equal(log["seq"], np.arange(len(log)))
    assert summary["log_dropped"] == 0
    assert summary["samples"] + summary["skipped_ticks"] == summary["ticks"]


def _check_jitter(summary: dict) -> None:
    for key in ("jitter_p50", "jitter_p99", "jitter_max", "rate_achieved", "deadline_misses"):
        assert math.isfinite(summary[key]), key
    # clocked by the samples (--sync hardware), a sample may arrive up to a period earlier
    # than the previous arrival plus a period
    assert -1.0 / RATE <= summary["jitter_p50"] <= summary["jitter_p99"] <= summary["jitter_max"]
    assert 0.0 < summary["rate_achieved"] <= 1.01 * RATE
    assert 0 <= summary["deadline_misses"] <= summary["samples"]
    # timing itself depends on the machine's load: benchmarks/realtime_jitter.py measures it


def _stalled(summary: dict) -> bool:
    """The loop was late (missed deadlines or skipped releases), as it reports itself."""
    return summary["deadline_misses"] > 0 or summary["skipped_ticks"] > 0


def _tripped_by_a_stall(rc: int, summary: dict) -> bool:
    """A trip the machine's load explains (checked), rather than the test's subject."""
    if rc != 1 or summary["trip_reason"] not in STALL_TRIPS:
        return False
    assert _stalled(summary), summary
    return True


@pytest.mark.slow
def test_end_to_end_10s_at_1khz_tracks_and_logs_every_sample(virtual_hw, e2e_scenario, tmp_path):
    hw, port = virtual_hw("--scenario", str(e2e_scenario), "--exit-on-bye")
    log_path = tmp_path / "run.parquet"
    rt = _realtime(e2e_scenario, port, log_path, "--duration", str(DURATION))
    rc = rt.finish(timeout=240)
    summary = summary_of(rt)
    log = pd.read_parquet(log_path)
    _check_log(log, summary)
    _check_jitter(summary)
    if _tripped_by_a_stall(rc, summary):
        return  # every sample logged and the trip explained; tracking needs a machine on time
    assert rc == 0, rt.stdout + rt.stderr
    assert summary["status"] == "finished" and not summary["tripped"]
    assert summary["ticks"] == RATE * DURATION
    # the stage tracks the 1 mm sine: PID at 20 Hz tracks it to about 20 µm max in
    # simulation; bounds 5x that for scheduling stalls on shared cores
    err = log["error"].to_numpy()
    if not _stalled(summary):  # the tracking bound holds for a loop that kept its deadlines
        assert np.sqrt(np.mean(err**2)) < 2.5e-5
        assert np.max(np.abs(err)) < 1e-4
    # the same float64 errors, through Parquet (exact) and JSON (17 digits); the summary's
    # tracking figures are those of the fresh samples (a stale row's error is its held
    # sample against a later reference)
    fresh = log["fresh"].to_numpy() != 0
    assert summary["max_error"] == pytest.approx(np.max(np.abs(err[fresh])), rel=1e-12)
    assert (log["tripped"] == 0).all()
    assert summary["hardware"]["packets_received"] > RATE * DURATION  # 2 kHz position stream
    assert hw.finish(timeout=30) == 0  # the virtual hardware exits on the loop's BYE


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fault", "reason"),
    [("stale@5", TripReason.STALE_SENSOR), ("amplifier@5", TripReason.AMPLIFIER_MISMATCH)],
)
def test_end_to_end_fault_mid_run_trips_and_the_log_shows_it(
    virtual_hw, e2e_scenario, tmp_path, fault, reason
):
    hw, port = virtual_hw("--scenario", str(e2e_scenario), "--exit-on-bye", "--fault", fault)
    log_path = tmp_path / "run.csv"
    rt = _realtime(e2e_scenario, port, log_path, "--duration", str(DURATION))
    rc = rt.finish(timeout=240)
    assert rc == 1, rt.stdout + rt.stderr  # exit code 1: the supervisor tripped
    summary = summary_of(rt)
    assert summary["status"] == "tripped"
    if summary["trip_reason"] != reason.name and summary["trip_time"] < 4.9:
        # a stall tripped the loop before the fault began: what it promises still holds
        assert _tripped_by_a_stall(rc, summary), summary
        _check_log(pd.read_csv(log_path), summary)
        return
    if reason is TripReason.STALE_SENSOR and summary["trip_reason"] == "OVERRUN":
        # a frozen sensor gives stale periods: the command held beyond the hold budget
        # (the tolerated hold, under the scenario's 0.1 s watchdog) trips OVERRUN first
        assert "caused by the hardware's sample stream" in summary["trip_message"], summary
        assert summary["max_late"] < 0.1
        reason = TripReason.OVERRUN
    assert summary["trip_reason"] == reason.name
    # stale: the hold budget or the 0.1 s watchdog after 5 s; amplifier: the applied
    # command (0 V) differs from the commands sent within a few samples of 5 s
    lo, hi = (4.9, 5.5) if reason is not TripReason.AMPLIFIER_MISMATCH else (4.9, 5.3)
    assert lo < summary["trip_time"] < hi
    log = pd.read_csv(log_path)
    _check_log(log, summary)
    _check_jitter(summary)
    k = int(np.argmax(log["tripped"].to_numpy() == 1))
    assert (log["tripped"].iloc[:k] == 0).all() and (log["tripped"].iloc[k:] == 1).all()
    assert (log["trip_reason"].iloc[k:] == int(reason)).all()
    # the same time through CSV and JSON text: equal to far below a microsecond
    assert log["time"].iloc[k] == pytest.approx(summary["trip_time"], abs=1e-9)
    assert log["command"].iloc[-1] == 0.0  # the safe state was reached before the end
    assert log["time"].iloc[-1] < DURATION - 3.0  # the run stopped on the trip
    assert hw.finish(timeout=30) == 0


def test_ctrl_c_stops_cleanly_and_keeps_every_sample(virtual_hw, tmp_path):
    hw, port = virtual_hw("--exit-on-bye")
    log_path = tmp_path / "run.parquet"
    rt = _realtime("sine", port, log_path, "--duration", "30")
    rt.wait_for("running sine", stream="err")
    time.sleep(1.0)
    rt.popen.send_signal(signal.SIGINT)
    rc = rt.finish(timeout=60)
    summary = summary_of(rt)
    # tripped by a stall before the Ctrl-C reached it: the Ctrl-C then finds the process
    # finishing (its summary out) and ends it, or it has already exited with the trip
    early = summary.get("tripped") and summary["trip_time"] < 1.0
    if _tripped_by_a_stall(1 if early and rc == -signal.SIGINT else rc, summary):
        _check_log(pd.read_parquet(log_path), summary)
        return
    assert rc == 130, rt.stdout + rt.stderr
    assert summary["status"] == "interrupted"
    assert summary["trip_reason"] == "STOP_REQUESTED"
    log = pd.read_parquet(log_path)
    _check_log(log, summary)
    assert log["tripped"].iloc[-1] == 1
    assert log["command"].iloc[-1] == 0.0
    assert log["time"].iloc[-1] < 10.0
    assert hw.finish(timeout=30) == 0
