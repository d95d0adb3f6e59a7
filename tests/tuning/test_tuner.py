"""The equal-activity tuner (protocol 2) and the stored tuned gains."""

from __future__ import annotations

import numpy as np
import pytest

import servogantry as sg
from servogantry.comparison import protocol_controller, run_comparison
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.tuning import ActivityBudget, activity_budget, stored_gains, tune, tuned_gains
from servogantry.tuning.tuner import nominal_scenario, sensitivity_peak_db

#: Every stored entry: (scenario, controller) of the built-ins with gains files of their own.
STORED = [
    (name, controller)
    for name in ("sine", "slow-sine", "point-to-point", "flexible", "flexible-notch")
    for controller in stored_gains(BUILTIN_SCENARIOS[name]).controllers
]


@pytest.mark.parametrize(("scenario", "controller"), STORED)
def test_stored_gains_are_within_the_stored_budget(scenario, controller):
    """Each stored entry's metrics and measured Ms are reproduced, and its feasibility
    flag tells the truth: within the activity caps and Ms <= 6 dB, or not."""
    sc = BUILTIN_SCENARIOS[scenario]
    stored = stored_gains(sc)
    entry = stored.controllers[controller]
    assert stored.budget["max_sensitivity_db"] == 6.0
    budget = ActivityBudget(stored.budget["rms_u"], stored.budget["tv_u"], 6.0)
    run = run_comparison(sc, [controller], "activity")
    m = dict(run.metrics[controller])
    if entry.metrics["rms_error"] == float("inf"):  # the tuner's mark of a run that stopped
        assert not entry.feasible and not run.results[controller].success
        return
    # the simulation is deterministic: the stored metrics are reproduced to round-off
    np.testing.assert_allclose(m["rms_error"], entry.metrics["rms_error"], rtol=1e-9)
    m["sensitivity_peak_db"] = sensitivity_peak_db(
        nominal_scenario(sc), protocol_controller(sc, controller, "activity")
    )
    np.testing.assert_allclose(
        m["sensitivity_peak_db"], entry.metrics["sensitivity_peak_db"], rtol=1e-6
    )
    assert entry.feasible == (budget.violation(m) == 0.0)
    if (scenario, controller) not in NO_ROBUST_GAINS:
        assert entry.feasible


#: Where the tuner finds no gains within the limits (docs/comparison.md, "A flexible
#: stage"): the sliding-mode laws on the bare flexible stage, the ASMC family on both.
NO_ROBUST_GAINS = {
    ("flexible", "smc"),
    *((s, c) for s in ("flexible", "flexible-notch") for c in ("asmc", "asmc-integral")),
}


def test_mismatch_uses_the_gains_tuned_on_its_nominal_plant():
    assert tuned_gains("mismatch", "asmc") == tuned_gains("sine", "asmc")
    assert nominal_scenario(BUILTIN_SCENARIOS["mismatch"]).axis == sg.Axis()
    with pytest.raises(KeyError, match="servogantry tune"):
        tuned_gains("my-own", "pid")


def test_protocol_controller_applies_tuned_gains():
    pid = protocol_controller(BUILTIN_SCENARIOS["sine"], "pid", "activity")
    assert pid.gains() == pytest.approx(tuple(tuned_gains("sine", "pid").values()))


def test_tuner_improves_within_budget_and_is_deterministic():
    short = Scenario(name="short", duration=0.6, trajectory=sg.Sine(frequency=2.0))
    budget = activity_budget(short)
    start = sg.tracking_metrics(sg.simulate(sg.controllers.PID(), **short.simulate_kwargs()))
    first = tune(short, "pid", budget, max_evaluations=12)
    second = tune(short, "pid", budget, max_evaluations=12)
    assert first.gains == second.gains
    assert first.feasible and budget.violation(first.metrics) == 0.0
    assert first.metrics["rms_error"] <= start["rms_error"]
    assert first.evaluations == 12


def test_the_robustness_limit_counts_in_the_violation():
    budget = ActivityBudget(1.0, 100.0, max_sensitivity_db=6.0)
    within = {"rms_u": 0.5, "u_total_variation_per_s": 50.0}
    assert budget.violation({**within, "sensitivity_peak_db": 5.9}) == 0.0
    assert budget.violation({**within, "sensitivity_peak_db": 9.0}) == pytest.approx(0.5)
    assert budget.violation({**within, "sensitivity_peak_db": float("inf")}) == float("inf")
    assert budget.violation(within) == float("inf")  # a loop not measured is not robust
    assert ActivityBudget(1.0, 100.0).violation(within) == 0.0  # no limit: activity only


def test_an_unstable_start_is_backed_off_to_a_robust_loop():
    """On the flexible stage the protocol-1 PID (40 Hz) is unstable (the 300 Hz mode);
    the tuner's start is scaled down in bandwidth until the measured Ms keeps the limit."""
    from servogantry.tuning.tuner import BACKOFF, _backed_off, sensitivity_peak_db

    flexible = BUILTIN_SCENARIOS["flexible"]
    pid = sg.controllers.PID()
    assert sensitivity_peak_db(flexible, pid) == float("inf")
    names = ("kp", "ki", "kd")
    x0 = np.log(pid.gains())
    budget = ActivityBudget(1.0, 1.0, max_sensitivity_db=6.0)
    x = _backed_off(flexible, pid, names, x0, BACKOFF["pid"], budget)
    halvings = (x0 - x) / np.log(2.0) / np.array(BACKOFF["pid"])
    assert halvings[0] > 0 and np.allclose(halvings, halvings[0])  # one bandwidth scale
    backed = sg.controllers.PID(**dict(zip(names, np.exp(x), strict=True)))
    assert sensitivity_peak_db(flexible, backed) <= 6.0
