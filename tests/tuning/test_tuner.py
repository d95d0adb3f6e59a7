"""The equal-activity tuner (protocol 2) and the stored tuned gains."""

from __future__ import annotations

import math

import numpy as np
import pytest

import servogantry as sg
from servogantry.comparison import protocol_controller, run_comparison
from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.simulation.assessment import Assessment
from servogantry.simulation.engine import work_limits
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.simulation.trajectories import Hold
from servogantry.tuning import (
    TUNABLE,
    ActivityBudget,
    activity_budget,
    stored_gains,
    tune,
    tuned_gains,
)
from servogantry.tuning import tuner as tuner_module
from servogantry.tuning.tuner import check_tuning, nominal_scenario, sensitivity_peak_db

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
        assert entry.status == run.results[controller].status.name
        return
    # the simulation is deterministic: the stored metrics are reproduced to round-off
    np.testing.assert_allclose(m["rms_error"], entry.metrics["rms_error"], rtol=1e-9)
    m["sensitivity_peak_db"] = sensitivity_peak_db(
        nominal_scenario(sc), protocol_controller(sc, controller, "activity")
    )
    np.testing.assert_allclose(
        m["sensitivity_peak_db"], entry.metrics["sensitivity_peak_db"], rtol=1e-6
    )
    # the recorded status is the run's assessment, and feasible means within the limits
    # with a run that is OK
    judged = run.assessments[controller]["x"]
    assert entry.status == judged.status and list(entry.reasons) == list(judged.reasons)
    assert entry.feasible == (budget.violation(m) == 0.0 and judged.ok)
    if (scenario, controller) not in NO_ROBUST_GAINS:
        assert entry.feasible and entry.status == "OK"
    else:  # said plainly in the file: not feasible, and why
        assert not entry.feasible and entry.status != "OK" and entry.reasons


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


#: Fields that make a sliding-mode law another law (the name must change with them).
LAW_FIELDS = ("surface", "compensation", "couple_theta23", "adapt")


@pytest.mark.parametrize("name", sorted(TUNABLE))
def test_a_tuned_law_keeps_its_name(name):
    """Every variant the tuner tries is the controller's own law: its defaults of surface,
    compensation, coupling and adaptation; ``asmc`` is the paper's law."""
    default = CONTROLLERS[name]().model_dump()
    for variant in TUNABLE[name]["variants"]:
        tried = CONTROLLERS[name](**variant).model_dump()
        assert {k: tried.get(k) for k in LAW_FIELDS} == {k: default.get(k) for k in LAW_FIELDS}
    if name == "asmc":
        assert (default["surface"], default["compensation"]) == ("first-order", "measured")
        assert default["adapt"] and not default["couple_theta23"]


@pytest.mark.parametrize(("scenario", "controller"), STORED)
def test_stored_gains_are_of_the_law_they_name(scenario, controller):
    gains = stored_gains(BUILTIN_SCENARIOS[scenario]).gains(controller)
    law = CONTROLLERS[controller]()
    assert {k: gains[k] for k in LAW_FIELDS if k in gains} == {
        k: getattr(law, k) for k in LAW_FIELDS if k in gains
    }


def _no_simulation(*args, **kwargs):
    raise AssertionError("a simulation ran before the refusal")


SHORT = Scenario(name="short", duration=0.5, steady_after=0.2, trajectory=sg.Sine(frequency=2.0))


def test_a_tuning_that_would_take_hours_is_refused_before_any_simulation(monkeypatch):
    """axis.M = 1e-6 kg: the bristles ask for 63 000 sub-steps per sample, each
    simulation minutes; refused from an estimate, no simulation run."""
    light = SHORT.replace(axis=sg.Axis(M=1e-6))
    monkeypatch.setattr(tuner_module, "simulate", _no_simulation)
    with pytest.raises(ParameterError, match=r"63\d{3} plant sub-steps.*axis\.M = 1e-06") as err:
        tune(light, "pid")
    assert "61 simulations" in str(err.value) and "--max-work" in str(err.value)
    with pytest.raises(ParameterError, match="sub-steps"):
        check_tuning(light, ["pid", "asmc"], max_evaluations=1)
    with work_limits(evaluations=1e15):  # raised: the same tuning is let through
        check_tuning(light, ["pid"], max_evaluations=1)
    check_tuning(SHORT, list(TUNABLE))  # an ordinary stage is well within the limit


@pytest.mark.parametrize(
    ("axis", "shown"),
    [(sg.Axis(M=1e6), "axis.M = 1e+06 kg"), (sg.Axis(u_max=1e-6), "axis.u_max = 1e-06 V")],
)
def test_a_stage_the_reference_design_cannot_drive_is_refused(axis, shown):
    """A stage on which the protocol-1 PID sits at the clip: no activity to budget (it
    was a ZeroDivisionError: TV u = 0)."""
    with pytest.raises(ParameterError, match="reference design") as err:
        activity_budget(SHORT.replace(axis=axis))
    text = str(err.value)
    assert "UNSTABLE" in text and "at the clip in 100 %" in text and shown in text


def test_a_budget_must_be_positive():
    with pytest.raises(ParameterError, match=r"rms_u = 0.*> 0 \[V\]"):
        ActivityBudget(0.0, 1.0)
    with pytest.raises(ParameterError, match="tv_u"):
        ActivityBudget(1.0, math.inf)
    with pytest.raises(ParameterError, match="tv_factor"):
        activity_budget(SHORT, tv_factor=-1.0)
    still = SHORT.replace(trajectory=Hold(), disturbance=sg.Disturbance.none())
    with pytest.raises(ParameterError, match="does not move"):
        activity_budget(still)


def test_a_gantry_scenario_is_refused_before_any_simulation(monkeypatch):
    monkeypatch.setattr(tuner_module, "simulate", _no_simulation)
    circle = BUILTIN_SCENARIOS["circle"]
    for call in (lambda: tune(circle, "pid"), lambda: activity_budget(circle)):
        with pytest.raises(ParameterError, match=r"gantry.*single-axis.*sine's stored gains"):
            call()


def test_a_stage_where_every_run_stops_is_reported_with_the_simulators_status():
    """A mode of tiny modal mass throws the encoder reading beyond the 1 m limit at once:
    every run stops; the result says so (it was a KeyError in the command line)."""
    mode = Dynamics(modes=[{"frequency_hz": 300.0, "modal_mass": 1e-9}])
    stage = SHORT.replace(dynamics=mode)
    budget = activity_budget(stage)  # the rigid body's: fine
    result = tune(stage, "pid", budget, max_evaluations=2)
    assert not result.feasible and result.status == "POSITION_LIMIT"
    assert result.metrics == {"rms_error": math.inf}
    assert "position limit" in result.reasons[0]


def test_the_tuned_run_must_be_ok_to_be_feasible(monkeypatch):
    """Of two runs within the caps the one that is OK wins, even with the larger error;
    when none is OK, the result carries the status and reasons of its run."""

    def fake(saturate_above):
        def evaluate(scenario, controller, robust=False):
            kp = controller.kp
            high = kp > saturate_above
            metrics = {"rms_error": 1e-8 if high else 1e-6, "rms_u": 0.01,
                       "u_total_variation_per_s": 1.0}  # fmt: skip
            status = "SATURATED" if high else "OK"
            reasons = ("command at the clip in 50 % of the steady window",) if high else ()
            return metrics, Assessment(status, reasons, 0.5 if high else 0.0, 0.0, 1.0)

        return evaluate

    start = sg.controllers.PID().gains()[0]
    budget = ActivityBudget(1.0, 100.0)
    monkeypatch.setattr(tuner_module, "evaluate", fake(start))
    mixed = tune(SHORT, "pid", budget, max_evaluations=8)
    assert mixed.feasible and mixed.status == "OK" and mixed.reasons == ()
    assert mixed.gains["kp"] <= start and mixed.metrics["rms_error"] == 1e-6
    monkeypatch.setattr(tuner_module, "evaluate", fake(0.0))
    none = tune(SHORT, "pid", budget, max_evaluations=8)
    assert not none.feasible and none.status == "SATURATED"
    assert none.reasons == ("command at the clip in 50 % of the steady window",)
