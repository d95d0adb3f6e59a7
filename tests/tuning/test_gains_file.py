"""Gains files (protocol 2 on any scenario): written by tune, read back, checked against the
stage they were tuned on; the stored gains of the built-in scenarios in the same format."""

from __future__ import annotations

import json

import pytest

import servogantry as sg
from servogantry.comparison import run_comparison
from servogantry.comparison.run import NoGainsError
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.tuning import (
    GainsFileError,
    activity_budget,
    check_gains_apply,
    gains_file,
    read_gains_file,
    stage_hash,
    stored_gains,
    tune,
    write_gains_file,
)

SHORT = Scenario(name="short", duration=0.6, steady_after=0.2, trajectory=sg.Sine(frequency=2.0))


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    budget = activity_budget(SHORT)
    results = {name: tune(SHORT, name, budget, max_evaluations=6) for name in ("pid", "smc")}
    path = write_gains_file(tmp_path_factory.mktemp("gains") / "tuned.yaml",
                            gains_file(SHORT, results))  # fmt: skip
    return results, path


def test_a_gains_file_reads_back_what_tune_found(tuned):
    results, path = tuned
    read = read_gains_file(path)
    assert read.scenario_name == "short" and read.scenario_sha256 == stage_hash(SHORT)
    for name, result in results.items():
        assert read.gains(name) == result.gains
        assert read.controllers[name].metrics == result.metrics
    budget = results["pid"].budget
    assert read.budget == {
        "rms_u": budget.rms_u, "tv_u": budget.tv_u, "max_sensitivity_db": budget.max_sensitivity_db
    }  # fmt: skip


def test_run_with_a_gains_file_uses_its_gains_and_says_so(tuned):
    results, path = tuned
    gains = read_gains_file(path)
    comparison = run_comparison(SHORT, ["pid", "smc"], "activity", gains=gains)
    for name, result in results.items():
        # the same closed loop as the tuner's last word on it: the same metrics
        assert comparison.metrics[name]["rms_error"] == pytest.approx(
            result.metrics["rms_error"], rel=1e-12)  # fmt: skip
    assert str(path) in comparison.gains_source and "protocol 2" in comparison.gains_source
    assert comparison.to_json([])["gains_source"] == comparison.gains_source


def test_the_stage_hash_ignores_names_and_gains_but_not_the_stage():
    renamed = SHORT.model_copy(update={"name": "other", "gains": {"pid": {"kp": 1.0}}})
    assert stage_hash(renamed) == stage_hash(SHORT)
    heavier = SHORT.replace(axis=sg.Axis(M=1.5))
    assert stage_hash(heavier) != stage_hash(SHORT)
    # the true plant does not count, the controllers' nominal model does
    mismatch = SHORT.replace(friction=sg.LuGre(Fc=1.2), nominal_friction=sg.LuGre())
    assert stage_hash(mismatch) == stage_hash(SHORT)


def test_gains_of_another_stage_are_refused_unless_forced(tuned):
    _, path = tuned
    gains = read_gains_file(path)
    heavier = SHORT.replace(axis=sg.Axis(M=1.5))
    with pytest.raises(GainsFileError, match="tuned on another stage"):
        check_gains_apply(gains, heavier)
    with pytest.raises(GainsFileError, match="tuned on another stage"):
        run_comparison(heavier, ["pid"], "activity", gains=gains)
    forced = run_comparison(heavier, ["pid"], "activity", gains=gains, force_gains=True)
    assert any("used as forced" in w for w in forced.warnings)


def test_the_older_tune_json_is_read_with_a_warning(tuned, tmp_path):
    results, _ = tuned
    r = results["pid"]
    old = {"scenario": "short", "controller": "pid", "gains": r.gains, "metrics": r.metrics,
           "feasible": r.feasible, "budget": {"rms_u": 1.0, "tv_u": 2.0},
           "evaluations": r.evaluations}  # fmt: skip
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    gains = read_gains_file(path)
    assert gains.gains("pid") == r.gains and gains.scenario_sha256 is None
    assert "no scenario hash" in check_gains_apply(gains, SHORT)[0]


@pytest.mark.parametrize(
    ("text", "message"),
    [("format: other\nversion: 1\n", "format"),
     ("format: servogantry-gains\nversion: 7\n", "version"),
     ("format: servogantry-gains\nversion: 1\nscenario: {name: s}\ncontrollers:\n"
      "  nope: {gains: {}}\n", "'nope' is not one of"),
     ("format: servogantry-gains\nversion: 1\nscenario: {name: s}\ncontrollers:\n"
      "  pid: {gains: {kq: 1.0}}\n", "kq not parameters of pid"),
     ("format: servogantry-gains\nversion: 1\nscenario: {name: s}\ncontrollers:\n"
      "  pid: {gains: {kp: -1.0}}\n", "kp"),
     ("[1, 2]\n", "a mapping expected"),
     ("{a: 1}\n", "neither a gains file")],
)  # fmt: skip
def test_a_malformed_gains_file_is_a_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(GainsFileError, match=message):
        read_gains_file(path)


def test_stored_gains_apply_only_to_the_unchanged_builtin():
    sine = BUILTIN_SCENARIOS["sine"]
    assert stored_gains(sine).scenario_sha256 == stage_hash(sine)
    # mismatch: sine's nominal stage, so sine's file by its hash; circle: sine's by name
    assert stored_gains(BUILTIN_SCENARIOS["mismatch"]).scenario_name == "sine"
    assert stored_gains(BUILTIN_SCENARIOS["circle"]).scenario_name == "sine"
    # a copy that keeps the name but changes the stage gets nothing, loudly
    changed = sine.replace(axis=sg.Axis(M=1.3))
    assert stored_gains(changed) is None
    with pytest.raises(NoGainsError, match=r"servogantry tune FILE\.yaml"):
        run_comparison(changed, ["pid"], "activity")
