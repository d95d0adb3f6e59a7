"""Whether a finished run did its job (simulation/assessment.py): OK, SATURATED, UNSTABLE.

Spec: over the steady window ``t >= steady_after`` a run is ``UNSTABLE`` when its largest
|e| exceeds ``ERROR_MULTIPLE`` x the reference's amplitude, or when the RMS error of the
window's last third exceeds ``GROWTH_RATIO`` x that of its first third while above
``GROWTH_FLOOR`` x the amplitude; ``SATURATED`` when the command sits at the clip in more
than ``SATURATION_SHARE`` of the steady samples; ``OK`` otherwise. Both may hold: the
status is ``UNSTABLE`` and the reasons name both. A run the simulator stopped keeps the
simulator's status. The batch loop (accumulated, no log) and a logged run give the same
numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import servogantry as sg
from servogantry.comparison import run_comparison
from servogantry.controllers import PID
from servogantry.simulation.assessment import (
    ERROR_MULTIPLE,
    GROWTH_FLOOR,
    GROWTH_RATIO,
    REGULATION_AMPLITUDE,
    SATURATION_SHARE,
    SteadyStats,
    accumulated_stats,
    assess,
    assess_result,
    reference_amplitude,
    steady_stats,
    thresholds,
)
from servogantry.simulation.batch import simulate_batch
from servogantry.simulation.metrics import accumulate_metrics, new_accumulator
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

AMPLITUDE = 1e-3  # [m]
SAMPLES = 10_000
#: Relative nudge that puts a quantity just below or just above its threshold.
NUDGE = 1e-9
#: Agreement of the batch loop's assessment numbers with the logged run's [-].
RTOL = 1e-12


def _stats(**over) -> SteadyStats:
    """A quiet steady window: nothing at the clip, a small error that does not grow."""
    base = {"samples": SAMPLES, "clipped": 0, "max_error": 1e-6, "rms_first": 5e-7,
            "rms_last": 5e-7, "amplitude": AMPLITUDE}  # fmt: skip
    return SteadyStats(**{**base, **over})


def _close(a: float, b: float, rtol: float = RTOL) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= rtol * max(abs(a), abs(b))


# --- assess on constructed statistics -------------------------------------------------------


def test_quiet_window_is_ok_with_its_numbers():
    judged = assess(_stats(clipped=7, max_error=3e-6, rms_first=4e-7, rms_last=6e-7))
    assert judged.status == "OK" and judged.ok
    assert judged.reasons == () and judged.message == "finished"
    assert judged.clip_share == pytest.approx(7 / SAMPLES, rel=1e-15)
    assert judged.error_ratio == pytest.approx(3e-6 / AMPLITUDE, rel=1e-15)
    assert judged.growth == pytest.approx(6e-7 / 4e-7, rel=1e-15)


def test_clip_share_at_the_limit_is_ok_one_more_sample_is_saturated():
    at_limit = round(SATURATION_SHARE * SAMPLES)  # the share equals the limit: not above it
    assert assess(_stats(clipped=at_limit)).status == "OK"
    judged = assess(_stats(clipped=at_limit + 1))
    assert judged.status == "SATURATED" and not judged.ok
    assert len(judged.reasons) == 1 and "clip" in judged.reasons[0]
    assert judged.clip_share == pytest.approx((at_limit + 1) / SAMPLES, rel=1e-15)


@pytest.mark.parametrize("factor, status", [(1 - NUDGE, "OK"), (1 + NUDGE, "UNSTABLE")])
def test_error_multiple_just_below_and_above(factor, status):
    judged = assess(_stats(max_error=ERROR_MULTIPLE * AMPLITUDE * factor))
    assert judged.status == status
    assert judged.error_ratio == pytest.approx(ERROR_MULTIPLE * factor, rel=1e-12)
    if status == "UNSTABLE":
        (reason,) = judged.reasons
        assert "amplitude" in reason and "grows" not in reason


@pytest.mark.parametrize("factor, status", [(1 - NUDGE, "OK"), (1 + NUDGE, "UNSTABLE")])
def test_growth_ratio_just_below_and_above(factor, status):
    first = 10 * GROWTH_FLOOR * AMPLITUDE  # well above the floor: the ratio decides
    judged = assess(_stats(rms_first=first, rms_last=GROWTH_RATIO * first * factor))
    assert judged.status == status
    assert judged.growth == pytest.approx(GROWTH_RATIO * factor, rel=1e-12)
    if status == "UNSTABLE":
        (reason,) = judged.reasons
        assert "grows" in reason


def test_growth_below_the_floor_is_not_instability():
    last = 0.5 * GROWTH_FLOOR * AMPLITUDE
    judged = assess(_stats(rms_first=last / 50, rms_last=last))  # grows 50 x, but tiny
    assert judged.status == "OK"
    assert judged.growth == pytest.approx(50.0, rel=1e-12)


@pytest.mark.parametrize("factor, status", [(1 - NUDGE, "OK"), (1 + NUDGE, "UNSTABLE")])
def test_growth_floor_just_below_and_above(factor, status):
    last = GROWTH_FLOOR * AMPLITUDE * factor
    judged = assess(_stats(rms_first=last / (4 * GROWTH_RATIO), rms_last=last))
    assert judged.status == status


def test_growth_needs_a_measured_first_third():
    for first in (0.0, math.nan):
        judged = assess(_stats(rms_first=first, rms_last=0.1 * AMPLITUDE))
        assert judged.status == "OK"
        assert math.isnan(judged.growth)


def test_both_reasons_listed_and_unstable_wins():
    judged = assess(_stats(clipped=SAMPLES // 2, max_error=2 * AMPLITUDE))
    assert judged.status == "UNSTABLE"
    assert len(judged.reasons) == 2
    assert "amplitude" in judged.reasons[0] and "clip" in judged.reasons[1]
    assert judged.message == "; ".join(judged.reasons)


def test_all_three_reasons_with_their_numbers():
    first = 10 * GROWTH_FLOOR * AMPLITUDE
    judged = assess(_stats(clipped=SAMPLES, max_error=3 * AMPLITUDE, rms_first=first,
                           rms_last=5 * first))  # fmt: skip
    assert judged.status == "UNSTABLE"
    assert len(judged.reasons) == 3
    assert "100 %" in judged.reasons[2]  # the whole window at the clip
    assert "3 x" in judged.reasons[0] and "5 x" in judged.reasons[1]


@pytest.mark.parametrize("stop", ["POSITION_LIMIT", "NON_FINITE_STATE", "COMMAND_LIMIT"])
def test_a_simulator_stop_keeps_its_status(stop):
    bad = assess(_stats(clipped=SAMPLES, max_error=2 * AMPLITUDE), stop)
    assert bad.status == stop and not bad.ok
    assert len(bad.reasons) == 2  # what ran is still judged, with its numbers
    assert bad.clip_share == 1.0 and bad.error_ratio == pytest.approx(2.0, rel=1e-15)
    quiet = assess(_stats(), stop)
    assert quiet.status == stop and quiet.reasons == ()
    first = 10 * GROWTH_FLOOR * AMPLITUDE
    grown = assess(_stats(rms_first=first, rms_last=10 * first), stop)
    assert grown.status == stop and math.isnan(grown.growth)  # an incomplete window
    assert assess(_stats(rms_first=first, rms_last=10 * first)).growth == pytest.approx(10.0)


def test_no_steady_sample_measures_nothing():
    empty = SteadyStats(0, 0, math.nan, math.nan, math.nan, AMPLITUDE)
    judged = assess(empty)
    assert judged.reasons == ()
    assert all(math.isnan(x) for x in (judged.clip_share, judged.error_ratio, judged.growth))
    doc = judged.to_dict()
    assert doc["clip_share"] is doc["error_ratio"] is doc["growth"] is None
    assert assess(empty, "NON_FINITE_STATE").status == "NON_FINITE_STATE"


def test_to_dict_records_the_numbers_and_thresholds():
    judged = assess(_stats(clipped=SAMPLES // 10))
    doc = judged.to_dict()
    assert doc["clip_share"] == judged.clip_share
    assert doc["error_ratio"] == judged.error_ratio and doc["growth"] == judged.growth
    assert doc["thresholds"] == thresholds() == {
        "saturation_share": SATURATION_SHARE, "error_multiple": ERROR_MULTIPLE,
        "growth_ratio": GROWTH_RATIO, "growth_floor": GROWTH_FLOOR,
    }  # fmt: skip


def test_reference_amplitude_is_half_the_range():
    ref = np.array([-2e-4, 5e-4, 1e-3, 3e-4])
    assert reference_amplitude(ref) == pytest.approx(0.5 * (1e-3 + 2e-4), rel=1e-15)
    assert reference_amplitude(np.full(10, 4e-3)) == REGULATION_AMPLITUDE
    assert reference_amplitude(np.array([])) == REGULATION_AMPLITUDE


# --- steady_stats and the accumulator against numpy on a synthetic trace --------------------


@pytest.fixture(scope="module")
def synthetic():
    """3001 samples at 1 ms: an error that grows, a command partly at the clip +-2 V."""
    rng = np.random.default_rng(7)
    t = np.arange(3001) * 1e-3
    error = 1e-6 * (1 + 3 * t) * rng.standard_normal(t.size)
    command = rng.uniform(-1.5, 1.5, t.size)
    at_clip = rng.random(t.size) < 0.2
    command[at_clip] = 2.0 * np.sign(rng.standard_normal(at_clip.sum()))
    return t, error, command, 2.0


def _numpy_stats(t, error, command, u_max, steady_after):
    steady = t >= steady_after
    e, u = error[steady], command[steady]
    third = e.size // 3
    return {
        "samples": e.size,
        "clipped": int(np.sum(np.abs(u) >= u_max)),
        "max_error": float(np.max(np.abs(e))),
        "rms_first": float(np.sqrt(np.mean(e[:third] ** 2))),
        "rms_last": float(np.sqrt(np.mean(e[e.size - third :] ** 2))),
    }


@pytest.mark.parametrize("steady_after", [0.0, 1.0, 2.2])
def test_steady_stats_against_numpy(synthetic, steady_after):
    t, error, command, u_max = synthetic
    start = int(np.searchsorted(t, steady_after))
    got = steady_stats(error, command, u_max, start, AMPLITUDE)
    want = _numpy_stats(t, error, command, u_max, steady_after)
    assert got.samples == want["samples"] and got.clipped == want["clipped"] > 0
    for key in ("max_error", "rms_first", "rms_last"):
        assert getattr(got, key) == pytest.approx(want[key], rel=1e-12), key
    assert got.amplitude == AMPLITUDE
    assert got.rms_last > got.rms_first  # the synthetic error grows


def test_steady_stats_counts_the_clip_spared_of_rounding_only():
    u_max = 2.0
    command = np.array([u_max, -u_max, u_max * (1 - 1e-15), u_max * (1 - 1e-6), 0.0, 3.0])
    got = steady_stats(np.zeros(command.size), command, u_max, 0, AMPLITUDE)
    assert got.clipped == 4  # +-u_max, u_max less a rounding, beyond u_max


def test_steady_stats_of_a_window_that_never_started():
    got = steady_stats(np.ones(5), np.ones(5), 1.0, 5, AMPLITUDE)
    assert got.samples == 0 and math.isnan(got.max_error)
    assert assess(got).reasons == ()


def test_accumulator_gives_the_log_s_statistics(synthetic):
    t, error, command, u_max = synthetic
    start = int(np.searchsorted(t, 1.0))
    acc = new_accumulator(t.size, start, u_max)
    for k in range(t.size):
        accumulate_metrics(acc, k, error[k], command[k], command[k - 1] if k else 0.0, start)
    got = accumulated_stats(acc, AMPLITUDE)
    want = steady_stats(error, command, u_max, start, AMPLITUDE)
    assert (got.samples, got.clipped) == (want.samples, want.clipped)
    for key in ("max_error", "rms_first", "rms_last"):
        assert _close(getattr(got, key), getattr(want, key)), key


# --- the batch loop's numbers equal the logged run's ---------------------------------------

SINE = BUILTIN_SCENARIOS["sine"].replace(duration=2.0)
#: A short sine for the unstable runs (their stiff, fast motion costs many steps).
SHORT = BUILTIN_SCENARIOS["sine"].replace(duration=0.6, steady_after=0.2)
FLEXIBLE = BUILTIN_SCENARIOS["flexible"]
#: Rigid runs: plain, saturating (a small clip), unstable (a PID with absurd gains: one
#: whose error grows out of bounds, one that sits at the clip with an error of the motion).
RIGID = {
    "pid": (SINE, {"controller": PID()}, "OK"),
    "saturated": (SINE, {"controller": PID(), "axis": SINE.axis.replace(u_max=0.12)},
                  "SATURATED"),
    "unstable": (SHORT, {"controller": PID(kp=1e2, ki=1e4, kd=1e-9)}, "UNSTABLE"),
    "unstable-clipped": (SHORT, {"controller": PID(kp=1e9, ki=1e-9, kd=1e-9)}, "UNSTABLE"),
}  # fmt: skip


def _agree(row: dict, judged) -> None:
    assert row["status"] == judged.status.lower()
    for key in ("clip_share", "error_ratio", "growth"):
        assert _close(row[key], getattr(judged, key)), (key, row[key], getattr(judged, key))
    assert (row["reason"] == "") == judged.ok


@pytest.fixture(scope="module")
def rigid_rows():
    """The batch rows of :data:`RIGID`, one batch call per scenario."""
    rows = {}
    for scenario in (SINE, SHORT):
        names = [n for n, (sc, _, _) in RIGID.items() if sc is scenario]
        runs = [{**scenario.simulate_kwargs(), **RIGID[n][1]} for n in names]
        done = simulate_batch(runs, steady_after=scenario.steady_after, command_limit=None)
        rows |= dict(zip(names, zip(runs, done, strict=True), strict=True))
    return rows


@pytest.mark.parametrize("case", list(RIGID))
def test_batch_assessment_equals_the_logged_run_rigid(rigid_rows, case):
    scenario, _, status = RIGID[case]
    run, row = rigid_rows[case]
    judged = assess_result(sg.simulate(**run), scenario.steady_after)
    assert judged.status == status
    _agree(row, judged)


def test_batch_assessment_equals_the_logged_run_flexible():
    run = {**FLEXIBLE.replace(duration=2.0).simulate_kwargs(),
           "controller": FLEXIBLE.controller("pid")}  # fmt: skip
    (row,) = simulate_batch([run], steady_after=FLEXIBLE.steady_after, command_limit=None)
    judged = assess_result(sg.simulate(**run), FLEXIBLE.steady_after)
    assert judged.status == "UNSTABLE"
    _agree(row, judged)


def test_batch_assessment_equals_the_logged_run_when_stopped():
    # this PID leaves the 1 m position limit at about 1.3 s, inside the steady window
    run = {**SINE.simulate_kwargs(), "controller": PID(kp=10.0, ki=1e4, kd=1e-9)}
    (row,) = simulate_batch([run], steady_after=SINE.steady_after, command_limit=None)
    result = sg.simulate(**run)
    judged = assess_result(result, SINE.steady_after)
    assert judged.status == "POSITION_LIMIT" and result.time[-1] < SINE.duration - 0.5
    _agree(row, judged)
    # the amplitude is that of the reference that ran, in both paths
    ref = result["reference"]
    steady = result.time >= SINE.steady_after
    ratio = np.max(np.abs(result["error"][steady])) / (0.5 * (ref.max() - ref.min()))
    assert judged.error_ratio == pytest.approx(ratio, rel=1e-12)
    assert math.isnan(judged.growth)  # the window did not complete: no thirds to compare


# --- the built-in scenarios ----------------------------------------------------------------


def test_flexible_pid_is_unstable_and_sits_at_the_clip():
    comparison = run_comparison(FLEXIBLE, ["pid"])
    result = comparison.results["pid"]
    judged = comparison.status("pid")
    assert result.success and judged.status == "UNSTABLE"
    steady = result.time >= FLEXIBLE.steady_after
    u_max = FLEXIBLE.axis.u_max
    share = float(np.mean(np.abs(result["command"][steady]) >= u_max * (1 - 1e-9)))
    assert share > 0.9
    assert judged.clip_share == pytest.approx(share, abs=1e-12)
    ref = result["reference"]
    ratio = np.max(np.abs(result["error"][steady])) / (0.5 * (ref.max() - ref.min()))
    assert judged.error_ratio == pytest.approx(ratio, rel=1e-12)
    assert any("clip" in r for r in judged.reasons)


def test_sine_is_ok_with_every_default_controller():
    sine = BUILTIN_SCENARIOS["sine"]
    comparison = run_comparison(sine)
    assert list(comparison.results) == list(sine.controllers)
    for name, result in comparison.results.items():
        judged = comparison.status(name)
        assert judged.status == "OK", (name, judged.message)
        steady = result.time >= sine.steady_after
        assert np.max(np.abs(result["command"])) < sine.axis.u_max  # never at the clip
        assert judged.clip_share == 0.0
        ref = result["reference"]
        ratio = np.max(np.abs(result["error"][steady])) / (0.5 * (ref.max() - ref.min()))
        assert judged.error_ratio == pytest.approx(ratio, rel=1e-12) and ratio < ERROR_MULTIPLE
    assert not any("UNSTABLE" in w or "SATURATED" in w for w in comparison.warnings)
