"""Codegen's supervisor-limit check (``codegen.runner.limits``) against the simulation.

Spec: each supervisor limit compared with the simulated peak of what it
limits (the controller on its scenario at the loop rate, a gantry's both
axes); derived defaults at least ``MARGIN`` times the peak and never below the
configuration's defaults; a warning naming the limit and both numbers for
every limit the simulated run exceeds. Behaviour is pinned, not numbers: the
peaks are recomputed here from an independent ``simulate`` run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from servogantry.codegen.runner.limits import MARGIN, check_supervisor_limits
from servogantry.models.base import ParameterError
from servogantry.realtime import SupervisorConfig
from servogantry.realtime.hold_budget import tolerated_hold
from servogantry.simulation import simulate
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

RATE = 1000.0
SINE = BUILTIN_SCENARIOS["sine"].model_copy(update={"duration": 2.0})


def _simulated_peaks(sc) -> dict:
    r = simulate(sc.controller("pid"), **{**sc.simulate_kwargs(), "Ts": 1 / RATE})
    u = np.asarray(r["command"])
    y = np.asarray(r["measured_position"])
    return {"following_error_max": np.abs(np.asarray(r["error"])).max(),
            "rate_max": np.abs(np.diff(u)).max() * RATE, "u_max": np.abs(u).max(),
            "max_speed": np.abs(np.diff(y)).max() * RATE, "position_max": y.max(),
            "position_min": y.min()}  # fmt: skip


def test_peaks_are_the_simulations_and_defaults_keep_the_margin_and_the_floor():
    check = check_supervisor_limits(SINE, "pid", RATE, SupervisorConfig())
    peaks = _simulated_peaks(SINE)
    for name, value in peaks.items():
        assert check.peaks["x"][name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    floor = SupervisorConfig()
    for name in ("following_error_max", "rate_max", "max_speed", "position_max"):
        assert check.derived[name] >= MARGIN * peaks[name] - 1e-15
        assert check.derived[name] >= getattr(floor, name)
    assert check.derived["position_min"] <= min(MARGIN * peaks["position_min"], floor.position_min)
    assert check.warnings == []  # the defaults do not clip the built-in sine's PID


@pytest.mark.parametrize(
    ("given", "limit", "effect"),
    [({"following_error_max": 1e-6}, "following_error_max", "trips FOLLOWING_ERROR"),
     ({"rate_max": 5.0}, "rate_max", "clips the command's rate"),
     ({"u_max": 0.05}, "u_max", "clips the command"),
     ({"max_speed": 1e-4}, "max_speed", "trips ENCODER_JUMP"),
     ({"position_max": 5e-4}, "position_max", "trips SOFT_LIMIT"),
     ({"position_min": -5e-4}, "position_min", "trips SOFT_LIMIT")],
)  # fmt: skip
def test_a_limit_the_simulated_run_exceeds_is_named_with_both_numbers(given, limit, effect):
    check = check_supervisor_limits(SINE, "pid", RATE, SupervisorConfig(**given))
    peak = _simulated_peaks(SINE)[limit]
    hits = [w for w in check.warnings if w.startswith(f"supervisor.{limit} ")]
    assert len(hits) == 1, check.warnings
    assert f"{given[limit]:.4g}" in hits[0] and f"{peak:.4g}" in hits[0]
    assert "(given)" in hits[0] and effect in hits[0]
    assert check.given == (limit,)


def test_a_gantry_is_checked_on_both_axes_and_the_record_carries_the_hold_budget():
    circle = BUILTIN_SCENARIOS["circle"].model_copy(update={"duration": 1.2})
    hold = tolerated_hold(circle, "pid", RATE, axis="x")
    tight = SupervisorConfig(following_error_max=1e-7)
    check = check_supervisor_limits(circle, "pid", RATE, tight, hold=hold)
    assert set(check.peaks) == {"x", "y"}
    axes = [w for w in check.warnings if "following_error_max" in w]
    assert len(axes) == 2 and "(axis x)" in axes[0] and "(axis y)" in axes[1]
    record = json.loads(json.dumps(check.record()))
    assert record["max_late"] == hold.max_late and record["margin"] == MARGIN
    assert record["hold_budget"]["statement"] == hold.statement


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="rate = 0"):
        check_supervisor_limits(SINE, "pid", 0, SupervisorConfig())
    with pytest.raises(ParameterError, match="limits must be a SupervisorConfig"):
        check_supervisor_limits(SINE, "pid", RATE, 3.0)
