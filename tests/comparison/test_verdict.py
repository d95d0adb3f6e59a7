"""The verdict of a comparison, the statuses it rests on, and where they are shown.

Spec (comparison/verdict.py, comparison/run.py, cli/main.py, cli/tables.py): the winner is
the controller with the lowest error among the runs whose status is ``OK``, never a
saturated, unstable or stopped one; the ratio is the runner-up's error over the winner's;
when both errors are within ``FLOOR_MULTIPLE`` x the encoder floor ``q / sqrt(12)`` the
verdict carries a caveat. ``metrics.json`` (schema_version 3) records each run's status
and assessment and the verdict. ``servogantry run`` prints the table (engineering
notation, a status column, 80 columns wide without cutting anything) and ``verdict: ...``,
and exits with 1 when a run stopped, else 3 when a run finished not ``OK``. Figure
captions name the controllers that are not OK; the frontier refuses repeated bandwidths
and leaves not-OK runs out of its dominance sentences.
"""

from __future__ import annotations

import json
import math
import re
from importlib.resources import files

import numpy as np
import pandas as pd
import pytest
from jsonschema import Draft202012Validator
from text import flat
from typer.testing import CliRunner

import servogantry as sg
from servogantry.cli.main import app
from servogantry.comparison import run_comparison, write_comparison
from servogantry.comparison.frontier import (
    at_bandwidth,
    check_bandwidths,
    dominance_lines,
    run_frontier,
)
from servogantry.comparison.plotting import caption
from servogantry.comparison.verdict import FLOOR_MULTIPLE, verdict
from servogantry.formatting import PREFIXES
from servogantry.models.base import ParameterError
from servogantry.simulation.assessment import (
    ASSESSED,
    ERROR_MULTIPLE,
    EXIT_NOT_OK,
    SATURATION_SHARE,
    Assessment,
    assess_result,
)
from servogantry.simulation.results import Status
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

Q = 1e-7  # encoder resolution of the unit tests [m]
FLOOR = Q / math.sqrt(12.0)
#: A short sine (0.6 s, steady window from 0.2 s): cheap runs.
SHORT = BUILTIN_SCENARIOS["sine"].replace(name="short", duration=0.6, steady_after=0.2)
#: The short sine with a PID whose gains make the loop unstable (it finishes, far off).
WILD_GAINS = {"kp": 1e2, "ki": 1e4, "kd": 1e-9}
MIXED = SHORT.replace(name="mixed", gains={"pid": WILD_GAINS})


def _judged(status: str) -> Assessment:
    return Assessment(status, () if status == "OK" else ("a reason",), 0.0, 0.0, 1.0)


def _activity(*names: str) -> dict[str, dict]:
    return {n: {"rms_u": 0.1 * (i + 1), "u_total_variation_per_s": 100.0 * (i + 1)}
            for i, n in enumerate(names)}  # fmt: skip


def _schema() -> dict:
    return json.loads(files("servogantry.comparison").joinpath("metrics.schema.json").read_text())


# --- verdict() on given numbers -------------------------------------------------------------


def test_winner_is_the_lowest_error_among_ok_runs_only():
    errors = {"pid": 3e-6, "smc": 1e-6, "asmc": 4e-7, "asmc-integral": 1e-8}
    statuses = {"pid": _judged("OK"), "smc": _judged("OK"), "asmc": _judged("SATURATED"),
                "asmc-integral": _judged("UNSTABLE")}  # fmt: skip
    doc = verdict("bandwidth", errors, _activity(*errors), statuses, Q, "rms_error_steady")
    assert doc["winner"] == "smc" and doc["runner_up"] == "pid"
    assert doc["ratio"] == pytest.approx(3e-6 / 1e-6, rel=1e-15)
    assert doc["errors"] == {"smc": 1e-6, "pid": 3e-6}
    assert doc["activity"]["smc"] == {"rms_u": 0.2, "tv_u": 200.0}
    assert doc["excluded"] == {"asmc": "SATURATED", "asmc-integral": "UNSTABLE"}
    assert doc["at_encoder_floor"] is False
    assert doc["text"].startswith("smc wins")
    assert "asmc SATURATED" in doc["text"] and "asmc-integral UNSTABLE" in doc["text"]
    assert "protocol 1" in doc["footing"]


def test_ratio_and_footing_of_protocol_2():
    errors = {"a": 2e-6, "b": 5e-7, "c": 7e-7}
    statuses = {n: _judged("OK") for n in errors}
    doc = verdict("activity", errors, _activity(*errors), statuses, 0.0, "contour_rms")
    assert (doc["winner"], doc["runner_up"]) == ("b", "c")
    assert doc["ratio"] == pytest.approx(7e-7 / 5e-7, rel=1e-15)
    assert doc["excluded"] == {} and doc["encoder_floor"] == 0.0
    assert "protocol 2" in doc["footing"] and "contour" in doc["text"]


@pytest.mark.parametrize("errors, at_floor", [
    ((0.5 * FLOOR, 1.9 * FLOOR), True),
    ((1.0 * FLOOR, FLOOR_MULTIPLE * FLOOR * (1 - 1e-9)), True),
    ((1.0 * FLOOR, FLOOR_MULTIPLE * FLOOR * (1 + 1e-9)), False),
    ((3.0 * FLOOR, 4.0 * FLOOR), False),
])  # fmt: skip
def test_encoder_floor_caveat_only_when_both_errors_are_within_it(errors, at_floor):
    e = {"a": errors[0], "b": errors[1]}
    doc = verdict("bandwidth", e, _activity("a", "b"), {n: _judged("OK") for n in e}, Q,
                  "rms_error_steady")  # fmt: skip
    assert doc["encoder_floor"] == pytest.approx(FLOOR, rel=1e-15)
    assert doc["at_encoder_floor"] is at_floor
    assert ("Caveat" in doc["text"]) is at_floor


def test_no_encoder_floor_without_quantisation():
    e = {"a": 1e-12, "b": 2e-12}
    doc = verdict("bandwidth", e, _activity("a", "b"), {n: _judged("OK") for n in e}, 0.0,
                  "rms_error_steady")  # fmt: skip
    assert doc["at_encoder_floor"] is False and "Caveat" not in doc["text"]


def test_no_winner_when_no_run_is_ok():
    errors = {"pid": 1e-6, "smc": 2e-6}
    statuses = {"pid": _judged("UNSTABLE"), "smc": _judged("POSITION_LIMIT")}
    doc = verdict("bandwidth", errors, _activity(*errors), statuses, Q, "rms_error_steady")
    assert doc["winner"] is None and doc["runner_up"] is None and doc["ratio"] is None
    assert doc["errors"] == {} and doc["activity"] == {}
    assert doc["excluded"] == {"pid": "UNSTABLE", "smc": "POSITION_LIMIT"}
    assert doc["text"].startswith("no winner")


def test_one_ok_run_is_the_winner_without_a_ratio():
    errors = {"pid": 1e-7, "asmc": 5e-6}
    statuses = {"pid": _judged("SATURATED"), "asmc": _judged("OK")}
    doc = verdict("bandwidth", errors, _activity(*errors), statuses, Q, "rms_error_steady")
    assert doc["winner"] == "asmc" and doc["runner_up"] is None and doc["ratio"] is None
    assert doc["errors"] == {"asmc": 5e-6}
    assert "only controller" in doc["text"] and "pid SATURATED" in doc["text"]


def test_an_ok_run_with_an_undefined_error_is_not_the_winner():
    errors = {"a": math.nan, "b": 2e-6}
    doc = verdict("bandwidth", errors, _activity(*errors), {n: _judged("OK") for n in errors},
                  Q, "rms_error_steady")  # fmt: skip
    assert doc["winner"] == "b" and doc["runner_up"] is None


# --- metrics.json of a real comparison -------------------------------------------------------


@pytest.fixture(scope="module")
def mixed():
    """The short sine: pid unstable (absurd gains), the three sliding-mode laws OK."""
    return run_comparison(MIXED, ["pid", "smc", "asmc", "asmc-integral"])


def _check_verdict_against_runs(doc: dict, resolution: float) -> None:
    runs = {r["controller"]: r for r in doc["runs"]}
    ok = sorted((r["metrics"]["rms_error_steady"], n) for n, r in runs.items()
                if r["status"] == "OK")  # fmt: skip
    v = doc["verdict"]
    assert v["excluded"] == {n: r["status"] for n, r in runs.items() if r["status"] != "OK"}
    assert v["winner"] == ok[0][1] and v["runner_up"] == ok[1][1]
    assert v["errors"] == {ok[0][1]: ok[0][0], ok[1][1]: ok[1][0]}
    assert v["ratio"] == pytest.approx(ok[1][0] / ok[0][0], rel=1e-12)
    for name in (ok[0][1], ok[1][1]):
        m = runs[name]["metrics"]
        assert v["activity"][name] == {"rms_u": m["rms_u"], "tv_u": m["u_total_variation_per_s"]}
    floor = resolution / math.sqrt(12.0)
    assert v["encoder_floor"] == pytest.approx(floor, rel=1e-15)
    assert v["at_encoder_floor"] is (ok[1][0] <= FLOOR_MULTIPLE * floor)


def test_metrics_json_validates_and_its_verdict_follows_the_runs(mixed, tmp_path):
    doc = mixed.to_json(command=["servogantry", "run"])
    Draft202012Validator(_schema()).validate(doc)
    _check_verdict_against_runs(doc, MIXED.sensor.resolution)
    assert doc["verdict"]["winner"] != "pid" and "pid" in doc["verdict"]["excluded"]
    # the file written (NaN as null) too
    write_comparison(mixed, tmp_path / "out", figures=False, traces="none", report=False)
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    Draft202012Validator(_schema()).validate(written)
    _check_verdict_against_runs(written, MIXED.sensor.resolution)


def test_metrics_json_runs_carry_status_message_and_assessment(mixed):
    doc = mixed.to_json(command=[])
    for run in doc["runs"]:
        name = run["controller"]
        judged = mixed.status(name)
        assert run["status"] == judged.status == ("UNSTABLE" if name == "pid" else "OK")
        numbers = run["assessment"]
        assert numbers["clip_share"] == judged.clip_share
        assert numbers["error_ratio"] == judged.error_ratio
        assert numbers["growth"] == judged.growth
        result = mixed.results[name]
        steady = result.time >= MIXED.steady_after
        ref = result["reference"]
        ratio = np.max(np.abs(result["error"][steady])) / (0.5 * (ref.max() - ref.min()))
        assert numbers["error_ratio"] == pytest.approx(ratio, rel=1e-12)
        for reason in judged.reasons:
            assert reason in run["message"]
    pid = next(r for r in doc["runs"] if r["controller"] == "pid")
    assert pid["assessment"]["error_ratio"] > ERROR_MULTIPLE
    assert any(w.startswith("pid: UNSTABLE") for w in doc["warnings"])
    assert not any(w.startswith(("smc", "asmc")) for w in doc["warnings"])


def test_caption_names_the_controllers_not_ok(mixed):
    text = caption(mixed, mixed.results["asmc"])
    assert "NOT OK" in text
    tail = text.split("NOT OK", 1)[1]
    assert "pid UNSTABLE" in tail
    assert not any(n in tail for n in ("smc", "asmc"))


def test_caption_of_an_all_ok_comparison_says_nothing_of_it():
    comparison = run_comparison(SHORT, ["asmc"])
    assert comparison.status("asmc").ok
    assert "NOT OK" not in caption(comparison, comparison.results["asmc"])


# --- the command line ----------------------------------------------------------------------


def test_run_flexible_exits_not_ok_and_says_so(runner, tmp_path):
    # pid and smc finish UNSTABLE on the flexible stage (asmc-integral, a default
    # controller, leaves the position limit there: that run would exit 1)
    out = tmp_path / "flexible"
    done = runner.invoke(app, ["run", "flexible", "--controllers", "pid,smc", "--no-figures",
                               "--traces", "none", "--out", str(out)])  # fmt: skip
    assert done.exit_code == EXIT_NOT_OK == 3, done.output
    text = flat(done.output)
    rows = [line for line in done.output.splitlines() if line.startswith(("pid", "smc"))]
    assert len(rows) == 2 and all(line.rstrip().endswith("UNSTABLE") for line in rows), rows
    assert "not OK: pid [bandwidth]: UNSTABLE" in text
    assert "not OK: smc [bandwidth]: UNSTABLE" in text
    assert "verdict: no winner" in text and "diverged" not in text
    doc = json.loads((out / "metrics.json").read_text())
    Draft202012Validator(_schema()).validate(doc)
    for run in doc["runs"]:
        assert run["status"] == "UNSTABLE"
        numbers = run["assessment"]
        for key in ("clip_share", "error_ratio", "growth"):
            assert isinstance(numbers[key], float) and math.isfinite(numbers[key]), key
        assert numbers["clip_share"] > SATURATION_SHARE
        assert numbers["error_ratio"] > ERROR_MULTIPLE
        assert "amplitude" in run["message"] and "clip" in run["message"]
        assert any(w.startswith(f"{run['controller']}: UNSTABLE") for w in doc["warnings"])
    assert doc["verdict"]["winner"] is None
    assert doc["verdict"]["excluded"] == {"pid": "UNSTABLE", "smc": "UNSTABLE"}


def test_run_with_a_stopped_run_exits_1_before_3(runner, tmp_path):
    # pid leaves the position limit (stops); pid-lugre finishes UNSTABLE
    wild = SHORT.replace(name="wild", controllers=("pid", "pid-lugre"),
                         gains={"pid": {"kp": 10.0, "ki": 1e8, "kd": 1e-9},
                                "pid-lugre": WILD_GAINS})  # fmt: skip
    path = tmp_path / "wild.yaml"
    path.write_text(wild.to_yaml())
    done = runner.invoke(app, ["run", str(path), "--no-figures", "--traces", "none",
                               "--out", str(tmp_path / "out")])  # fmt: skip
    assert done.exit_code == 1, done.output
    text = flat(done.output)
    assert "diverged: pid [bandwidth]: POSITION_LIMIT" in text
    assert "not OK: pid-lugre [bandwidth]: UNSTABLE" in text


#: A table cell: a number in engineering notation with its unit.
CELL = re.compile(r"(-?\d+(?:\.\d+)?) ([fpnµmkMGTP]?)(m|V/s|V)\b")
UNIT_PREFIX = {p: k for k, p in PREFIXES.items()}


def _cells(line: str) -> list[float]:
    return [float(m[0]) * 1000.0 ** UNIT_PREFIX[m[1]] for m in CELL.findall(line)]


@pytest.mark.parametrize("scenario", ["sine", "circle"])
def test_table_fits_80_columns_without_cutting(scenario, tmp_path):
    out = tmp_path / "o"
    done = CliRunner(env={"COLUMNS": "80"}).invoke(
        app, ["run", scenario, "--no-figures", "--traces", "none", "--out", str(out)]
    )
    assert done.exit_code == 0, done.output
    lines = done.output.splitlines()
    assert max(len(line) for line in lines) <= 80, max(lines, key=len)
    assert "…" not in done.output
    assert "verdict:" in done.output
    doc = json.loads((out / "metrics.json").read_text())
    keys = ("rms_error", "max_error", "rms_error_steady", "rms_u", "u_total_variation_per_s")
    for run in doc["runs"]:
        label = run["controller"] + (f" {run['axis']}" if scenario == "circle" else "")
        (row,) = [line for line in lines if line.startswith(label + "  ")]
        assert row.rstrip().endswith("OK")
        shown = _cells(row)
        assert len(shown) == len(keys), row
        for value, key in zip(shown, keys, strict=True):  # the 4 digits shown, not cut
            exact = run["metrics"][key]
            assert value == pytest.approx(exact, rel=5.01e-4), (label, key, row)


# --- the frontier ----------------------------------------------------------------------------


def test_check_bandwidths_refuses_a_repeated_bandwidth():
    with pytest.raises(ParameterError, match="more than once") as err:
        check_bandwidths([20, 20, 40])
    assert re.search(r"\b20\b", str(err.value)) and "40" not in str(err.value)
    assert check_bandwidths([20, 40]) == (20.0, 40.0)


def test_frontier_rows_carry_statuses_and_not_ok_runs_are_left_out():
    frame = run_frontier(SHORT, ["pid"], [40.0, 1500.0])
    assert set(frame["status"]) <= {*ASSESSED, *(s.name for s in Status)}  # upper case
    for row in frame.itertuples():
        single = sg.simulate(at_bandwidth(SHORT, "pid", row.bandwidth_hz),
                             **SHORT.simulate_kwargs())  # fmt: skip
        judged = assess_result(single, SHORT.steady_after)
        assert row.status == judged.status
        assert row.reason == "; ".join(judged.reasons)
    statuses = dict(zip(frame["bandwidth_hz"], frame["status"], strict=True))
    assert statuses[40.0] == "OK" and statuses[1500.0] != "OK"
    (line,) = dominance_lines(frame)
    assert f"not OK, left out: 1500 Hz {statuses[1500.0]}" in line
    assert "on the frontier at 40 Hz" in line


def test_dominance_line_of_a_controller_never_ok():
    frame = pd.DataFrame({
        "controller": ["pid", "pid", "asmc"], "bandwidth_hz": [20.0, 40.0, 20.0],
        "rms_error": [1e-6, 2e-7, 5e-7], "max_error_steady": [2e-6, 4e-7, 1e-6],
        "rms_u": [0.1, 0.2, 0.1], "tv_u": [100.0, 50.0, 80.0],
        "status": ["UNSTABLE", "SATURATED", "OK"], "reason": ["r", "r", ""],
    })  # fmt: skip
    lines = dominance_lines(frame)
    assert lines[0] == ("pid: not OK at any bandwidth (not OK, left out: 20 Hz UNSTABLE, "
                        "40 Hz SATURATED)")  # fmt: skip
    assert lines[1] == "asmc: on the frontier at 20 Hz"  # the lower errors not OK do not count
