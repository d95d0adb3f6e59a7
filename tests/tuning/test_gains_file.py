"""Gains files (protocol 2 on any scenario): written by tune, read back, checked against the
stage they were tuned on; the stored gains of the built-in scenarios in the same format."""

from __future__ import annotations

import dataclasses
import json

import pytest
from text import YAML_ALIAS_BOMB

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


#: A valid file's head, for the malformed files below.
HEAD = "format: servogantry-gains\nversion: 1\nscenario: {name: s}\n"
PID = "controllers:\n  pid:\n    gains: {kp: 1.0e6}\n"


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
     ("{a: 1}\n", "neither a gains file"),
     (HEAD + PID + "    evaluations: abc\n",
      r"controllers\.pid\.evaluations = 'abc': must be a whole number >= 0"),
     (HEAD + PID + "    evaluations: -3\n", r"controllers\.pid\.evaluations = -3"),
     (HEAD + PID + "    feasible: maybe\n",
      r"controllers\.pid\.feasible = 'maybe': must be true or false"),
     (HEAD + PID + "    feasible: 1\n", r"controllers\.pid\.feasible = 1"),
     (HEAD + PID + "    status: FINE\n", r"controllers\.pid\.status = 'FINE': must be one of OK"),
     (HEAD + PID + "    feasible: true\n    status: UNSTABLE\n",
      r"feasible is true but controllers\.pid\.status = UNSTABLE"),
     (HEAD + PID + "    status: SATURATED\n    feasible: false\n    reasons: clipped\n",
      r"controllers\.pid\.reasons = 'clipped': must be a list of strings"),
     (HEAD + PID + "    metrics: {rms_error: small}\n",
      r"controllers\.pid\.metrics\.rms_error = 'small': must be a number"),
     (HEAD + PID + "    gain: {kp: 1.0}\n", r"controllers\.pid: unknown key 'gain'"),
     (HEAD + "controllers:\n  pid: {metrics: {}}\n", r"controllers\.pid\.gains is missing"),
     (HEAD + PID + "budget: {rms_u: -1.0, tv_u: 2.0}\n",
      r"budget\.rms_u = -1\.0: must be a finite number > 0 \[V\]"),
     (HEAD + PID + "budget: {rms_u: 1.0}\n", r"budget: tv_u is missing"),
     (HEAD + PID + "budget: {rms_u: 1.0, tv_u: 2.0, rms_e: 1.0}\n", r"budget: unknown key 'rms_e'"),
     (HEAD.replace("{name: s}", "{name: s, sha256: xyz}") + PID, r"scenario\.sha256 = 'xyz'"),
     (HEAD.replace("{name: s}", "{name: 7}") + PID, r"scenario\.name = 7"),
     (HEAD.replace("version: 1", "version: true") + PID, r"version = True"),
     (HEAD + PID + "created: [2026]\n", r"created = \[2026\]: must be a string"),
     (HEAD + PID + "extra: 1\n", r"the file: unknown key 'extra'"),
     ('{"scenario": "s", "controller": "pid", "gains": {"kp": 1.0}, "evaluations": "x"}',
      r"evaluations = 'x'"),
     ('{"scenario": "s", "controller": "pid", "gains": {"kp": 1.0}, "extra": 1}',
      r"unknown key 'extra'")],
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


@pytest.mark.parametrize(
    ("data", "message"),
    [(YAML_ALIAS_BOMB.encode(), "aliases .* expand to more than"),
     (b"format: !!python/object:os.system {}\n", "could not determine a constructor"),
     (b"format: servogantry-gains\nversion: 1\nscenario: {name: \xff\xfe}\n",
      "not UTF-8 text: byte 0xff at line 3"),
     (b"", "a mapping expected, got None")],
)  # fmt: skip
def test_the_safe_readers_refusals_are_gains_file_errors(tmp_path, data, message):
    """The YAML reader's own refusals are this file's errors (``run --gains`` turns them
    into a clear exit 2; they were tracebacks)."""
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    with pytest.raises(GainsFileError, match=message) as err:
        read_gains_file(path)
    assert "bad.yaml" in str(err.value)


def test_the_status_of_each_tuned_run_is_recorded_and_read_back(tuned, tmp_path):
    results, path = tuned
    read = read_gains_file(path)
    for name, result in results.items():
        entry = read.controllers[name]
        assert entry.status == result.status == "OK" and entry.reasons == ()
    assert "status: OK" in path.read_text()
    # a controller whose tuned run is not OK: recorded as such, with its reasons
    bad = dataclasses.replace(results["smc"], feasible=False, status="UNSTABLE",
                              reasons=("steady max|e| 900 µm is 0.9 x the amplitude",))  # fmt: skip
    doc = gains_file(SHORT, {"pid": results["pid"], "smc": bad})
    written = write_gains_file(tmp_path / "mixed.yaml", doc)
    entry = read_gains_file(written).controllers["smc"]
    assert (entry.feasible, entry.status, entry.reasons) == (False, "UNSTABLE", bad.reasons)


def test_a_file_without_statuses_is_still_read(tuned, tmp_path):
    """Files written before statuses were recorded (the older stored gains) read, their
    status unknown."""
    _, path = tuned
    text = "".join(line for line in path.read_text().splitlines(keepends=True)
                   if not line.lstrip().startswith(("status:", "reasons:")))  # fmt: skip
    old = tmp_path / "old.yaml"
    old.write_text(text)
    read = read_gains_file(old)
    assert {c.status for c in read.controllers.values()} == {None}
    assert read.gains("pid") == read_gains_file(path).gains("pid")


def test_the_json_of_tune_out_reads_back_with_infinite_metrics(tuned, tmp_path):
    """``tune --out FILE.json`` writes ``Infinity`` for a loop it could not measure; it
    reads back as inf (and an unquoted YAML date as text)."""
    results, _ = tuned
    doc = gains_file(SHORT, results, created="2026-01-02T03:04:05+00:00").to_dict()
    doc["controllers"]["smc"]["metrics"]["sensitivity_peak_db"] = float("inf")
    path = tmp_path / "tuned.json"
    path.write_text(json.dumps(doc, indent=2))
    assert "Infinity" in path.read_text()
    read = read_gains_file(path)
    assert read.controllers["smc"].metrics["sensitivity_peak_db"] == float("inf")
    assert read.gains("pid") == results["pid"].gains
    unquoted = tmp_path / "date.yaml"
    unquoted.write_text(HEAD + PID + "created: 2026-01-02T03:04:05+00:00\n")
    assert read_gains_file(unquoted).created.startswith("2026-01-02T03:04:05")


def test_circle_takes_sines_stored_gains_without_a_warning(tmp_path):
    """The built-in circle's stored gains are sine's (by name): no "tuned on another stage"
    warning for them; the same file handed over as --gains is checked as any file."""
    circle = BUILTIN_SCENARIOS["circle"]
    stored = stored_gains(circle)
    assert check_gains_apply(stored, circle) == []
    copy = tmp_path / "sine.yaml"
    write_gains_file(copy, stored)
    with pytest.raises(GainsFileError, match="tuned on another stage"):
        check_gains_apply(read_gains_file(copy), circle)
