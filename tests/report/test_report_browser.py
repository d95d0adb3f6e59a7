"""The HTML reports in a real browser: headless Chromium (Debian's ``chromium``) via Playwright.

Each kind of report (a run folder, a sweep result, an identification output) must load
with no console error and no request but the file itself, render every figure with a
non-zero size, and hold the numbers of its source in its tables; a report with a missing
figure, or referring to a file outside itself, must fail the same check. Screenshots go
to the test's own folder: the tests write nothing into the source tree
(``tools/report_screenshot.py`` regenerates the docs' screenshot on purpose).
"""

from __future__ import annotations

import json
import shutil

import yaml
from PIL import Image
from report_checks import FAILED_RUN, ROOT, TOOL, check_report

from servogantry.comparison.report import write_identification_report, write_run_report
from servogantry.comparison.report import write_sweep_report as sweep_report_html
from servogantry.simulation.metrics import METRIC_NAMES
from servogantry.sweeps.report import build_report


def test_run_report_loads_offline_with_every_figure_and_the_metrics(browser, run_folder, tmp_path):
    report = run_folder / "report.html"
    doc = json.loads((run_folder / "metrics.json").read_text())
    docs_shot = ROOT / "docs" / "figures" / "report.png"
    before = docs_shot.stat().st_mtime_ns if docs_shot.exists() else None
    found = check_report(browser, report, screenshot=tmp_path / "report.png")
    assert found["problems"] == []
    assert {f["name"] for f in found["figures"]} == {p.rsplit(".", 1)[0] for p in doc["figures"]}
    assert len(found["figures"]) >= 7
    # the table holds metrics.json's numbers exactly (SI in data-value, shown in µm / V)
    rows = found["tables"]["metrics"]["rows"]
    assert len(rows) == len(doc["runs"])
    for row, run in zip(rows, doc["runs"], strict=True):
        assert row[:3] == [run["controller"], run["axis"], run["status"]]
        assert [float(v) for v in row[3:]] == [run["metrics"][k] for k in METRIC_NAMES]
    text = report.read_text()
    assert "http://" not in text and "https://" not in text  # nothing to fetch
    assert "servogantry run sine-short.yaml" in text  # the command that reproduces it
    # the screenshot is the first screen, in the test's folder; the docs' one is untouched
    with Image.open(tmp_path / "report.png") as shot:
        assert shot.size == (TOOL.VIEWPORT["width"], TOOL.VIEWPORT["height"])
    assert (docs_shot.stat().st_mtime_ns if docs_shot.exists() else None) == before


def test_a_report_with_a_missing_figure_fails_the_check(browser, run_folder, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(run_folder, broken)
    (broken / "friction.png").unlink()
    path = write_run_report(broken)
    problems = check_report(browser, path)["problems"]
    assert problems == ["figure friction not rendered"]


def test_a_report_referring_outside_itself_fails_the_check(browser, run_folder, tmp_path):
    path = tmp_path / "report.html"
    text = (run_folder / "report.html").read_text()
    path.write_text(text.replace("</body>", '<img src="elsewhere.png"></body>'))
    problems = check_report(browser, path)["problems"]
    assert any(p.startswith("request:") for p in problems), problems


def test_sweep_report_in_the_browser(browser, sweep_results, tmp_path):
    path = sweep_report_html(sweep_results, tmp_path / "sweep.html")
    found = check_report(browser, path)
    assert found["problems"] == []
    assert {f["name"] for f in found["figures"]} == {
        "rms_error_by_controller", "rms_error_vs_friction.Fs"}  # fmt: skip
    # the per-controller statistics: the numbers of build_report, SI, exactly
    summary = build_report(sweep_results).summary
    table = found["tables"]["summary"]
    assert table["headers"][:3] == ["controller", "runs", "OK"]
    assert "rms_error_median [µm]" in table["headers"]
    for row, (_, expected) in zip(table["rows"], summary.iterrows(), strict=True):
        assert row[0] == expected["controller"]
        assert [float(v) for v in row[1:]] == [float(v) for v in expected.iloc[1:]]
    failed = found["tables"]["failed"]["rows"]
    assert [float(r[0]) for r in failed] == [FAILED_RUN]


def test_identification_report_in_the_browser(browser, identified, tmp_path):
    path = write_identification_report(identified, tmp_path / "params.html")
    found = check_report(browser, path)
    assert found["problems"] == []
    assert {f["name"] for f in found["figures"]} == {"params-plant", "params-dynamic"}
    doc = yaml.safe_load(identified.read_text())
    # the parameters to use, exactly the file's
    rows = dict(found["tables"]["parameters"]["rows"])
    assert float(rows["axis.M"]) == doc["axis"]["M"]
    assert float(rows["friction.beta0"]) == doc["friction"]["beta0"]
    # each fit's estimates with their 95 % intervals
    for kind in ("plant", "dynamic"):
        estimates = doc["identification"][kind]["estimates"]
        table = found["tables"][f"estimates-{kind}"]["rows"]
        assert [r[0] for r in table] == list(estimates)
        for name, value, low, high, *_ in table:
            e = estimates[name]
            assert (float(value), float(low), float(high)) == (e["value"], e["low"], e["high"])


def test_identification_report_without_figures(browser, identified, tmp_path):
    lone = tmp_path / "lone.yaml"
    shutil.copy(identified, lone)  # no lone-*.png beside it
    found = check_report(browser, write_identification_report(lone))
    assert found["problems"] == [] and found["figures"] == []


def test_frontier_report_in_the_browser(browser, frontier_folder):
    import pandas as pd

    found = check_report(browser, frontier_folder / "report.html")
    assert found["problems"] == []
    assert {f["name"] for f in found["figures"]} == {"frontier"}
    frame = pd.read_csv(frontier_folder / "frontier.csv", keep_default_na=False)
    rows = found["tables"]["frontier"]["rows"]
    assert len(rows) == len(frame) == 4
    numeric = list(frame.columns[1:-2])  # between the controller and status, reason
    for row, (_, expected) in zip(rows, frame.iterrows(), strict=True):
        assert row[0] == expected["controller"]
        assert row[-2:] == [expected["status"], expected["reason"]]
        assert [float(v) for v in row[1:-2]] == [float(expected[c]) for c in numeric]
    text = (frontier_folder / "report.html").read_text()
    assert "vs pid&#x27;s frontier" in text or "vs pid's frontier" in text
