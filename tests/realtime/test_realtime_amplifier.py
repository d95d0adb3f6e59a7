"""Rule 8, AMPLIFIER_MISMATCH: the applied command the hardware reports is checked.

Spec: when the command the amplifier reports applying differs from each of
the last eight commands sent by more than ``amplifier_tolerance`` for
``amplifier_samples`` consecutive fresh samples, the supervisor trips with
``AMPLIFIER_MISMATCH`` (safe state zero) within a few samples, long before
the following error; a report that lags by a few samples, an unreported one
(NaN), or repeated (not fresh) samples do not trip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from supervisor_helpers import TS, make

from servogantry.realtime import FaultSchedule, LoopStatus, parse_fault, simulate_supervised
from servogantry.realtime.supervisor import SupervisorConfig, TripReason


def _step(sup, k, u, applied, fresh=True):
    t_y = k * TS if fresh else 0.0
    return sup.step(k * TS, 0.0, t_y, 0.0, u, applied)


def test_applied_zero_trips_after_the_configured_samples():
    sup = make(rate_max=1e9, amplifier_samples=3)
    last = 0.0
    for k in range(10):  # healthy: the report is the previous command
        last = _step(sup, k, 1.0, last)
    assert not sup.tripped
    for j in range(3):
        assert not sup.tripped, j
        _step(sup, 10 + j, 1.0, 0.0)  # the amplifier ignores the commands
    status = sup.status()
    assert status.reason is TripReason.AMPLIFIER_MISMATCH
    assert status.time == pytest.approx(12 * TS)
    assert _step(sup, 13, 1.0, 0.0) == 0.0  # safe state zero (no brake), even for "stop"
    assert "amplifier_tolerance" in TripReason.AMPLIFIER_MISMATCH.message


def test_lagging_unreported_and_repeated_reports_do_not_trip():
    sup = make(rate_max=1e9, amplifier_tolerance=0.05)
    sent = [0.0]
    for k in range(200):  # a command that changes by 1 V per sample, reported 8 samples late
        u = float(k % 11)
        applied = sent[-8] if len(sent) >= 8 else 0.0
        sent.append(_step(sup, k, u, applied))
    assert not sup.tripped
    for k in range(200, 220):
        _step(sup, k, 5.0, math.nan)  # not reported: rule skipped
        _step(sup, k, 5.0, -9.0, fresh=False)  # a repeated sample: not counted
    assert not sup.tripped
    off = make(rate_max=1e9, amplifier_tolerance=None)
    for k in range(20):
        _step(off, k, 1.0, 0.0)
    assert not off.tripped


def test_a_mismatch_streak_is_reset_by_a_matching_report():
    sup = make(rate_max=1e9, amplifier_samples=3)
    u = 0.0
    for k in range(30):
        applied = 0.0 if k % 3 else u  # two mismatches, then a match, repeatedly
        u = _step(sup, k, 1.0, applied)
    assert not sup.tripped


def test_config_validates_the_new_fields():
    cfg = SupervisorConfig()
    assert (cfg.amplifier_tolerance, cfg.amplifier_samples) == (0.05, 3)
    with pytest.raises(Exception, match="amplifier_samples"):
        SupervisorConfig(amplifier_samples=0)
    with pytest.raises(Exception, match="amplifier_tolerance"):
        SupervisorConfig(amplifier_tolerance=0.0)


@pytest.mark.parametrize("start", [0.3, 0.5, 1.0])
def test_amplifier_fault_trips_within_a_few_samples(start):
    faults = FaultSchedule(faults=(parse_fault(f"amplifier@{start}"),))
    r = simulate_supervised("sine", duration=1.5, Ts=TS, faults=faults)
    assert r.status is LoopStatus.TRIPPED
    assert r.supervisor.reason is TripReason.AMPLIFIER_MISMATCH
    log = r.log
    k_fault = int(round(start / TS))
    k_trip = int(np.argmax(log["tripped"].to_numpy() == 1))
    assert k_fault < k_trip <= k_fault + 5  # within a few samples
    assert (log["trip_reason"].iloc[k_trip:] == int(TripReason.AMPLIFIER_MISMATCH)).all()
    # long before the following error would have: it is still small at the trip
    assert abs(log["error"].iloc[k_trip]) < 0.1 * SupervisorConfig().following_error_max
    assert log["command"].iloc[-1] == 0.0
    np.testing.assert_array_equal(log["seq"], np.arange(len(log)))
