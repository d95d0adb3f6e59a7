"""Build the HTML report of each kind of output: run folder, sweep result, identification."""

from __future__ import annotations

import json
import re
import shlex
import tempfile
from pathlib import Path

import numpy as np

from servogantry.comparison.report.html import (
    esc,
    figure,
    number,
    page,
    status_cell,
    table,
    text_cell,
)
from servogantry.comparison.report.inputs import ReportSourceError, read_metrics
from servogantry.models.base import ParameterError
from servogantry.models.files import load_yaml_text, read_text_file
from servogantry.simulation.metrics import METRIC_DESCRIPTIONS, METRIC_NAMES
from servogantry.simulation.motion_metrics import MOTION_METRIC_DESCRIPTIONS, MOTION_METRIC_NAMES

#: Display scale and unit of each metric (metrics.json stays SI).
DISPLAY = {"m": (1e6, "µm"), "V": (1.0, "V"), "V/s": (1.0, "V/s"), "s": (1e3, "ms"),
           "%": (1.0, "%")}  # fmt: skip


def _save(out: Path | None, default: Path, html_text: str) -> Path:
    """Write a report's page to ``out`` (default ``default``); its path."""
    out = Path(out) if out is not None else default
    out.write_text(html_text, encoding="utf-8")
    return out


def _command_line(argv: list[str]) -> str:
    if not argv:
        return "servogantry run"
    words = (
        ["servogantry", *argv[1:]]
        if Path(argv[0]).name.startswith(("servogantry", "-"))
        else list(argv)
    )
    return shlex.join(words)


def _metrics_table(doc: dict, keys=METRIC_NAMES, descriptions=METRIC_DESCRIPTIONS,
                   name: str = "metrics") -> str:  # fmt: skip
    """One row per run, one column per metric of ``keys`` present in ``doc["units"]``."""
    units = doc["units"]
    keys = [k for k in keys if k in units]
    if not keys:
        return ""
    headers = ["controller", "axis", "status"]
    for key in keys:
        scale, unit = DISPLAY.get(units[key], (1.0, units[key]))
        headers.append(f"{key} [{unit}]")
    rows = []
    for run in doc["runs"]:
        cells = [text_cell(run["controller"]), text_cell(run["axis"]), status_cell(run["status"])]
        for key in keys:
            scale, _ = DISPLAY.get(units[key], (1.0, units[key]))
            cells.append(number(run["metrics"].get(key), scale))
        rows.append(cells)
    legend = "".join(
        f"<li><code>{esc(k)}</code> [{esc(units[k])}]: {esc(descriptions[k])}</li>" for k in keys
    )
    return table(headers, rows, name) + f"<ul class='meta'>{legend}</ul>"


def _moves_table(doc: dict) -> str:
    """Each move of each run: targets, settling band, settling time and overshoot."""
    rows = []
    for run in doc["runs"]:
        for i, m in enumerate(run.get("moves", [])):
            rows.append([
                text_cell(run["controller"]), text_cell(run["axis"]), text_cell(str(i + 1)),
                number(m["end"], 1.0), number(m["from"], 1e3), number(m["to"], 1e3),
                number(m["band"], 1e6), number(m["settling_time"], 1e3),
                number(m["overshoot"], 1e6), number(m["overshoot_percent"], 1.0),
            ])  # fmt: skip
    if not rows:
        return ""
    headers = ["controller", "axis", "move", "end [s]", "from [mm]", "to [mm]", "band [µm]",
               "settling time [ms]", "overshoot [µm]", "overshoot [%]"]  # fmt: skip
    return table(headers, rows, "moves") + (
        "<p class='meta'>settling time: from the end of the reference's move until |x1 - to| "
        "stays within the band (n/a: not settled before the next move); overshoot: the "
        "largest excursion past the target.</p>"
    )


def _contour_table(doc: dict) -> str:
    keys = ("contour_rms", "contour_max", "reversal_peak")
    rows = [
        [
            text_cell(c["controller"]),
            status_cell(c["status"]),
            *(number(c["metrics"].get(k), 1e6) for k in keys),
        ]
        for c in doc["contour"]
    ]
    return table(["controller", "status", *(f"{k} [µm]" for k in keys)], rows, "contour")


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= _flatten(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def _gains_table(doc: dict) -> str:
    parts = []
    for run in doc["runs"]:
        if run["axis"] == "y":
            continue
        flat = _flatten(run["controller_parameters"])
        rows = [[text_cell(k), text_cell(json.dumps(v))] for k, v in flat.items()]
        parts.append(
            f"<h3>{esc(run['controller'])}</h3>"
            + table(["parameter", "value"], rows, f"gains-{run['controller']}")
        )
    return "".join(parts)


def write_run_report(folder: Path, out: Path | None = None) -> Path:
    """``report.html`` of a ``servogantry run`` folder (its ``metrics.json`` and figures)."""
    folder = Path(folder)
    path = folder / "metrics.json"
    if not path.is_file():
        raise ReportSourceError(f"{folder}: no metrics.json, not a servogantry run folder")
    doc = read_metrics(path)
    first = doc["runs"][0]
    sc = doc["scenario"]
    timing = (
        f"Ts = {first['Ts'] * 1e6:g} µs, duration {first['duration']:g} s, steady window "
        f"{first['steady_window'][0]:g} to {first['steady_window'][1]:g} s"
    )
    sections = [
        (
            "Metrics",
            f"<p class='meta'>{esc(timing)}; gains: {esc(doc['gains_source'])}"
            "</p>" + _metrics_table(doc),
        )
    ]
    motion = _metrics_table(doc, MOTION_METRIC_NAMES, MOTION_METRIC_DESCRIPTIONS, "motion")
    if motion:
        sections.append(("Motion", motion + _moves_table(doc)))
    if "contour" in doc:
        sections.append(("Contour", _contour_table(doc)))
    figures = doc.get("figures")
    if figures is None:
        figures = sorted(p.name for p in folder.glob("*.png"))
    if figures:
        sections.append(("Figures", "".join(figure(folder / f) for f in figures)))
    traces = (
        sorted(p.name for p in (folder / "traces").glob("*"))
        if (folder / "traces").is_dir()
        else []
    )
    sections.append(("Gains and controller parameters", _gains_table(doc)))
    sections.append(
        (
            "Scenario",
            f"<p class='meta'>{esc(sc['name'])}, SHA-256 "
            f"<code>{esc(sc['sha256'])}</code></p><pre>{esc(sc['definition'])}</pre>",
        )
    )
    sections.append(
        ("Files", "<p class='meta'>" + esc(", ".join(["metrics.json", *traces])) + "</p>")
    )
    return _save(
        out,
        folder / "report.html",
        page(
            f"servogantry run: {sc['name']} ({doc['protocol']} protocol)",
            f"servogantry {doc['servogantry_version']}, written {doc['created']}",
            sections,
            doc.get("warnings", []),
            _command_line(doc.get("command", [])),
            verdict=(doc.get("verdict") or {}).get("text", ""),
        ),
    )


#: Columns of a sweep's tables that hold a tracking error [m], shown in µm.
_ERROR_COLUMN = re.compile(r"^(rms_error|max_error|mean_abs_error|rms_error_steady)(_|$)")


def _frame_table(frame, name: str, index: bool = False) -> str:
    """A table of ``frame``: errors shown in µm (SI in each cell's ``data-value``), whole
    numbers as such."""
    frame = frame.reset_index() if index else frame
    scale = {c: 1e6 if _ERROR_COLUMN.match(str(c)) else 1.0 for c in frame.columns}
    rows = []
    for record in frame.itertuples(index=False):
        cells = []
        for column, v in zip(frame.columns, record, strict=True):
            if isinstance(v, bool | np.bool_) or not isinstance(v, float | int | np.number):
                cells.append(text_cell(v))
            elif isinstance(v, int | np.integer):
                cells.append(number(float(v), 1.0, ".0f"))
            else:
                cells.append(number(float(v), scale[column]))
        rows.append(cells)
    headers = [f"{c} [µm]" if scale[c] != 1.0 else str(c) for c in frame.columns]
    return table(headers, rows, name)


def write_sweep_report(results: Path, out: Path | None = None) -> Path:
    """``<stem>-report.html`` of a ``servogantry sweep`` result (Parquet)."""
    from servogantry.sweeps.report import ReportError, build_report
    from servogantry.sweeps.report import write_report as write_sweep_files

    results = Path(results)
    try:
        report = build_report(results)
    except ReportError as err:
        raise ReportSourceError(str(err)) from None
    with tempfile.TemporaryDirectory() as tmp:
        written = write_sweep_files(report, Path(tmp), figures=True)
        figs = "".join(figure(p) for p in written if p.suffix == ".png")
    sections = [
        ("Per controller (statistics over the OK runs)", _frame_table(report.summary, "summary")),
        ("Worst runs", _frame_table(report.worst, "worst")),
        ("Runs not OK (stopped, saturated or unstable)", _frame_table(report.failed, "failed")),
        ("Sensitivity", _frame_table(report.sensitivity, "sensitivity", index=True)),
    ]
    if figs:
        sections.insert(1, ("Figures", figs))
    frame = report.frame
    n_ok = int((frame["status"] == "OK").sum())
    warnings = (
        []
        if n_ok == len(frame)
        else [f"{len(frame) - n_ok} runs not OK (stopped, saturated or unstable)"]
    )
    return _save(
        out,
        results.with_name(f"{results.stem}-report.html"),
        page(
            f"servogantry sweep: {results.name}",
            f"{len(frame)} runs, {n_ok} OK",
            sections,
            warnings,
            f"servogantry report {shlex.quote(str(results))}",
        ),
    )


def _is_number(value) -> bool:
    return isinstance(value, float | int) and not isinstance(value, bool)


def _fit_summary(kind: str, fit: dict) -> str:
    """The estimates of one fit with their 95 % intervals, as ``servogantry identify``
    prints them, and how well the model fits."""
    rows = []
    for name, e in (fit.get("estimates") or {}).items():
        if not isinstance(e, dict):
            continue
        status = ("nuisance" if e.get("nuisance") else
                  "identified" if e.get("identified") else "NOT IDENTIFIED")  # fmt: skip
        rows.append([text_cell(name), number(e.get("value"), fmt=".6g"),
                     number(e.get("low"), fmt=".6g"), number(e.get("high"), fmt=".6g"),
                     text_cell(e.get("unit", "")), text_cell(status),
                     text_cell(e.get("note", ""))])  # fmt: skip
    meta = []
    if _is_number(fit.get("residual_rms")):
        meta.append(f"residual RMS {fit['residual_rms']:.4g} {fit.get('residual_unit', '')}")
    if "n_used" in fit:
        meta.append(f"{fit['n_used']} samples used")
    if "converged" in fit:
        meta.append("converged" if fit["converged"] else "did not converge")
    if fit.get("assumed"):
        meta.append(f"assumed known: {', '.join(map(str, fit['assumed']))}")
    headers = ["parameter", "estimate", "95 % low", "95 % high", "unit", "status", "note"]
    return (f"<p class='meta'>{esc('; '.join(meta))}</p>"
            + table(headers, rows, f"estimates-{kind}"))  # fmt: skip


def write_identification_report(params: Path, out: Path | None = None) -> Path:
    """``<stem>-report.html`` of ``servogantry identify``'s parameter file and figures."""
    params = Path(params)
    try:  # the safe reader: size, UTF-8, alias expansion, depth, keys (models.files)
        text = read_text_file(params, "parameter file")
        doc = load_yaml_text(text, f"parameter file {str(params)!r}")
    except ParameterError as err:
        raise ReportSourceError(str(err)) from None
    if not isinstance(doc, dict) or "servogantry parameter file" not in text.splitlines()[0]:
        raise ReportSourceError(f"{params}: not a servogantry identify parameter file")
    model = {k: v for k, v in doc.items() if k != "identification"}
    rows = [
        [text_cell(k), number(v, fmt=".6g") if _is_number(v) else text_cell(json.dumps(v))]
        for k, v in _flatten(model).items()
    ]
    sections = [("Parameters", table(["parameter", "value"], rows, "parameters"))]
    fits = doc.get("identification") if isinstance(doc.get("identification"), dict) else {}
    warnings = []
    shown = set()
    for kind, fit in fits.items():
        if not isinstance(fit, dict):
            continue
        warnings += [f"{kind} fit: {w}" if not str(w).startswith(kind) else str(w)
                     for w in fit.get("warnings") or []]  # fmt: skip
        if fit.get("not_identified"):
            warnings.append(f"{kind} fit: not identified: {', '.join(fit['not_identified'])}")
        png = params.with_name(f"{params.stem}-{kind}.png")
        shown.add(png.name)
        body = _fit_summary(kind, fit) + (figure(png) if png.is_file() else "")
        sections.append((f"{kind} fit ({fit.get('data', 'data')})", body))
    others = [p for p in sorted(params.parent.glob(f"{params.stem}-*.png")) if p.name not in shown]
    if others:
        sections.append(("Figures", "".join(figure(p) for p in others)))
    sections.append(("Parameter file", f"<pre>{esc(text)}</pre>"))
    warnings += (
        [str(w) for w in doc.get("warnings", [])] if isinstance(doc.get("warnings"), list) else []
    )
    return _save(
        out,
        params.with_name(f"{params.stem}-report.html"),
        page(
            f"servogantry identify: {params.name}",
            "identified parameters",
            sections,
            warnings,
            f"servogantry report {shlex.quote(str(params))}",
        ),
    )


def write_frontier_report(folder: Path, out: Path | None = None) -> Path:
    """``report.html`` of a ``servogantry frontier`` folder (frontier.csv, .json, .png)."""
    import pandas as pd

    folder = Path(folder)
    try:
        frame = pd.read_csv(folder / "frontier.csv", keep_default_na=False, na_values=["nan"])
        meta = json.loads(read_text_file(folder / "frontier.json", "frontier.json"))
    except (OSError, ValueError, ParameterError) as err:
        raise ReportSourceError(f"{folder}: not a readable frontier folder ({err})") from None
    verdicts = "".join(f"<li>{esc(v)}</li>" for v in meta.get("verdicts", []))
    sections = [
        ("Verdicts", f"<ul>{verdicts}</ul>"),
        ("Figure", figure(folder / "frontier.png")),
        ("Runs (errors in µm; SI in each cell's data-value)", _frame_table(frame, "frontier")),
    ]
    failed = frame[frame["status"] != "OK"]
    warnings = [f"{r.controller} at {r.bandwidth_hz:g} Hz: {r.status}"
                + (f" ({r.reason})" if getattr(r, "reason", "") else "")
                for r in failed.itertuples()]  # fmt: skip
    scenario = meta.get("scenario", {})
    return _save(
        out,
        folder / "report.html",
        page(
            f"servogantry frontier: {scenario.get('name', folder.name)}",
            f"{len(frame)} runs: {', '.join(meta.get('controllers', []))} at "
            f"{', '.join(f'{b:g}' for b in meta.get('bandwidths_hz', []))} Hz; servogantry "
            f"{meta.get('servogantry_version', '?')}",
            sections,
            warnings,
            _command_line(meta.get("command") or ["servogantry", "frontier", str(folder)]),
        ),
    )


def write_report(source: Path, out: Path | None = None) -> Path:
    """The report of whatever ``source`` is: a run folder (``metrics.json``), a frontier
    folder (``frontier.csv``), a sweep result (``.parquet``, or a folder holding one) or an
    identification parameter file (``.yaml``, or a folder holding one)."""
    source = Path(source)
    if not source.exists():
        raise ReportSourceError(f"{source}: no such file or folder")
    if source.is_dir():
        if (source / "metrics.json").is_file():
            return write_run_report(source, out)
        if (source / "frontier.csv").is_file():
            return write_frontier_report(source, out)
        found = sorted(source.glob("*.parquet")) or sorted(source.glob("*.yaml"))
        if len(found) != 1:
            raise ReportSourceError(
                f"{source}: no metrics.json, and not exactly one .parquet or .yaml in it"
            )
        source = found[0]
    if source.suffix.lower() in {".parquet", ".pq"}:
        return write_sweep_report(source, out)
    if source.suffix.lower() in {".yaml", ".yml"}:
        return write_identification_report(source, out)
    if source.name == "metrics.json":
        return write_run_report(source.parent, out)
    raise ReportSourceError(f"{source}: not a run folder, a sweep result or a parameter file")
