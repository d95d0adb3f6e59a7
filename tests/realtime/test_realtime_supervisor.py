"""The safety supervisor kernel: detection rules, command shaping, latching.

Spec (issue 8, module docstring of ``realtime.supervisor``): soft limits with a
controlled stop, following-error limit, clamp at u_max and a rate limit, a
watchdog on stale sensor data, a NaN/inf guard on every input and on the
controller's output; on a trip the command goes to the safe state (zero or a
controlled stop), the trip latches until reset and reports reason and time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from supervisor_helpers import RATE_RTOL, TS, healthy, make, run

from servogantry.realtime.supervisor import (
    Supervisor,
    SupervisorConfig,
    TripReason,
    initial_state,
    supervisor_step,
)

# --- detection rules, one at a time -------------------------------------------------------------


def test_healthy_stream_passes_the_clamped_rate_limited_command():
    sup = make(rate_max=100.0)  # 0.1 V per sample
    u = run(sup, [healthy(k, u=0.35) for k in range(6)])
    np.testing.assert_allclose(u, [0.1, 0.2, 0.3, 0.35, 0.35, 0.35], rtol=RATE_RTOL)
    assert not sup.tripped
    assert sup.status().reason is TripReason.NONE
    assert math.isnan(sup.status().time)
    sup2 = make(rate_max=1e9, u_max=2.0)
    assert run(sup2, [healthy(0, u=50.0), healthy(1, u=-1e300)]) == [2.0, -2.0]  # the clamp


@pytest.mark.parametrize(
    ("bad", "reason"),
    [
        ({"y": math.nan}, TripReason.NON_FINITE_MEASUREMENT),
        ({"y": math.inf}, TripReason.NON_FINITE_MEASUREMENT),
        ({"t_y": math.nan}, TripReason.NON_FINITE_MEASUREMENT),
        ({"yd": math.nan}, TripReason.NON_FINITE_REFERENCE),
        ({"yd": -math.inf}, TripReason.NON_FINITE_REFERENCE),
        ({"u": math.nan}, TripReason.NON_FINITE_COMMAND),
        ({"u": math.inf}, TripReason.NON_FINITE_COMMAND),
        # max_speed raised where the step from rest would otherwise be an encoder jump
        ({"y": 0.021, "yd": 0.021, "max_speed": 50.0}, TripReason.SOFT_LIMIT),
        ({"y": -0.0201, "yd": -0.0201, "max_speed": 50.0}, TripReason.SOFT_LIMIT),
        ({"y": 6e-4, "max_speed": 50.0}, TripReason.FOLLOWING_ERROR),  # yd stays 0
        ({"y": 4e-4, "t_y": 4 * TS + 5e-4}, TripReason.ENCODER_JUMP),  # 0.8 m/s > 0.5 m/s
    ],
)
def test_each_rule_trips_on_its_sample_with_its_reason(bad, reason):
    sup = make(**({"max_speed": bad["max_speed"]} if "max_speed" in bad else {}))
    run(sup, [healthy(k) for k in range(5)])
    k = 5
    t, y, t_y, yd, u = healthy(k)
    sample = (t, bad.get("y", y), bad.get("t_y", t_y), bad.get("yd", yd), bad.get("u", u))
    sup.step(*sample)
    status = sup.status()
    assert status.tripped
    assert status.reason is reason
    assert status.time == t
    assert reason.name in status.message


def test_watchdog_trips_on_the_first_sample_past_the_timeout():
    sup = make(stale_timeout=5e-3)
    run(sup, [healthy(k) for k in range(3)])  # last fresh sample at t = 2 ms
    t_fresh = 2 * TS
    for k in range(3, 20):
        t = k * TS
        sup.step(t, 0.0, t_fresh, 0.0, 0.1)  # the sensor repeats itself
        rule = t - t_fresh > 5e-3
        assert sup.tripped == rule, f"t = {t}"
        if rule:
            break
    assert sup.status().reason is TripReason.STALE_SENSOR
    assert sup.status().time == pytest.approx(
        8 * TS, abs=1e-15
    )  # first t - 2 ms > 5 ms (k TS, rounded)


def test_a_sensor_that_stops_after_one_sample_trips_the_watchdog():
    sup = make(stale_timeout=2e-3)
    for k in range(5):
        sup.step(k * TS, 0.0, 0.0, 0.0, 0.0)  # one sample, then repeats
    assert sup.status().reason is TripReason.STALE_SENSOR
    assert sup.status().time == pytest.approx(
        3 * TS, abs=1e-15
    )  # first t > 0 + 2 ms (k TS, rounded)


def test_out_of_order_sample_is_not_fresh():
    sup = make(stale_timeout=2e-3)
    run(sup, [healthy(k) for k in range(5)])
    sup.step(5 * TS, 0.0, 1 * TS, 0.0, 0.0)  # older than the last one
    sup.step(6 * TS, 0.0, 2 * TS, 0.0, 0.0)
    assert not sup.tripped
    sup.step(7 * TS, 0.0, 3 * TS, 0.0, 0.0)  # 7 ms - 4 ms > 2 ms
    assert sup.status().reason is TripReason.STALE_SENSOR


def test_rule_priority_sensor_first():
    sup = make()
    sup.step(0.0, math.nan, 0.0, math.nan, math.nan)
    assert sup.status().reason is TripReason.NON_FINITE_MEASUREMENT
    sup = make()
    sup.step(0.0, 0.5, 0.0, 0.0, math.nan)  # beyond the soft limit and a following error
    assert sup.status().reason is TripReason.SOFT_LIMIT


# --- safe state ---------------------------------------------------------------------------------


def test_zero_safe_state_ramps_to_zero_at_the_rate_limit_and_latches():
    sup = make(safe_state="zero", rate_max=1000.0)  # 1 V per sample
    run(sup, [healthy(k, u=5.0) for k in range(8)])  # reaches 5 V
    u = [sup.step(k * TS, 0.0, k * TS, 6e-4, 5.0) for k in range(8, 16)]  # following error
    # steps of du = 1 V in doubles: exact to rounding
    np.testing.assert_allclose(u, [4.0, 3.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert sup.status().reason is TripReason.FOLLOWING_ERROR
    assert sup.status().time == 8 * TS
    assert sup.safe
    # healthy inputs again: still latched, still zero
    assert run(sup, [healthy(k, u=5.0) for k in range(16, 20)]) == [0.0] * 4
    assert sup.status().reason is TripReason.FOLLOWING_ERROR
    sup.reset()
    assert not sup.tripped
    assert sup.step(20 * TS, 0.0, 20 * TS, 0.0, 5.0) == pytest.approx(1.0, rel=RATE_RTOL)


def test_controlled_stop_brakes_against_the_velocity_then_zero():
    sup = make(stop_gain=10.0, velocity_filter=0.0, rate_max=1e6)
    v = 0.1  # m/s, runaway towards the upper limit
    y = [0.0195 + v * k * TS for k in range(12)]
    u = [sup.step(k * TS, y[k], k * TS, y[k], 0.5) for k in range(12)]
    k_trip = next(k for k in range(12) if y[k] > 0.02)
    assert sup.status().reason is TripReason.SOFT_LIMIT
    assert sup.status().time == pytest.approx(k_trip * TS, abs=1e-15)  # the same product k Ts
    np.testing.assert_allclose(u[k_trip:], -10.0 * v, rtol=1e-9)  # u = -stop_gain v_hat
    # the stage stops: fresh samples at rest end the stop
    yk = y[-1]
    u_after = [sup.step((12 + j) * TS, yk, (12 + j) * TS, yk, 0.5) for j in range(3)]
    assert u_after == [0.0, 0.0, 0.0]
    assert sup.safe


def test_stop_falls_back_to_zero_when_the_sensor_fails_or_time_runs_out():
    sup = make(stop_gain=10.0, velocity_filter=0.0, rate_max=1e6)
    sup.step(0.0, 0.0, 0.0, 0.0, 0.0)
    sup.step(TS, 1e-4, TS, 0.0, 0.0)
    sup.request_stop(TS)
    assert sup.status().reason is TripReason.STOP_REQUESTED
    assert sup.step(2 * TS, 2e-4, 2 * TS, 0.0, 0.0) < 0.0  # braking
    assert sup.step(3 * TS, math.nan, 3 * TS, 0.0, 0.0) == 0.0  # sensor lost: zero
    assert sup.status().reason is TripReason.STOP_REQUESTED  # the first reason is kept
    sup = make(stop_gain=10.0, velocity_filter=0.0, rate_max=1e6, stop_timeout=3e-3)
    y = 0.0
    for k in range(10):
        y += 1e-4  # never stops
        u = sup.step(k * TS, y, k * TS, y if k < 2 else 0.0, 0.0)
    assert sup.status().reason is TripReason.FOLLOWING_ERROR
    assert u == 0.0  # stop_timeout passed


def test_sensor_trips_go_to_zero_even_in_stop_mode():
    sup = make(safe_state="stop", rate_max=1e6)
    run(sup, [healthy(k, u=2.0) for k in range(3)])
    assert sup.step(3 * TS, math.nan, 3 * TS, 0.0, 2.0) == 0.0


def test_wrapper_matches_the_kernel():
    cfg = SupervisorConfig(rate_max=500.0)
    sup = Supervisor(cfg, TS)
    p = cfg.to_array(TS)
    s = initial_state()
    rng = np.random.default_rng(3)
    for k in range(200):
        args = (k * TS, 1e-4 * rng.standard_normal(), k * TS, 0.0, rng.normal(0, 3))
        assert sup.step(*args) == supervisor_step(p, s, *args)
    np.testing.assert_array_equal(sup.state, s)


# --- property: over any inputs the command respects the clamp and the rate, trips latch --------

_values = st.one_of(
    st.floats(-0.03, 0.03),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0]),
)
_commands = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308]),
)
_sample = st.tuples(
    st.sampled_from(["fresh", "stale", "back", "nan"]),  # what the sensor's timestamp does
    _values,  # y
    _values,  # yd
    _commands,  # controller output
)


@settings(max_examples=200, deadline=None)
@given(
    samples=st.lists(_sample, min_size=1, max_size=150),
    u_max=st.floats(0.1, 20.0),
    rate_max=st.floats(1.0, 1e5),
    safe_state=st.sampled_from(["stop", "zero"]),
    stop_gain=st.floats(0.0, 1e3),
)
def test_property_clamp_rate_and_latch_hold_for_any_input(
    samples, u_max, rate_max, safe_state, stop_gain
):
    sup = Supervisor(
        SupervisorConfig(u_max=u_max, rate_max=rate_max, safe_state=safe_state,
                         stop_gain=stop_gain, stale_timeout=3 * TS),
        Ts=TS,
    )  # fmt: skip
    du = rate_max * TS
    u_prev = 0.0
    t_y = 0.0
    latched = None
    for k, (clock, y, yd, uc) in enumerate(samples):
        t_y = {"fresh": t_y + TS, "stale": t_y, "back": t_y - TS, "nan": math.nan}[clock]
        u = sup.step(k * TS, y, t_y if math.isfinite(t_y) else math.nan, yd, uc)
        if not math.isfinite(t_y):
            t_y = k * TS
        assert math.isfinite(u)
        assert abs(u) <= u_max
        assert abs(u - u_prev) <= du * (1 + RATE_RTOL)
        u_prev = u
        status = sup.status()
        if latched is not None:
            assert status.tripped
            assert (status.reason, status.time) == latched
        elif status.tripped:
            latched = (status.reason, status.time)
