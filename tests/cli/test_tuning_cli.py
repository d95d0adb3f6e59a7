"""``servogantry tune`` and ``run --gains`` on a scenario file of the user's own, the commands
that error messages suggest, and ``servogantry frontier``."""

from __future__ import annotations

import json
import re
import shlex

import pandas as pd
import pytest
from text import flat

from servogantry.cli.main import app
from servogantry.comparison.frontier import COLUMNS, at_bandwidth
from servogantry.simulation import simulate, tracking_metrics
from servogantry.simulation.scenario import load_scenario
from servogantry.tuning import ActivityBudget, read_gains_file, total_evaluations

#: The user's own stage: a copy of sine, heavier, short.
MINE = "name: my-stage\nduration: 0.5\nsteady_after: 0.2\naxis: {M: 1.4}\n"


@pytest.fixture(scope="module")
def mine(tmp_path_factory):
    path = tmp_path_factory.mktemp("mine") / "my.yaml"
    path.write_text(MINE)
    return path


@pytest.fixture(scope="module")
def tuned(runner, mine, tmp_path_factory):
    out = tmp_path_factory.mktemp("tuned") / "tuned.yaml"
    result = runner.invoke(app, ["tune", str(mine), "--controllers", "pid,asmc",
                                 "--max-evaluations", "5", "--out", str(out)])  # fmt: skip
    return result, out


def test_tune_states_its_budget_and_keeps_to_it(tuned):
    result, out = tuned
    assert result.exit_code == 0, result.output
    stated = int(re.search(r"at most (\d+) simulations in all", flat(result.output))[1])
    assert stated == 1 + 5 * 1 + 5 * 4 == total_evaluations("pid", 5) + total_evaluations(
        "asmc", 5) - 1  # fmt: skip
    spent = int(re.search(r"(\d+) simulations; budget", flat(result.output))[1])
    gains = read_gains_file(out)
    assert spent == 1 + sum(c.evaluations for c in gains.controllers.values()) <= stated


def test_the_command_tune_suggests_works(runner, tuned, tmp_path):
    result, _ = tuned
    (command,) = _suggested(result.output)
    done = runner.invoke(app, [*command, "--no-figures", "--out", str(tmp_path / "run")])
    assert done.exit_code == 0, (command, done.output)


def test_run_with_the_tuned_gains_is_within_budget_and_labelled(runner, mine, tuned, tmp_path):
    _, gains_path = tuned
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(mine), "--controllers", "pid,asmc", "--gains",
                                 str(gains_path), "--out", str(out), "--no-figures"])  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["protocol"] == "activity"
    assert str(gains_path) in doc["gains_source"] and "'my-stage'" in doc["gains_source"]
    assert doc["gains_file"]["source"] == str(gains_path)
    assert doc["gains_file"]["tuned_on"] == "my-stage"
    assert str(gains_path) in flat(result.output)  # the printed label
    gains = read_gains_file(gains_path)
    budget = ActivityBudget(gains.budget["rms_u"], gains.budget["tv_u"])
    for run in doc["runs"]:
        assert run["controller_parameters"]  # the full parameters are recorded
        # the tuner measured on the nominal stage, which is this one: the same run
        entry = gains.controllers[run["controller"]]
        assert run["metrics"]["rms_error"] == pytest.approx(entry.metrics["rms_error"], rel=1e-12)
        assert budget.violation(run["metrics"]) == 0.0 or not entry.feasible


def test_gains_of_another_stage_are_refused_and_forced_with_a_warning(runner, tuned, tmp_path):
    _, gains_path = tuned
    other = tmp_path / "other.yaml"
    other.write_text(MINE.replace("M: 1.4", "M: 1.1"))
    refused = runner.invoke(app, ["run", str(other), "--controllers", "pid", "--gains",
                                  str(gains_path), "--out", str(tmp_path / "a")])  # fmt: skip
    assert refused.exit_code == 2 and "tuned on another stage" in flat(refused.output)
    forced = runner.invoke(app, ["run", str(other), "--controllers", "pid", "--gains",
                                 str(gains_path), "--force-gains", "--no-figures",
                                 "--out", str(tmp_path / "b")])  # fmt: skip
    assert forced.exit_code == 0, forced.output
    assert "used as forced" in flat(forced.output)


def _suggested(text: str) -> list[list[str]]:
    """The commands an error message suggests (in backticks), as argument lists."""
    return [shlex.split(c)[1:] for c in re.findall(r"`(servogantry [^`]+)`", flat(text))]


def test_every_command_an_error_suggests_works(runner, tmp_path):
    """Protocol 2 on a file with no gains: the message's two commands, run as given, work
    (in the folder the user is in)."""
    path = tmp_path / "my.yaml"
    path.write_text(MINE)
    args = ["run", str(path), "--protocol", "activity", "--controllers", "pid,smc",
            "--no-figures", "--out", str(tmp_path / "out")]  # fmt: skip
    failed = runner.invoke(app, args)
    assert failed.exit_code == 2
    commands = _suggested(failed.output)
    assert [c[0] for c in commands] == ["tune", "run"], failed.output
    import os

    here = os.getcwd()
    os.chdir(tmp_path)  # the suggested tuned.yaml is relative to the user's folder
    try:
        for command in commands:
            done = runner.invoke(app, command + (["--no-figures", "--out", "r"]
                                                 if command[0] == "run" else []))  # fmt: skip
            assert done.exit_code == 0, (command, done.output)
    finally:
        os.chdir(here)
    doc = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert [r["controller"] for r in doc["runs"]] == ["pid", "smc"]


def test_a_changed_copy_of_a_builtin_gets_no_stored_gains(runner, tmp_path):
    shown = runner.invoke(app, ["show-scenario", "sine"]).output
    path = tmp_path / "sine-copy.yaml"
    path.write_text(shown.replace("M: 1.0", "M: 1.25").replace("duration: 10.0", "duration: 0.3"))
    assert "name: sine" in path.read_text() and "M: 1.25" in path.read_text()
    result = runner.invoke(app, ["run", str(path), "--protocol", "activity",
                                 "--out", str(tmp_path / "o")])  # fmt: skip
    assert result.exit_code == 2
    assert "no stored protocol-2 gains" in flat(result.output)


def test_frontier_rows_equal_single_runs(runner, mine, tmp_path):
    out = tmp_path / "frontier"
    result = runner.invoke(app, ["frontier", str(mine), "--controllers", "pid,asmc",
                                 "--bandwidths", "30,60", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "frontier.csv")
    assert list(frame.columns) == list(COLUMNS)
    assert list(zip(frame["controller"], frame["bandwidth_hz"], strict=True)) == [
        ("pid", 30), ("pid", 60), ("asmc", 30), ("asmc", 60)]  # fmt: skip
    assert (out / "frontier.png").stat().st_size > 0
    sc = load_scenario(mine)
    for _, row in frame.iterrows():
        single = simulate(at_bandwidth(sc, row["controller"], row["bandwidth_hz"]),
                          **sc.simulate_kwargs())  # fmt: skip
        m = tracking_metrics(single, steady_after=sc.steady_after)
        assert row["rms_error"] == m["rms_error"]  # the batch equals the single run exactly
        assert row["tv_u"] == m["u_total_variation_per_s"] and row["status"] == "OK"
    assert "on the frontier at" in flat(result.output)
    assert "vs pid's frontier" in flat(result.output)


def test_frontier_bad_bandwidths_are_refused(runner, mine, tmp_path):
    result = runner.invoke(app, ["frontier", str(mine), "--bandwidths", "30,-5",
                                 "--out", str(tmp_path / "f")])  # fmt: skip
    assert result.exit_code == 2 and "(0, 2000] Hz" in flat(result.output)
    gantry = runner.invoke(app, ["frontier", "circle", "--out", str(tmp_path / "g")])
    assert gantry.exit_code == 2 and "gantry" in flat(gantry.output)
