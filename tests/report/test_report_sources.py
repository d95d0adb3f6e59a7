"""``servogantry report`` on each kind of output (comparison/report/sources.py).

Spec (docs/report.md): ``servogantry report DIR|results.parquet|params.yaml [--out FILE]``
writes one self-contained HTML page: of a run folder (``DIR/report.html``), of a sweep
result (``<stem>-report.html`` beside it: statistics per controller, worst and failed
runs, sensitivity, the sweep figures) or of an identification output (``<stem>-report.html``:
the parameters, each fit's estimates with their intervals and its figure, the warnings).
A folder holding one sweep result or one parameter file stands for it. Anything else exits
with code 2 and a message.
"""

from __future__ import annotations

import base64
import re

import pytest
import yaml
from report_checks import FAILED_RUN
from text import flat

from servogantry.cli.main import app
from servogantry.sweeps.report import build_report

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _inline_pngs(text: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', text)]


def _self_contained(text: str) -> None:
    assert "http://" not in text and "https://" not in text
    assert not re.search(r'(src|href)="(?!data:)', text)  # nothing referred to by address
    assert "<script" not in text


def _headings(text: str) -> list[str]:
    return re.findall(r"<h2>([^<]+)</h2>", text)


def test_report_of_a_sweep_result(runner, sweep_results):
    done = runner.invoke(app, ["report", str(sweep_results)])
    assert done.exit_code == 0, done.output
    out = sweep_results.with_name("results-report.html")
    assert "report written to" in flat(done.output) and out.is_file()
    text = out.read_text(encoding="utf-8")
    _self_contained(text)
    assert _headings(text)[:3] == ["Warnings", "Reproduce", "Per controller (statistics over "
                                   "the OK runs)"]  # fmt: skip
    for heading in (
        "Figures",
        "Worst runs",
        "Runs not OK (stopped, saturated or unstable)",
        "Sensitivity",
    ):
        assert heading in _headings(text)
    pngs = _inline_pngs(text)
    assert len(pngs) == 2 and all(p.startswith(PNG_MAGIC) for p in pngs)
    assert "1 runs not OK" in text  # the warning
    assert f'<td data-value="{float(FAILED_RUN)!r}">{FAILED_RUN}</td>' in text
    # errors shown in µm, the metres kept in data-value
    summary = build_report(sweep_results).summary
    for column in ("rms_error_median", "rms_error_worst", "max_error_p95"):
        value = float(summary[column].iloc[0])
        cell = re.search(rf'<td data-value="{re.escape(repr(value))}">([^<]+)</td>', text)
        assert cell is not None and float(cell.group(1)) == pytest.approx(value * 1e6, rel=1e-3)
        assert f"<th>{column.replace('_', '_<wbr>')} [µm]</th>" in text  # may break at _
    assert "friction.Fs" in text.split("Sensitivity")[-1]  # the influential parameter


def test_report_of_an_identification_output(runner, identified):
    done = runner.invoke(app, ["report", str(identified)])
    assert done.exit_code == 0, done.output
    out = identified.with_name("params-report.html")
    text = out.read_text(encoding="utf-8")
    _self_contained(text)
    assert _headings(text) == [
        "Warnings", "Reproduce", "Parameters", "plant fit (plant.csv)",
        "dynamic fit (dynamic.csv)", "Parameter file", "Versions",
    ]  # fmt: skip
    # each fit's figure sits in its own section
    plant, dynamic = text.split("<h2>plant fit")[1], text.split("<h2>dynamic fit")[1]
    assert 'data-figure="params-plant"' in plant.split("<h2>")[0]
    assert 'data-figure="params-dynamic"' in dynamic.split("<h2>")[0]
    assert all(p.startswith(PNG_MAGIC) for p in _inline_pngs(text))
    doc = yaml.safe_load(identified.read_text())
    m = doc["identification"]["plant"]["estimates"]["M"]
    assert f'<td data-value="{m["value"]!r}">' in text and f'<td data-value="{m["low"]!r}">' in text
    assert "residual RMS" in text and "identified" in text
    assert "servogantry parameter file" in text  # the file itself, to copy


def test_report_of_a_folder_holding_one_output(runner, identified, tmp_path):
    done = runner.invoke(app, ["report", str(identified.parent), "--out", str(tmp_path / "i.html")])
    assert done.exit_code == 0, done.output
    assert "servogantry identify: params.yaml" in (tmp_path / "i.html").read_text()


def test_report_out_option(runner, sweep_results, tmp_path):
    out = tmp_path / "deep" / "sweep.html"
    out.parent.mkdir()
    done = runner.invoke(app, ["report", str(sweep_results), "--out", str(out)])
    assert done.exit_code == 0, done.output
    assert out.read_text().startswith("<!DOCTYPE html>")


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda d: d / "missing.parquet", "no such file or folder"),
        (lambda d: _write(d / "other.yaml", "axis: {M: 1.0}\n"),
         "not a servogantry identify parameter file"),
        (lambda d: _write(d / "notes.txt", "hello\n"), "not a run folder"),
        (lambda d: _write(d / "x.parquet", "not parquet"), "not a readable Parquet file"),
    ],
)  # fmt: skip
def test_report_refuses_other_files(runner, tmp_path, make, expected):
    done = runner.invoke(app, ["report", str(make(tmp_path))])
    assert done.exit_code == 2, done.output
    assert expected in flat(done.output)


def _write(path, text):
    path.write_text(text)
    return path
