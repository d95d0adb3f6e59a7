"""The fixed-rate loop: timing statistics, miss counting, non-blocking logging, stopping.

Wall-clock runs here are short (0.3-0.5 s) against in-process fake hardware.
Timing assertions are sanity bounds only: the machines are shared.
"""

from __future__ import annotations

import json
import math
import threading
import time

import numpy as np
import pytest

from servogantry.models.base import ParameterError
from servogantry.realtime import (
    HardwareInterface,
    LoopStatus,
    Measurement,
    RealtimeLoop,
    Supervisor,
    SupervisorConfig,
    TripReason,
)
from servogantry.realtime.loop import LogSink, MemorySink, control_sample
from servogantry.realtime.simulate import compile_for
from servogantry.realtime.supervisor import supervisor_step
from servogantry.simulation.scenario import load_scenario

RATE = 1000.0
T = 1.0 / RATE
SCENARIO = load_scenario("sine")


class FakeStage(HardwareInterface):
    """Reports the reference's start (0 m) freshly each read; can stall on chosen samples."""

    def __init__(self, stall_at=(), stall=0.0):
        self.stall_at = set(stall_at)
        self.stall = stall
        self.commands: list[float] = []
        self.enabled = 0
        self._seq = 0

    def read_position(self) -> Measurement:
        self._seq += 1
        return Measurement(0.0, time.perf_counter(), self._seq, 1)

    def write_command(self, u: float) -> None:
        if len(self.commands) in self.stall_at:
            time.sleep(self.stall)
        self.commands.append(u)

    def enable(self) -> None:
        self.enabled += 1

    def disable(self) -> None:
        self.enabled -= 1


def make_loop(hw, n=300, log=None, controller="pid", **kw):
    # the overrun trip is tested in test_realtime_degrade.py; here a loaded machine that
    # deschedules the loop for 10 periods must not end a run that tests something else
    kw.setdefault("max_late", math.inf)
    hold = SCENARIO.replace(trajectory={"kind": "hold"})
    compiled = compile_for(hold, controller, T)
    sup = Supervisor(SupervisorConfig(stale_timeout=0.1), T, hold.axis)
    ref = hold.trajectory.sample(np.arange(n) * T)
    return RealtimeLoop(hw, compiled, sup, ref, RATE, log=log, **kw)


# --- the loop -----------------------------------------------------------------------------------


def test_fused_kernel_matches_runtime_and_supervisor():
    compiled = compile_for(SCENARIO, "pid", T)
    rt_a, rt_b = compiled.runtime(), compiled.runtime()
    cfg = SupervisorConfig(following_error_max=1.0, max_speed=100.0)
    sa, sb = Supervisor(cfg, T), Supervisor(cfg, T)
    ref = SCENARIO.trajectory.sample(np.arange(200) * T)
    out = np.zeros(2)
    rng = np.random.default_rng(1)
    for k in range(200):
        y = 1e-3 * rng.standard_normal()
        u_b = control_sample(compiled.kind, compiled.params, rt_b.state, compiled.velocity_params,
                             rt_b.velocity_state, rt_b.signals, sb.params, sb.state, y, k * T,
                             ref[k], k * T, k * T, out)  # fmt: skip
        u_a = supervisor_step(sa.params, sa.state, k * T, y, k * T, ref[k, 0],
                              rt_a.step(y, k * T, ref[k]))  # fmt: skip
        assert u_a == u_b
        assert out[1] == rt_a.velocity
    np.testing.assert_array_equal(rt_a.state, rt_b.state)


def test_loop_runs_at_rate_and_reports_jitter():
    hw = FakeStage()
    r = make_loop(hw, n=300, log=MemorySink()).run()
    assert r.status is LoopStatus.FINISHED
    assert r.samples == r.ticks - r.skipped_ticks
    assert r.ticks == 300
    assert len(hw.commands) == r.samples
    assert hw.enabled == 0  # enabled once, disabled at the end
    log = r.log
    np.testing.assert_array_equal(log["seq"], np.arange(r.samples))
    for name in ("jitter_p50", "jitter_p99", "jitter_max"):
        assert math.isfinite(getattr(r, name))
    assert r.jitter_p50 <= r.jitter_p99 <= r.jitter_max
    # sanity bounds only (shared cores): the median sample wakes within 1 ms, and the
    # rate is what the schedule promises: samples on the release grid, a late release
    # skipped (a busy machine skips some), so RATE x (samples - 1) / (ticks - 1), to 10 %
    assert 0.0 <= r.jitter_p50 < 1e-3
    promised = RATE * (r.samples - 1) / (r.ticks - 1)
    assert abs(r.rate_achieved - promised) < 0.1 * promised
    s = r.summary()
    json.dumps(s)  # JSON-ready
    assert s["status"] == "finished" and s["deadline_misses"] == r.deadline_misses


def test_missed_deadlines_are_counted_and_late_releases_skipped():
    # the hardware stalls 3.5 periods on samples 50 and 120
    hw = FakeStage(stall_at=(50, 120), stall=3.5 * T)
    r = make_loop(hw, n=300, log=MemorySink()).run()
    assert r.status is LoopStatus.FINISHED
    assert r.deadline_misses >= 2
    assert r.skipped_ticks >= 4  # at least 2 x 2 whole periods lost, skipped, not burst
    assert r.samples + r.skipped_ticks == 300
    log = r.log
    np.testing.assert_array_equal(log["seq"], np.arange(r.samples))  # seq: no gaps
    assert log["tick"].diff().max() >= 3  # tick jumps over the skipped releases


class SlowSink(LogSink):
    """A sink that takes 0.1 s per write (a slow disk)."""

    def __init__(self):
        self.rows = 0

    def write(self, block):
        time.sleep(0.1)
        self.rows += block.shape[0]


def test_a_slow_log_never_stalls_the_loop():
    sink = SlowSink()
    r = make_loop(FakeStage(), n=500, log=sink).run()
    assert r.status is LoopStatus.FINISHED
    assert r.log_dropped == 0
    assert sink.rows == r.samples  # everything written in the end
    # what the loop promises, whatever the machine's load: every release was either run
    # or reported as skipped (a loaded machine skips some; none goes unaccounted)
    assert r.samples + r.skipped_ticks == 500


def test_stop_request_is_a_supervised_stop_and_a_second_one_ends_at_once():
    loop = make_loop(FakeStage(), n=5000, log=MemorySink())
    threading.Timer(0.2, loop.stop).start()
    r = loop.run()
    assert r.status is LoopStatus.INTERRUPTED
    assert r.supervisor.reason is TripReason.STOP_REQUESTED
    assert r.samples < 1000
    assert r.log["tripped"].iloc[-1] == 1
    loop = make_loop(FakeStage(), n=5000, log=MemorySink(), after_trip=10.0)
    threading.Timer(0.2, loop.stop).start()
    threading.Timer(0.3, loop.stop).start()
    r = loop.run()
    assert r.status is LoopStatus.INTERRUPTED
    assert r.samples < 1000  # not the 10 s of after_trip


def test_loop_validates_its_inputs():
    hw = FakeStage()
    compiled = compile_for(SCENARIO, "pid", T)
    sup = Supervisor(SupervisorConfig(), T)
    ref = np.zeros((10, 3))
    with pytest.raises(ParameterError, match="rate"):
        RealtimeLoop(hw, compiled, sup, ref, rate=-1.0)
    with pytest.raises(ParameterError, match="shape"):
        RealtimeLoop(hw, compiled, sup, np.zeros((10, 2)), RATE)
    with pytest.raises(ParameterError, match="controller was compiled for Ts"):
        RealtimeLoop(hw, compile_for(SCENARIO, "pid", 2 * T), sup, ref, RATE)
    with pytest.raises(ParameterError, match="supervisor was built for Ts"):
        RealtimeLoop(hw, compiled, Supervisor(SupervisorConfig(), 2 * T), ref, RATE)
