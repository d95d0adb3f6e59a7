"""What the run report reads of a run folder, checked first (comparison/report/inputs.py).

Spec: ``servogantry report DIR`` (and :func:`write_run_report`) reads ``DIR/metrics.json``
and checks it before anything uses it: a file that is not JSON, not a servogantry
metrics document, of a layout version the report does not read, or with a field missing
or of the wrong type gives a :class:`ReportSourceError` naming the field (the command:
``error: ...`` and exit 2), never a traceback. A good folder's page puts the verdict at
the top, before the warnings, and marks the status cells of runs that are not OK.
"""

from __future__ import annotations

import copy
import json
import re
import shutil

import pytest

from servogantry.cli.main import app
from servogantry.comparison import run_comparison, write_comparison
from servogantry.comparison.report import ReportSourceError, write_report, write_run_report
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

#: A short sine (0.6 s) on which a PID with absurd gains finishes UNSTABLE; asmc is OK.
MIXED = BUILTIN_SCENARIOS["sine"].replace(
    name="mixed", duration=0.6, steady_after=0.2,
    gains={"pid": {"kp": 1e2, "ki": 1e4, "kd": 1e-9}},
)  # fmt: skip


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A real run folder (metrics.json, report.html; no figures, no traces)."""
    comparison = run_comparison(MIXED, ["pid", "asmc"])
    assert comparison.status("pid").status == "UNSTABLE" and comparison.status("asmc").ok
    out = tmp_path_factory.mktemp("report-inputs") / "mixed"
    write_comparison(comparison, out, figures=False, traces="none", command=["servogantry"])
    return out


@pytest.fixture(scope="module")
def good_doc(good) -> dict:
    return json.loads((good / "metrics.json").read_text())


def _folder(tmp_path, text: str):
    """A run folder whose metrics.json holds ``text``."""
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "metrics.json").write_text(text, encoding="utf-8")
    return folder


def _mutated(doc: dict, change) -> str:
    doc = copy.deepcopy(doc)
    change(doc)
    return json.dumps(doc)


def _set(path: tuple, value):
    def change(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        doc[last] = value

    return change


def _drop(path: tuple):
    def change(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        del doc[last]

    return change


# (case, the file's text from the good document, what the message must name)
CASES = {
    "not JSON": (lambda doc: '{"schema": "servogantry-metrics", "runs": [', "not valid JSON"),
    "a JSON list": (lambda doc: json.dumps([doc]), "schema"),
    "runs missing": (lambda doc: _mutated(doc, _drop(("runs",))), "runs"),
    "runs empty": (lambda doc: _mutated(doc, _set(("runs",), [])), "runs: empty"),
    "metrics hold a string": (
        lambda doc: _mutated(doc, _set(("runs", 0, "metrics", "rms_error"), "0.5 µm")),
        "runs[0].metrics.rms_error",
    ),
    "schema_version 1": (lambda doc: _mutated(doc, _set(("schema_version",), 1)),
                         "schema_version"),
    "status a number": (lambda doc: _mutated(doc, _set(("runs", 0, "status"), 3)),
                        "runs[0].status"),
    "scenario without definition": (
        lambda doc: _mutated(doc, _drop(("scenario", "definition"))), "scenario.definition"
    ),
    "a run not an object": (lambda doc: _mutated(doc, _set(("runs", 1), "pid")), "runs[1]"),
    "Ts a boolean": (lambda doc: _mutated(doc, _set(("runs", 0, "Ts"), True)), "runs[0].Ts"),
    "units missing": (lambda doc: _mutated(doc, _drop(("units",))), "units"),
    "warnings not a list": (lambda doc: _mutated(doc, _set(("warnings",), "none")), "warnings"),
    "verdict not an object": (lambda doc: _mutated(doc, _set(("verdict",), "pid wins")),
                              "verdict"),
    "another schema": (lambda doc: _mutated(doc, _set(("schema",), "servogantry-frontier")),
                       "schema"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_metrics_json_is_a_clear_error(case, good_doc, tmp_path):
    text, field = CASES[case]
    folder = _folder(tmp_path, text(good_doc))
    with pytest.raises(ReportSourceError) as err:
        write_run_report(folder)
    message = str(err.value)
    assert field in message, message
    assert "metrics.json" in message
    assert not (folder / "report.html").exists()


@pytest.mark.parametrize("case", list(CASES))
def test_the_report_command_exits_2_naming_the_field(case, good_doc, tmp_path, runner):
    text, field = CASES[case]
    folder = _folder(tmp_path, text(good_doc))
    done = runner.invoke(app, ["report", str(folder)])
    assert done.exit_code == 2, done.output
    assert isinstance(done.exception, SystemExit)  # exited, not raised
    assert "Traceback" not in done.output
    assert "error:" in done.output and field in " ".join(done.output.split())


def test_a_metrics_json_not_utf8_is_a_clear_error(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "metrics.json").write_bytes(b"\xff\xfe{\x00\x00garbage\x80")
    with pytest.raises(ReportSourceError, match=r"metrics\.json"):
        write_report(folder)


# The fields below are used by the page but not checked by read_metrics: each raises a
# bare KeyError / TypeError / ValueError / IndexError (reported as a bug).
PAGE_FIELDS = {
    "servogantry_version missing": _drop(("servogantry_version",)),
    "created missing": _drop(("created",)),
    "steady_window of strings": _set(("runs", 0, "steady_window"), ["a", "b"]),
    "steady_window empty": _set(("runs", 0, "steady_window"), []),
    "command of numbers": _set(("command",), [1, 2]),
    "a unit not a string": _set(("units", "rms_error"), ["m"]),
    "a move without its fields": _set(("runs", 0, "moves"), [{}]),
    "contour without its fields": _set(("contour",), [{}]),
}


@pytest.mark.parametrize("case", list(PAGE_FIELDS))
def test_fields_the_page_uses_are_checked_too(case, good_doc, tmp_path):
    folder = _folder(tmp_path, _mutated(good_doc, PAGE_FIELDS[case]))
    with pytest.raises(ReportSourceError):
        write_run_report(folder)


# --- a good folder ---------------------------------------------------------------------------


def test_good_folder_report_puts_the_verdict_first_and_marks_not_ok(good, good_doc, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(good, folder)
    (folder / "report.html").unlink()
    page = write_run_report(folder).read_text(encoding="utf-8")
    verdict_at = page.index("data-verdict")
    warnings_at = page.index("<h2>Warnings</h2>")
    assert verdict_at < warnings_at
    assert page.index("<h2>Verdict</h2>") < warnings_at
    verdict = re.search(r"<p[^>]*data-verdict[^>]*>([^<]*)</p>", page)[1]
    assert verdict.startswith("asmc is the only controller")  # pid excluded, not OK
    assert good_doc["verdict"]["winner"] == "asmc"
    metrics = re.search(r'<table data-table="metrics">.*?</table>', page, re.S)[0]
    rows = dict(re.findall(r'<tr><td class="text">([^<]+)</td>.*?(<td class="[^"]*">'
                           r"(?:OK|UNSTABLE)</td>)", metrics))  # fmt: skip
    assert rows["pid"] == '<td class="text bad">UNSTABLE</td>'
    assert rows["asmc"] == '<td class="text">OK</td>'
    warnings = page[warnings_at : page.index("<h2>Reproduce</h2>")]
    assert "pid: UNSTABLE" in warnings


def test_the_report_command_on_a_good_folder(good, tmp_path, runner):
    folder = tmp_path / "copy"
    shutil.copytree(good, folder)
    out = tmp_path / "page.html"
    done = runner.invoke(app, ["report", str(folder), "--out", str(out)])
    assert done.exit_code == 0, done.output
    page = out.read_text(encoding="utf-8")
    assert page.index("data-verdict") < page.index("<h2>Warnings</h2>")
    assert 'class="text bad">UNSTABLE<' in page


def test_a_version_2_file_is_still_read(good_doc, tmp_path):
    # version 2: before assessments and verdicts (the run's status was the simulator's)
    doc = copy.deepcopy(good_doc)
    doc["schema_version"] = 2
    del doc["verdict"]
    for run in doc["runs"]:
        del run["assessment"]
        run["status"] = "OK"
    page = write_run_report(_folder(tmp_path, json.dumps(doc))).read_text(encoding="utf-8")
    assert "data-verdict" not in page and 'class="text bad"' not in page
