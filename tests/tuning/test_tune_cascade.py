"""The drive cascade tunes as every built-in: from its design rule, within the budget."""

from __future__ import annotations

import dataclasses

import servogantry as sg
from servogantry.controllers import Cascade
from servogantry.simulation.scenario import Scenario
from servogantry.tuning import activity_budget, tune


def test_cascade_tunes_from_its_design_rule_within_the_budget():
    short = Scenario(name="short", duration=0.6, trajectory=sg.Sine(frequency=2.0),
                     controllers=("cascade",))  # fmt: skip
    budget = dataclasses.replace(activity_budget(short), max_sensitivity_db=None)
    start = sg.tracking_metrics(sg.simulate(Cascade(), **short.simulate_kwargs()))
    result = tune(short, "cascade", budget, max_evaluations=10)
    assert set(result.gains) == {"position_gain", "velocity_gain", "velocity_integral_time"}
    assert result.evaluations == 10
    assert result.feasible and budget.violation(result.metrics) == 0.0
    assert result.metrics["rms_error"] <= start["rms_error"]
    tuned = Cascade(**result.gains)
    assert sg.simulate(tuned, **short.simulate_kwargs()).success
