"""``servogantry tune`` and ``run --gains`` on a scenario file of the user's own, the commands
that error messages suggest, and ``servogantry frontier``."""

from __future__ import annotations

import json
import re
import shlex

import pandas as pd
import pytest
from text import YAML_ALIAS_BOMB, flat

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
    # each controller tuned as itself, one variant each (asmc: the paper's law)
    assert stated == 1 + 5 * 1 + 5 * 1 == total_evaluations("pid", 5) + total_evaluations(
        "asmc", 5) - 1  # fmt: skip
    spent = int(re.search(r"(\d+) simulations; budget", flat(result.output))[1])
    gains = read_gains_file(out)
    assert spent == 1 + sum(c.evaluations for c in gains.controllers.values()) <= stated
    # every tuned run is judged, printed and recorded
    assert {c.status for c in gains.controllers.values()} == {"OK"}
    assert flat(result.output).count(", OK;") == 2 and "warning" not in result.output
    assert "surface" not in gains.gains("asmc") and "compensation" not in gains.gains("asmc")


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


@pytest.mark.slow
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


@pytest.mark.slow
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


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("stage", "message"),
    [("axis: {M: 1.0e-6}\n", r"63\d{3} plant sub-steps per sample.*axis\.M = 1e-06 kg.*--max-work"),
     ("axis: {M: 1.0e6}\n", r"reference design .* is UNSTABLE.*axis\.M = 1e\+06 kg"),
     ("axis: {u_max: 1.0e-6}\n", r"reference design .* is UNSTABLE.*axis\.u_max = 1e-06 V")],
)  # fmt: skip
def test_tune_refuses_a_stage_it_cannot_tune(runner, tmp_path, stage, message):
    """A stage whose simulations would take hours (it ran for hours), or that the
    reference design cannot drive (a ZeroDivisionError): exit 2, a clear message."""
    path = _write(tmp_path, "extreme.yaml", MINE.replace("axis: {M: 1.4}\n", stage))
    result = runner.invoke(app, ["tune", str(path), "--controllers", "pid,asmc",
                                 "--out", str(tmp_path / "t.yaml")])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert re.search(message, flat(result.output)), result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not (tmp_path / "t.yaml").exists()


def test_tune_refuses_a_gantry_scenario(runner, tmp_path):
    result = runner.invoke(app, ["tune", "circle"])
    assert result.exit_code == 2
    text = flat(result.output)
    assert "gantry scenario" in text and "single-axis" in text and "sine's stored gains" in text


def test_tune_max_work_must_be_positive(runner, mine):
    result = runner.invoke(app, ["tune", str(mine), "--max-work", "-1"])
    assert result.exit_code == 2 and "--max-work = -1.0: must be a finite number > 0" in flat(
        result.output)  # fmt: skip


def test_a_tuned_controller_that_is_not_ok_is_a_warning_and_exit_3(runner, tmp_path):
    """A mode of tiny modal mass: every run stops at the position limit (it was a
    KeyError). The status is printed, recorded (JSON too, with its inf) and exit 3."""
    stage = MINE + "dynamics:\n  modes: [{frequency_hz: 300.0, modal_mass: 1.0e-9}]\n"
    path = _write(tmp_path, "tiny-mode.yaml", stage)
    out = tmp_path / "tuned.json"
    result = runner.invoke(app, ["tune", str(path), "--controller", "pid",
                                 "--max-evaluations", "2", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 3, result.output
    text = flat(result.output)
    assert "warning: pid: the tuned run is POSITION_LIMIT, so not feasible" in text
    assert "position limit 1 m reached" in text and "not OK: pid: POSITION_LIMIT" in text
    entry = read_gains_file(out).controllers["pid"]
    assert (entry.status, entry.feasible) == ("POSITION_LIMIT", False)
    assert entry.metrics["rms_error"] == float("inf") and "position limit" in entry.reasons[0]


@pytest.mark.parametrize(
    ("data", "message"),
    [(YAML_ALIAS_BOMB.encode(), "aliases (*name) expand to more than 50000 values"),
     (b"format: !!python/object:os.system {}\n", "could not determine a constructor"),
     (b"format: servogantry-gains\nversion: 1\nscenario: {name: \xff}\n", "not UTF-8 text"),
     (None, "controllers.pid.evaluations = 'abc': must be a whole number >= 0"),
     (None, "controllers.pid.feasible = 'maybe': must be true or false")],
)  # fmt: skip
def test_run_with_a_bad_gains_file_is_a_clear_error(runner, tuned, tmp_path, data, message):
    _, good = tuned
    if data is None:  # a field of the tune output spoilt
        field = "evaluations: abc" if "evaluations" in message else "feasible: maybe"
        key = field.split(":")[0]
        data = re.sub(rf"{key}: \S+", field, good.read_text(), count=1).encode()
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    result = runner.invoke(app, ["run", "sine", "--controllers", "pid", "--gains", str(path),
                                 "--no-figures", "--out", str(tmp_path / "o")])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "error: --gains: gains file" in flat(result.output)
    assert message in flat(result.output) and "Traceback" not in result.output
