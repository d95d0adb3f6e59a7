"""The supervisor in simulation: each fault trips within one sample of its detection rule.

``simulate_supervised`` runs the real-time loop's code over the compiled plant in
simulated time. For each fault the detection rule of ``realtime.supervisor`` is
evaluated independently on the logged inputs (numpy over the log), and the trip
must come on that sample or the next, with the right reason; then the command must
go to the safe state (a ramp to zero at the rate limit, or the controlled stop).
Runs are short (1 kHz, at most 1.5 s).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

import servogantry as sg
from servogantry.controllers import CustomController
from servogantry.models.parameters import Sensor
from servogantry.realtime import (
    FaultSchedule,
    LoopStatus,
    SupervisorConfig,
    TripReason,
    parse_fault,
    simulate_supervised,
)
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario

TS = 1e-3
CFG = SupervisorConfig()


def faults(*specs: str, seed: int = 0) -> FaultSchedule:
    return FaultSchedule(faults=tuple(parse_fault(s) for s in specs), seed=seed)


def first(mask) -> int:
    """Index of the first True (the rule's sample)."""
    mask = np.asarray(mask, dtype=bool)
    assert mask.any(), "the detection rule never holds"
    return int(np.argmax(mask))


def trip_sample(result, reason: TripReason, k_rule: int) -> int:
    """Check the trip against the rule's sample; returns the trip's sample index."""
    log = result.log
    assert result.status is LoopStatus.TRIPPED
    assert result.supervisor.reason is reason
    k_trip = first(log["tripped"].to_numpy() == 1)
    # the issue: within one sample of the documented detection rule
    assert k_rule <= k_trip <= k_rule + 1, (k_rule, k_trip)
    assert log["trip_reason"].iloc[k_trip] == int(reason)
    assert (log["trip_reason"].iloc[k_trip:] == int(reason)).all()  # latched
    assert result.supervisor.time == log["time"].iloc[k_trip]
    np.testing.assert_array_equal(log["seq"], np.arange(len(log)))  # every sample logged
    return k_trip


def assert_ramped_to_zero(result, k_trip: int, cfg: SupervisorConfig = CFG,
                          applied: bool = True) -> None:  # fmt: skip
    """After the trip: |u| falls at the rate limit to exactly 0 and stays; the stage gets 0."""
    u = result.log["command"].to_numpy()
    du = cfg.rate_max * TS
    u0 = u[k_trip - 1]
    n_ramp = math.ceil(abs(u0) / du - 1e-9)
    expected = np.sign(u0) * np.maximum(abs(u0) - du * np.arange(1, len(u) - k_trip + 1), 0.0)
    # each ramp step is u_prev -+ du: rounding of a double per step
    np.testing.assert_allclose(u[k_trip:], expected, rtol=0, atol=1e-12)
    assert (u[k_trip + n_ramp :] == 0.0).all()
    if applied:
        u_applied = result.truth["u_applied"].to_numpy()
        assert (u_applied[k_trip + n_ramp + 1 :] == 0.0).all()  # the amplifier holds zero


def test_supervised_loop_reproduces_the_simulator():
    # an encoder without quantisation: the two formulations agree to rounding (the
    # virtual stage integrates with RK4: the simulator too, here)
    sc = load_scenario("sine").replace(sensor=Sensor(resolution=0.0), duration=0.5,
                                       integrator=Integrator(method="rk4"))  # fmt: skip
    ref = sg.simulate(sc.controller("pid"), **sc.simulate_kwargs())
    r = simulate_supervised(sc, "pid", supervisor=SupervisorConfig(rate_max=1e9))
    assert r.status is LoopStatus.FINISHED
    assert r.samples == ref.time.size
    # same kernels, same RK4 steps: differences are rounding (positions ~1 mm, commands ~0.2 V)
    np.testing.assert_allclose(r.truth["position"], ref["position"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.log["command"], ref["command"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.log["velocity_estimate"], ref["velocity_estimate"], rtol=0,
                               atol=1e-12)  # fmt: skip


def test_no_fault_no_trip_at_1khz():
    r = simulate_supervised("sine", "pid", duration=1.0, Ts=TS)
    assert r.status is LoopStatus.FINISHED
    assert not r.supervisor.tripped
    assert r.samples == 1000
    # the sampled loop at 1 kHz tracks the 1 mm sine to a few µm (engine: 4.0 µm)
    assert r.max_error < 1e-5


def test_stale_sensor_trips_the_watchdog():
    r = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("stale@0.3"))
    log = r.log
    t = log["time"].to_numpy()
    fresh = log["fresh"].to_numpy() == 1
    # rule 2: t_k - t_fresh > stale_timeout, t_fresh the time of the last fresh sample
    t_fresh = np.maximum.accumulate(np.where(fresh, t, -np.inf))
    k_rule = first(t - t_fresh > CFG.stale_timeout)
    # 5 ms after the last fresh sample (0.299 s), to one sample: 0.304 - 0.299 > 0.005 in binary
    assert 0.304 - 1e-9 <= t[k_rule] <= 0.305 + 1e-9
    k = trip_sample(r, TripReason.STALE_SENSOR, k_rule)
    assert_ramped_to_zero(r, k)


def test_total_packet_loss_trips_the_watchdog():
    r = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("loss:1.0@0.3"))
    log = r.log
    t = log["time"].to_numpy()
    t_fresh = np.maximum.accumulate(np.where(log["fresh"].to_numpy() == 1, t, -np.inf))
    k = trip_sample(r, TripReason.STALE_SENSOR, first(t - t_fresh > CFG.stale_timeout))
    assert_ramped_to_zero(r, k, applied=False)  # the zero commands are lost too
    assert r.hardware["positions_lost"] > 0
    # the drive's own watchdog switches the amplifier off 50 ms after the last command arrived
    applied = r.truth["u_applied"]
    # (1e-9 s: the sample times k Ts are rounded doubles)
    assert (applied[applied.index > 0.3 + 0.05 + 1e-9] == 0.0).all()
    assert r.hardware["watchdog_trips"] == 1


def test_encoder_jump_trips_on_the_jump():
    r = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("jump:1e-3@0.3"))
    log = r.log
    fresh = log[log["fresh"] == 1]
    y = fresh["position"].to_numpy()
    ty = fresh["sample_time"].to_numpy()
    # rule 3: a fresh sample moved more than max_speed * (t_y - t_y_prev)
    jump = np.abs(np.diff(y)) > CFG.max_speed * np.diff(ty)
    k_rule = int(fresh.index[1 + first(jump)])
    assert log["time"].iloc[k_rule] == pytest.approx(0.3, abs=1e-9)  # k Ts, rounded
    k = trip_sample(r, TripReason.ENCODER_JUMP, k_rule)
    assert_ramped_to_zero(r, k)


def test_nan_position_trips_the_guard():
    r = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("nan@0.3-0.31"))
    k_rule = first(~np.isfinite(r.log["position"].to_numpy()))
    k = trip_sample(r, TripReason.NON_FINITE_MEASUREMENT, k_rule)
    assert_ramped_to_zero(r, k)
    # the controller never saw the NaN: its output was finite up to the trip
    assert np.isfinite(r.log["controller_command"].to_numpy()).all()


@nb.njit
def _constant_command(p, s, y, v, t, ref, sig):
    return p[0]


@nb.njit
def _nan_after(p, s, y, v, t, ref, sig):
    return math.nan if t >= p[0] else 0.0


#: A runaway: 1 V open loop pushes the stage towards +100 mm (F = 10 N against K = 100 N/m).
RUNAWAY = CustomController(_constant_command, params=(1.0,), name="runaway")


@pytest.mark.parametrize("safe_state", ["stop", "zero"])
def test_runaway_beyond_the_soft_limit_is_stopped(safe_state):
    # following-error limit out of reach: the soft limit must catch the runaway
    cfg = SupervisorConfig(position_max=5e-3, following_error_max=1.0, safe_state=safe_state)
    hold = load_scenario("sine").replace(trajectory={"kind": "hold"})
    r = simulate_supervised(hold, RUNAWAY, supervisor=cfg, duration=0.4, Ts=TS)
    log = r.log
    k_rule = first(log["position"].to_numpy() > cfg.position_max)  # rule 5
    k = trip_sample(r, TripReason.SOFT_LIMIT, k_rule)
    truth = r.truth
    v_trip = truth["velocity"].iloc[k]
    assert v_trip > 0.2  # it was running away at speed
    u = log["command"].to_numpy()
    if safe_state == "zero":
        assert_ramped_to_zero(r, k, cfg)  # the stage then coasts against friction
    else:
        # controlled stop: the brake opposes the motion, then the command is zero
        assert (u[k : k + 5] < 0.0).all()
        assert u[-1] == 0.0
        stopped = first(u[k:] == 0.0) + k
        assert log["time"].iloc[stopped] - log["time"].iloc[k] < cfg.stop_timeout
        # the stage is stopped (friction holds it; the flexure pulls it back slowly)
        assert abs(truth["velocity"].iloc[stopped]) < 0.02 * v_trip  # 2 % of the runaway speed
        # braking at up to 10 V: it stops within 3 mm of the limit (coasting takes ~13 mm)
        assert truth["position"].max() < cfg.position_max + 3e-3


def test_following_error_trips_on_an_amplifier_fault():
    # commands ignored from 0.3 s: the stage stays near 0.8 mm while the sine moves on;
    # with the applied-command rule off, the following error is the backstop
    off = SupervisorConfig(amplifier_tolerance=None)
    r = simulate_supervised("sine", duration=1.5, Ts=TS, faults=faults("amplifier@0.3"),
                            supervisor=off)  # fmt: skip
    log = r.log
    k_rule = first(np.abs(log["error"].to_numpy()) > CFG.following_error_max)  # rule 6
    assert 0.8 < log["time"].iloc[k_rule] < 1.0
    k = trip_sample(r, TripReason.FOLLOWING_ERROR, k_rule)
    u = log["command"].to_numpy()
    assert u[-1] == 0.0
    assert (log["tripped"].iloc[k:] == 1).all()
    assert r.hardware["commands_ignored"] > 0


def test_non_finite_controller_output_trips_the_guard():
    bad = CustomController(_nan_after, params=(0.2,), name="nan-after")
    hold = load_scenario("sine").replace(trajectory={"kind": "hold"})
    r = simulate_supervised(hold, bad, duration=0.4, Ts=TS)
    log = r.log
    k_rule = first(~np.isfinite(log["controller_command"].to_numpy()))  # rule 7
    k = trip_sample(r, TripReason.NON_FINITE_COMMAND, k_rule)
    assert np.isfinite(log["command"].to_numpy()).all()
    assert log["command"].iloc[-1] == 0.0
    assert k == k_rule


def test_delayed_packets_arrive_late_and_the_following_error_catches_the_instability():
    r = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("delay:0.003@0.2"))
    log = r.log
    t = log["time"].to_numpy()
    ty = log["sample_time"].to_numpy()
    inside = t >= 0.203 + 1e-9
    # delivered `delay` after sampling: the sample seen at t was taken at t - 3 ms
    # (1e-12 s: t + 0.003 - 0.003 in doubles)
    np.testing.assert_allclose(ty[inside], t[inside] - 0.003, rtol=0, atol=1e-12)
    gap = (t >= 0.2 - 1e-9) & (t < 0.203 - 1e-9)
    assert (log["fresh"].to_numpy()[gap] == 0).all()  # nothing new until the first arrives
    # 3 ms without news is within the 5 ms watchdog, but three samples of delay
    # destabilise the 40 Hz PID (one sample is its margin): the following error stops it
    k_rule = first(np.abs(log["error"].to_numpy()) > CFG.following_error_max)
    trip_sample(r, TripReason.FOLLOWING_ERROR, k_rule)
    assert t[k_rule] > 0.21


def test_random_loss_is_seeded_and_survivable():
    a = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("loss:0.1@0.1", seed=4))
    b = simulate_supervised("sine", duration=0.5, Ts=TS, faults=faults("loss:0.1@0.1", seed=4))
    assert a.hardware["positions_lost"] == b.hardware["positions_lost"] > 20
    np.testing.assert_array_equal(a.log["command"], b.log["command"])
    # 10 % loss both ways: gaps of a sample or two, below the watchdog; tracking degrades
    # from 4 µm to about 20 µm (30 % loss destabilises the 40 Hz PID)
    assert not a.supervisor.tripped
    assert a.max_error < 1e-4
