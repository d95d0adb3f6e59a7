"""A real-time path that degrades instead of tripping (docs/realtime.md).

Spec: ``virtual-hw`` starts every client session from a fresh stage (protocol
version 2: the HELLO of a new session resets the stage and its clock) and
refuses a second concurrent client with a message; the loop's overrun policy
holds the last command, skips late releases and trips ``OVERRUN`` only when the
command has been held longer than one period plus ``max_late``; the summary never holds
NaN (an immediate trip included). The end-to-end checks run also next to a
bounded busy-loop neighbour process. Only what the loop promises is asserted
whatever the load: no jitter or tracking bounds (the benchmark measures those).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import re
import socket
import threading
import time

import numpy as np
import pandas as pd
import pytest
from rt_helpers import LOOPBACK, STALL_TRIPS, Process, check_hold_policy, summary_of

from servogantry.models.base import ParameterError
from servogantry.realtime import (
    FaultSchedule,
    HardwareError,
    LoopStatus,
    RealtimeLoop,
    SimulatedHardware,
    Supervisor,
    SupervisorConfig,
    TripReason,
    UdpHardware,
    load_supervised_scenario,
    parse_fault,
    scheduling,
)
from servogantry.realtime import protocol as wire
from servogantry.realtime.loop import DEFAULT_MAX_LATE_PERIODS, MemorySink
from servogantry.realtime.simulate import compile_for

RATE = 1000.0
T = 1.0 / RATE


# --- helpers ------------------------------------------------------------------------------------


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


@pytest.fixture(params=[False, True], ids=["idle", "busy-neighbour"])
def neighbour(request):
    """Nothing, or a process spinning on a core for at most 120 s (always terminated)."""
    if not request.param:
        yield False
        return
    proc = multiprocessing.get_context("spawn").Process(target=_spin, args=(120.0,), daemon=True)
    proc.start()
    try:
        yield True
    finally:
        proc.terminate()
        proc.join(10.0)
        if proc.is_alive():
            proc.kill()
            proc.join(10.0)


def _no_nan(summary_text: str) -> dict:
    """Parse a JSON summary, refusing NaN and infinities; every float in it is finite."""

    def refuse(name):
        raise AssertionError(f"{name} in the summary: {summary_text}")

    summary = json.loads(summary_text, parse_constant=refuse)
    _assert_finite(summary)
    return summary


def _assert_finite(value) -> None:
    if isinstance(value, dict):
        for v in value.values():
            _assert_finite(v)
    elif isinstance(value, list):
        for v in value:
            _assert_finite(v)
    elif isinstance(value, float):
        assert math.isfinite(value)


def check_log(log: pd.DataFrame, summary: dict) -> None:
    """Every sample is in the log, seq without gaps, releases = samples + skipped."""
    assert len(log) == summary["samples"]
    np.testing.assert_array_equal(log["seq"], np.arange(len(log)))
    assert summary["log_dropped"] == 0
    assert summary["samples"] + summary["skipped_ticks"] == summary["ticks"]


def stalled(summary: dict) -> bool:
    return summary["deadline_misses"] > 0 or summary["skipped_ticks"] > 0


def _realtime(scenario, port: int, log, *extra: str) -> Process:
    return Process(["realtime", str(scenario), "--hw", f"udp://{LOOPBACK}:{port}",
                    "--controller", "pid", "--rate", str(int(RATE)), "--log", str(log),
                    *extra])  # fmt: skip


# --- protocol version 2 -------------------------------------------------------------------------


def test_protocol_version_2_refuse_packet_and_version_errors():
    assert wire.VERSION == 2
    kind, code, version, raw = wire.decode(wire.encode_refuse(wire.REFUSE_BUSY, "busy: x" * 40))
    assert (kind, code, version) == (wire.REFUSE, wire.REFUSE_BUSY, 2)
    assert wire.REFUSE_PACKET.size == 204
    assert wire.refuse_message(raw) == ("busy: x" * 40)[:192]  # cut to the fixed field
    old = b"SG" + bytes([1, wire.POSITION]) + bytes(36)
    with pytest.raises(wire.ProtocolError, match="version 1: this side speaks version 2"):
        wire.decode(old)
    assert wire.peek_version(old) == 1 and wire.peek_version(b"XX\x02\x03") is None


def _raw_exchange(port: int, packet: bytes, timeout: float = 2.0) -> list[bytes]:
    """Send one datagram from a fresh socket; the datagrams received within ``timeout``."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((LOOPBACK, 0))
        sock.settimeout(0.05)
        sock.sendto(packet, (LOOPBACK, port))
        got: list[bytes] = []
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                got.append(sock.recv(2048))
            except TimeoutError:
                if got:
                    break
        return got


def test_virtual_hw_answers_an_old_client_with_both_versions(virtual_hw):
    _, port = virtual_hw()
    v1_hello = b"SG" + bytes([1, wire.HELLO]) + bytes(8)
    replies = _raw_exchange(port, v1_hello)
    assert replies, "no reply to a version-1 HELLO"
    kind, code, version, raw = wire.decode(replies[0])
    assert (kind, code, version) == (wire.REFUSE, wire.REFUSE_VERSION, wire.VERSION)
    assert "protocol version 1 not supported" in wire.refuse_message(raw)
    assert "speaks version 2" in wire.refuse_message(raw)


def test_client_names_both_versions_against_other_hardware():
    # hardware of a later protocol version: answers every datagram with a version-3 packet
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as hw:
        hw.bind((LOOPBACK, 0))
        hw.settimeout(0.05)
        stop = threading.Event()

        def answer():
            while not stop.is_set():
                try:
                    _, addr = hw.recvfrom(2048)
                except TimeoutError:
                    continue
                hw.sendto(b"SG" + bytes([3, wire.POSITION]) + bytes(36), addr)

        thread = threading.Thread(target=answer, daemon=True)
        thread.start()
        try:
            client = UdpHardware(LOOPBACK, hw.getsockname()[1], connect_timeout=2.0)
            with pytest.raises(HardwareError, match="protocol version 3, this client speaks "
                                                    "version 2"):  # fmt: skip
                client.open()
        finally:
            stop.set()
            thread.join(5.0)


# --- sessions: a fresh stage each time, one client at a time ------------------------------------


def test_concurrent_second_client_is_refused_and_a_session_ends_on_bye(virtual_hw):
    _, port = virtual_hw("--session-timeout", "30")
    first = UdpHardware(LOOPBACK, port)
    first.open()
    try:
        second = UdpHardware(LOOPBACK, port, connect_timeout=3.0)
        t0 = time.monotonic()
        busy = r"refused the session: busy: another client \(udp://127\.0\.0\.1:\d+\) holds"
        with pytest.raises(HardwareError, match=busy):
            second.open()
        assert time.monotonic() - t0 < 2.5  # refused at once, not a connect timeout
    finally:
        first.close()  # BYE: the session ends
    third = UdpHardware(LOOPBACK, port)
    third.open()  # the next client gets its own session
    third.close()


def test_a_silent_client_loses_its_session_to_the_next(virtual_hw):
    _, port = virtual_hw("--session-timeout", "0.3")
    gone = UdpHardware(LOOPBACK, port)
    gone.open()  # then silent (a killed client sends no BYE)
    time.sleep(0.8)
    nxt = UdpHardware(LOOPBACK, port)
    nxt.open()
    try:
        assert nxt.read_position().sample_time < 0.5  # a new session: the clock restarted
    finally:
        nxt.close()
        gone.close()


def test_cli_second_concurrent_realtime_is_refused(virtual_hw, e2e_scenario, tmp_path):
    _, port = virtual_hw("--scenario", str(e2e_scenario), "--session-timeout", "60")
    first = UdpHardware(LOOPBACK, port)
    first.open()  # holds the session until its BYE
    try:
        second = _realtime(e2e_scenario, port, tmp_path / "b.csv", "--duration", "1")
        assert second.finish(timeout=120) == 2, second.stdout + second.stderr
        text = " ".join((second.stdout + second.stderr).split())
        assert "refused the session: busy: another client" in text, text
    finally:
        first.close()


@pytest.mark.slow
def test_second_session_starts_from_a_fresh_stage(virtual_hw, e2e_scenario, tmp_path, neighbour):
    _, port = virtual_hw("--scenario", str(e2e_scenario))  # stays up between the clients
    for run in range(2):
        log_path = tmp_path / f"run{run}.csv"
        rt = _realtime(e2e_scenario, port, log_path, "--duration", "1.5", "--json")
        rc = rt.finish(timeout=240)
        summary = _no_nan([x for x in rt.out if x.startswith("{")][-1])
        log = pd.read_csv(log_path)
        check_log(log, summary)
        check_hold_policy(log, summary, T)
        # the stage starts where the reference does (0 m), in a clock that starts at 0:
        # before the reset, the second client found the stage 3.41 mm off and tripped at
        # its first sample
        assert abs(log["position"].iloc[0]) < 1e-5, (run, log["position"].iloc[0])
        assert log["sample_time"].iloc[0] < 1.0, (run, log["sample_time"].iloc[0])
        if rc == 1:  # a trip only the machine's load explains
            assert summary["trip_reason"] in STALL_TRIPS and stalled(summary), summary
            assert summary["trip_time"] > 0.01
        else:
            assert rc == 0, rt.stdout + rt.stderr
            assert summary["status"] == "finished" and not summary["tripped"]


# --- the overrun policy in simulated time (deterministic) ---------------------------------------


class StallingHardware(SimulatedHardware):
    """The simulated stage; the loop stalls ``stall`` seconds in sample ``at``'s write
    (the stage runs on with the command held meanwhile)."""

    def __init__(self, scenario, at: int, stall: float, **kw):
        super().__init__(scenario, step=T, **kw)
        self.at = at
        self.stall = stall
        self.writes = 0

    def write_command(self, u: float) -> None:
        if self.writes == self.at:
            self.stage.advance(self.stage.t + self.stall)
        super().write_command(u)
        self.writes += 1


def _sim_loop(hw, n=400, sc=None, config=None, **kw):
    sc = sc or load_supervised_scenario("sine")[0]
    config = config or SupervisorConfig(following_error_max=1e-2, stale_timeout=1.0)
    return RealtimeLoop(hw, compile_for(sc, "pid", T), Supervisor(config, T, sc.axis),
                        sc.trajectory.sample(np.arange(n) * T), RATE, **kw)  # fmt: skip


@pytest.mark.parametrize(
    ("limit", "k", "trips"),
    [(None, DEFAULT_MAX_LATE_PERIODS - 1, False), (None, DEFAULT_MAX_LATE_PERIODS, True),
     (3, 2, False), (3, 3, True), (3, 25, True), (math.inf, 40, False)],
)  # fmt: skip
def test_overrun_trips_when_a_hold_exceeds_one_period_plus_max_late(limit, k, trips):
    sc = load_supervised_scenario("sine")[0]
    hw = StallingHardware(sc, at=100, stall=(k + 0.5) * T)  # k releases pass without a command
    kw = {} if limit is None else {"max_late": limit * T}
    r = _sim_loop(hw, sc=sc, **kw).run()
    max_late = DEFAULT_MAX_LATE_PERIODS * T if limit is None else limit * T
    assert r.max_late == pytest.approx(max_late)
    # the command of sample 99 held until sample 100's left: (k + 1.5) T
    assert r.longest_hold == pytest.approx((k + 1.5) * T, abs=1e-9)
    assert r.deadline_misses == 1 and r.skipped_ticks == k - 1 and r.stale_samples == 0
    log = r.log
    assert log["tick"].diff().max() == k  # the late releases skipped: no catch-up burst
    assert hw.writes == r.samples  # one command per sample: the last one held meanwhile
    summary = r.summary()
    if trips:
        assert r.status is LoopStatus.TRIPPED
        assert r.supervisor.reason is TripReason.OVERRUN
        # latched when the stalled sample's command finally left, (100 + k + 0.5) T
        assert r.supervisor.time == pytest.approx((100 + k + 0.5) * T, abs=1e-9)
        assert log["command"].iloc[-1] == 0.0  # safe state zero reached
        message = summary["trip_message"]
        assert "OVERRUN" in message and "the platform" in message
        assert f"{(k + 1.5):.1f} periods" in message and f"{max_late * 1e3:.3f} ms" in message
    else:
        assert r.status is LoopStatus.FINISHED, r.supervisor.message
        assert r.ticks == 400
    check_hold_policy(log, summary, T)


def test_bad_max_late_is_refused():
    sc = load_supervised_scenario("sine")[0]
    for bad in (-1e-3, math.nan, True, "1"):
        with pytest.raises(ParameterError, match=r"max_late .* number >= 0 s"):
            _sim_loop(SimulatedHardware(sc, step=T), max_late=bad)


# --- the summary never holds NaN ----------------------------------------------------------------


def test_immediate_trip_and_single_sample_summaries_have_no_nan():
    sc = load_supervised_scenario("sine")[0]
    # the symptom of the old virtual-hw: a stage 3.41 mm off trips at the first sample
    off = SimulatedHardware(sc, step=T, initial_state=(3.41e-3, 0.0, 0.0))
    r = _sim_loop(off, sc=sc, config=SupervisorConfig()).run()
    assert r.status is LoopStatus.TRIPPED and r.supervisor.reason is TripReason.FOLLOWING_ERROR
    assert r.supervisor.time == 0.0 and math.isnan(r.rms_error)  # nothing before the trip
    nan_first = SimulatedHardware(sc, step=T, faults=FaultSchedule(faults=(parse_fault("nan@0"),)))
    one = _sim_loop(SimulatedHardware(sc, step=T), n=1)
    r_nan, r_one = _sim_loop(nan_first, sc=sc).run(), one.run()
    assert r_nan.supervisor.reason is TripReason.NON_FINITE_MEASUREMENT
    for result in (r, r_nan, r_one):
        _no_nan(json.dumps(result.summary(), allow_nan=False))  # raises on NaN or infinity
    s = r.summary()
    assert s["rms_error"] is None and s["max_error"] is None
    assert r_one.samples == 1 and r_one.summary()["rate_achieved"] is None  # no rate


def test_cli_immediate_trip_prints_no_nan(virtual_hw, e2e_scenario, tmp_path):
    _, port = virtual_hw("--scenario", str(e2e_scenario), "--fault", "nan@0")
    for extra in (["--json"], []):
        rt = _realtime(e2e_scenario, port, tmp_path / "run.csv", "--duration", "1", *extra)
        assert rt.finish(timeout=240) == 1, rt.stdout + rt.stderr
        # no NaN figure: the table's rows before the supervisor's message, the JSON parsed
        figures = rt.stdout.split("supervisor")[0] if not extra else ""
        assert not re.search(r"\bnan\b", figures, re.IGNORECASE), rt.stdout
        if extra:
            summary = _no_nan([x for x in rt.out if x.startswith("{")][-1])
            assert summary["trip_reason"] == "NON_FINITE_MEASUREMENT"
            assert summary["rms_error"] is None
        else:
            assert "n/a" in rt.stdout  # the table says so instead


# --- end to end with the overrun policy, idle and next to a busy neighbour ----------------------


class StallingUdp(UdpHardware):
    """UDP hardware whose write of sample ``at`` is held back ``stall`` seconds (at least)."""

    def __init__(self, *args, at: int, stall: float, **kw):
        super().__init__(*args, **kw)
        self.at = at
        self.stall = stall
        self.writes = 0

    def enable(self) -> None:
        super().enable()
        self.writes = 0

    def write_command(self, u: float) -> None:
        if self.writes == self.at:
            time.sleep(self.stall)
        self.writes += 1
        super().write_command(u)


def test_wall_clock_stall_of_n_periods_trips_overrun(virtual_hw, e2e_scenario, neighbour):
    _, port = virtual_hw("--scenario", str(e2e_scenario))
    sc, config = load_supervised_scenario(e2e_scenario)
    n_limit = 5
    # a sleep never ends early: at least n_limit releases pass without a command
    hw = StallingUdp(LOOPBACK, port, at=300, stall=(n_limit + 0.5) * T)
    loop = _sim_loop(hw, n=1000, sc=sc, config=config, max_late=n_limit * T, log=MemorySink())
    hw.open()
    try:
        r = loop.run()
    finally:
        hw.close()
    summary = r.summary()
    _no_nan(json.dumps(summary, allow_nan=False))
    log = r.log
    check_log(log, summary)
    check_hold_policy(log, summary, T)
    tripped = log["tripped"].to_numpy() != 0
    assert tripped.any(), "no trip after a stall of more than n_limit periods"
    first_trip = int(np.argmax(tripped))
    stalled_seq = hw.at  # writes count from the first sample (enable() resets them)
    if first_trip <= stalled_seq:
        # the load tripped the loop before the stall: explained by the loop's own figures
        assert summary["trip_reason"] in STALL_TRIPS and stalled(summary), summary
        return
    assert r.supervisor.reason is TripReason.OVERRUN, r.supervisor.message
    assert first_trip == stalled_seq + 1  # latched right after the stalled sample
    assert r.longest_hold > (n_limit + 1) * T
    assert "held" in summary["trip_message"] and "the platform" in summary["trip_message"]


@pytest.mark.slow
@pytest.mark.parametrize("fault", [None, "stale@1.5"])
def test_end_to_end_promises_hold_under_load(virtual_hw, e2e_scenario, tmp_path, neighbour, fault):
    args = ("--scenario", str(e2e_scenario)) + (("--fault", fault) if fault else ())
    hw, port = virtual_hw(*args, "--exit-on-bye")
    log_path = tmp_path / "run.parquet"
    rt = _realtime(e2e_scenario, port, log_path, "--duration", "3", "--json")
    rc = rt.finish(timeout=240)
    summary = _no_nan([x for x in rt.out if x.startswith("{")][-1])
    log = pd.read_parquet(log_path)
    check_log(log, summary)
    check_hold_policy(log, summary, T)
    assert summary["max_late_source"] == "simulation" and summary["max_late"] > 0
    # a frozen sensor trips the watchdog, or OVERRUN once its stale periods have held the
    # command beyond the budget (the tolerated hold, under the scenario's 0.1 s watchdog)
    sample_stream = "caused by the hardware's sample stream" in summary["trip_message"]
    fault_trip = (
        fault
        and summary["trip_time"] > 1.5
        and (
            summary["trip_reason"] == "STALE_SENSOR"
            or (summary["trip_reason"] == "OVERRUN" and sample_stream)
        )
    )
    if summary["tripped"] and not fault_trip:
        # the load tripped it (a stale sensor included, before any fault's watchdog could):
        # the loop's figures say so
        assert rc == 1 and summary["trip_reason"] in STALL_TRIPS and stalled(summary), summary
        assert fault is None or summary["trip_time"] < 1.6 + 0.05
    elif fault is None:
        assert rc == 0 and summary["status"] == "finished", rt.stdout + rt.stderr
        assert summary["ticks"] == 3 * RATE
    else:  # the supervisor trips on the injected fault (0.1 s watchdog of the scenario)
        assert rc == 1 and summary["trip_reason"] in ("STALE_SENSOR", "OVERRUN"), summary
        assert 1.5 < summary["trip_time"] < 2.5
        assert log["command"].iloc[-1] == 0.0
    assert hw.finish(timeout=30) == 0


# --- priority, CPU affinity, locked memory ------------------------------------------------------


def test_cpu_lists_are_checked():
    allowed = sorted(scheduling.os.sched_getaffinity(0))
    assert scheduling.parse_cpus(str(allowed[0])) == {allowed[0]}
    assert scheduling.parse_cpus(f"{allowed[0]}-{allowed[-1]}") == set(allowed)
    for bad, words in [("x", "CPU numbers or ranges"), ("1-0", "CPU numbers or ranges"),
                       ("4096", "CPU 4096 is not available")]:  # fmt: skip
        with pytest.raises(ParameterError, match=words):
            scheduling.parse_cpus(bad)
    with pytest.raises(ParameterError, match="--priority = 0: must be an integer in 1-99"):
        scheduling.set_priority(0)


def test_refusals_are_explained_and_fail_or_warn(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(scheduling.os, "sched_setscheduler", refuse)
    words = r"--priority 80: the OS refused real-time priority SCHED_FIFO \(EPERM"
    with pytest.raises(scheduling.RealtimeSetupError, match=words):
        scheduling.apply_realtime_setup(priority=80)
    before = scheduling.os.sched_getaffinity(0)
    setup = scheduling.apply_realtime_setup(priority=80, cpus={min(before)}, strict=False)
    try:
        assert len(setup.warnings) == 1 and "CAP_SYS_NICE" in setup.warnings[0]
        assert setup.applied == [f"pinned to CPU {min(before)}"]  # the rest is still applied
        assert scheduling.os.sched_getaffinity(0) == {min(before)}
    finally:
        setup.restore()
    assert scheduling.os.sched_getaffinity(0) == before


@pytest.mark.slow
def test_cli_priority_refused_fails_clearly_unless_warn(virtual_hw, e2e_scenario, tmp_path):
    """The OS decides: --priority either runs (permitted) or fails with exit 2 and a reason."""
    _, port = virtual_hw("--scenario", str(e2e_scenario))
    rt = _realtime(e2e_scenario, port, tmp_path / "run.csv", "--duration", "0.5", "--json",
                   "--priority", "10", "--cpu", "0-1", "--lock-memory")  # fmt: skip
    rc = rt.finish(timeout=240)
    text = " ".join((rt.stdout + rt.stderr).split())
    if rc == 2:
        assert "the OS refused" in text and "--if-refused warn" in text, text
    else:
        assert "SCHED_FIFO priority 10" in text and "memory locked" in text, text
        assert rc in (0, 1)
        summary_of(rt)
    bad = _realtime(e2e_scenario, port, tmp_path / "bad.csv", "--priority", "100")
    assert bad.finish(timeout=120) == 2
    assert "--priority = 100: must be an integer in 1-99" in " ".join(bad.stdout.split())
