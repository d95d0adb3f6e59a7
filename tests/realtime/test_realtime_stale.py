"""Stale periods, the loop clocked by the hardware's samples, the hold budget in seconds.

Spec (docs/realtime.md, "The real-time loop", "The overrun policy"): a period
without a fresh sample is stale: counted (``stale_samples``, ``stale_share``,
the log's ``fresh``), the controller not stepped, the last command held; with
``sync="hardware"`` a period is released by its sample, whose period comes from
its sample time; ``OVERRUN`` trips when the command has been held longer than
one period plus ``max_late``, with a message naming the cause and the numbers.
Wall-clock runs assert only what the loop promises whatever the load.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from servogantry.realtime import (
    FaultSchedule,
    HardwareInterface,
    LoopStatus,
    Measurement,
    RealtimeLoop,
    SimulatedHardware,
    Supervisor,
    SupervisorConfig,
    TripReason,
    load_supervised_scenario,
    parse_fault,
)
from servogantry.realtime.loop import MemorySink
from servogantry.realtime.simulate import compile_for

RATE = 1000.0
T = 1.0 / RATE
SC = load_supervised_scenario("sine")[0]
CONFIG = SupervisorConfig(following_error_max=1e-2, stale_timeout=1.0)


def _loop(hw, n=400, **kw):
    return RealtimeLoop(hw, compile_for(SC, "pid", T), Supervisor(CONFIG, T, SC.axis),
                        SC.trajectory.sample(np.arange(n) * T), RATE, **kw)  # fmt: skip


def _lossy(start: int, stop: int) -> SimulatedHardware:
    """The simulated stage whose position packets of samples ``start .. stop - 1`` are lost."""
    fault = parse_fault(f"loss@{(start - 0.5) * T}-{(stop - 0.5) * T}")
    return SimulatedHardware(SC, step=T, faults=FaultSchedule(faults=(fault,)))


def _replay_fresh(log) -> np.ndarray:
    """The controller's output replayed on the fresh rows only, by a runtime of its own; the
    first fresh row after a gap has its velocity difference span the gap's periods (written
    out: the low-pass estimator's last position moved along the difference)."""
    rt = compile_for(SC, "pid", T).runtime()
    ref = SC.trajectory.sample(np.arange(int(log["tick"].max()) + 1) * T)
    out = np.full(len(log), np.nan)
    last = None
    for i, (fresh, y, tick) in enumerate(
        zip(log["fresh"], log["position"], log["tick"], strict=True)
    ):
        if fresh:
            if last is not None and tick - last > 1:
                vs = rt.velocity_state
                vs[0] = y - (y - vs[0]) / (tick - last)
            out[i] = rt.step(y, tick * T, ref[tick])
            last = tick
    return out


def test_stale_periods_are_counted_held_and_never_fed_to_the_controller():
    r = _loop(_lossy(200, 230), max_late=math.inf).run()
    assert r.status is LoopStatus.FINISHED, r.supervisor.message
    log = r.log
    stale = log["fresh"].to_numpy() == 0
    assert r.stale_samples == 30 == stale.sum()
    assert list(log.index[stale]) == list(range(200, 230))
    summary = r.summary()
    assert summary["stale_samples"] == 30 and summary["stale_share"] == pytest.approx(30 / 400)
    command = log["controller_command"].to_numpy()
    assert (command[200:230] == command[199]).all()  # the last command held
    # replayed on the fresh samples alone, the controller gives every fresh command: had a
    # stale one been fed to it, its integrator would differ from there on
    replay = _replay_fresh(log)
    np.testing.assert_allclose(command[~stale], replay[~stale], rtol=0, atol=1e-12)
    assert r.longest_hold == pytest.approx(31 * T, abs=1e-9)  # 199's command until 230's


def test_stale_periods_beyond_the_budget_trip_overrun_naming_the_sample_stream():
    r = _loop(_lossy(200, 230), max_late=5 * T).run()
    assert r.status is LoopStatus.TRIPPED and r.supervisor.reason is TripReason.OVERRUN
    # 199's command left at 199 T; at the wake-up of 206 it has been held 7 T > T + 5 T
    assert r.supervisor.time == pytest.approx(206 * T, abs=1e-9)
    message = r.summary()["trip_message"]
    assert "OVERRUN" in message and "the hardware's sample stream" in message
    assert "6 period(s) in a row without a new sample" in message
    assert "held 7.000 ms (7.0 periods)" in message and "1.000 + 5.000 ms" in message
    assert r.log["command"].iloc[-1] == 0.0  # safe state zero


class StreamingStage(HardwareInterface):
    """Samples in wall-clock time every ``sample_period`` (sample k latched at
    ``k sample_period`` of its own clock, available from then on), the samples
    ``withheld`` never delivered; position: the reference's start (0 m)."""

    def __init__(self, sample_period: float, withheld=range(0)):
        self.sample_period = sample_period
        self.withheld = set(withheld)
        self.start = time.perf_counter()
        self.last = Measurement(0.0, -math.inf, -1, 1)
        self.commands = 0

    def read_position(self) -> Measurement:
        k = int((time.perf_counter() - self.start) / self.sample_period)
        while k > self.last.seq and k in self.withheld:
            k -= 1
        if k > self.last.seq:
            self.last = Measurement(0.0, k * self.sample_period, k, 1)
        return self.last

    def write_command(self, u: float) -> None:
        self.commands += 1

    def enable(self) -> None:
        pass

    def disable(self) -> None:
        pass


@pytest.mark.parametrize("ratio", [1, 2], ids=["stream-at-rate", "stream-twice-as-fast"])
def test_sync_hardware_releases_each_period_by_its_sample(ratio):
    hw = StreamingStage(T / ratio, withheld=range(150 * ratio, 170 * ratio + 1))
    r = _loop(hw, n=300, sync="hardware", max_late=math.inf, log=MemorySink(), lead=0.0).run()
    log = r.log
    assert r.sync == "hardware" and r.status is LoopStatus.FINISHED
    fresh = log[log["fresh"] != 0]
    first = fresh["sample_time"].iloc[0]
    # the period of a fresh sample is its sample time's (whatever the load made the loop do)
    expected = np.floor((fresh["sample_time"] - first) / T + 0.25).astype(int)
    np.testing.assert_array_equal(fresh["tick"].to_numpy(), expected.to_numpy())
    assert (np.diff(log["tick"]) >= 1).all() and (np.diff(fresh["hw_seq"]) > 0).all()
    # no sample exists for the periods within the withheld sample times [150 T, 170 T]
    # (one period of margin each side): every one the loop ran is stale
    lo, hi = (math.floor((x * T - first) / T + 0.25) for x in (150, 170))
    withheld_ticks = log["tick"].between(lo + 1, hi - 1)
    assert hi - lo >= 19
    assert (log.loc[withheld_ticks, "fresh"] == 0).all()
    assert r.stale_samples == (log["fresh"] == 0).sum()
    assert r.summary()["stale_share"] == pytest.approx(r.stale_samples / r.samples)
    assert r.ticks <= 300 and r.samples + r.skipped_ticks == r.ticks
    assert hw.commands == r.samples  # one command a period, stale ones re-sent


def test_sync_hardware_needs_wall_clock_hardware_and_bad_options_are_named():
    from servogantry.models.base import ParameterError

    with pytest.raises(ParameterError, match="sync = 'hardware' needs hardware"):
        _loop(SimulatedHardware(SC, step=T), sync="hardware")
    with pytest.raises(ParameterError, match="sync = 'drive'"):
        _loop(SimulatedHardware(SC, step=T), sync="drive")
    with pytest.raises(ParameterError, match="stale = 'zero'"):
        _loop(SimulatedHardware(SC, step=T), stale="zero")
