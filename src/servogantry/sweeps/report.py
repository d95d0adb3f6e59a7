"""Summary of a sweep's results: statistics per controller, worst runs, sensitivity, figures.

Statistics are over the runs whose status is ``OK``; runs stopped as diverged, and
runs that finished but are ``SATURATED`` or ``UNSTABLE``
(:mod:`servogantry.simulation.assessment`), are counted and listed apart with their
reason (a stopped run's metrics cover only what ran).
The most influential swept parameter is the one with the largest absolute
Spearman rank correlation with ``rms_error`` over the ok runs, averaged over
the controllers (each controller's correlation over the runs where the
parameter applies). Files are in SI units (m); the printed tables and figures in µm.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from rich import box
from rich.markup import escape
from rich.table import Table

from servogantry.formatting import engineering
from servogantry.simulation.style import (
    UM,
    marker_style,
    new_figure,
    plain_log_axis,
    save_png,
    styled,
)
from servogantry.sweeps.store import METADATA_KEY

#: Columns of every results file besides the swept parameters and traces.
BASE_COLUMNS = ("run_id", "scenario", "controller", "sample", "rms_error", "max_error",
                "mean_abs_error", "rms_error_steady", "rms_u", "u_total_variation_per_s",
                "status", "reason", "samples", "rhs_evaluations")  # fmt: skip
STATISTICS = ("rms_error", "max_error")


class ReportError(ValueError):
    """The file is not a readable sweep results file."""


@dataclass
class SweepReport:
    """Everything ``sweep-report`` prints and writes.

    Attributes
    ----------
    source : Path
        The results file.
    frame : DataFrame
        Its rows (no trace columns).
    parameters : list of str
        The swept parameter columns.
    summary : DataFrame
        Per (scenario, controller): runs, ok, and median / p95 / worst of
        ``rms_error`` and ``max_error`` over the ok runs [m].
    worst : DataFrame
        The ok runs of largest ``rms_error`` with their swept parameters.
    failed : DataFrame
        Runs not OK: stopped, saturated or unstable (status, reason, parameters).
    sensitivity : DataFrame
        Spearman rho of each numeric parameter (seeds excepted) with
        ``rms_error`` per controller, and ``mean_abs_rho`` over controllers.
    influential : str or None
        Parameter of largest ``mean_abs_rho`` (None when nothing varies).
    """

    source: Path
    frame: pd.DataFrame
    parameters: list[str]
    summary: pd.DataFrame
    worst: pd.DataFrame
    failed: pd.DataFrame
    sensitivity: pd.DataFrame
    influential: str | None

    @property
    def groups(self) -> list[str]:
        """Grouping columns: controller, plus scenario when there are several."""
        many = self.frame["scenario"].nunique() > 1
        return ["scenario", "controller"] if many else ["controller"]

    def rich_tables(self) -> list[Table]:
        """Per-controller statistics (µm), worst runs, failed runs, sensitivity."""
        tables = []
        for metric, label in zip(STATISTICS, ("RMS error", "max |e|"), strict=True):
            stats = Table(title=f"{self.source.name}: {len(self.frame)} runs, {label} over the "
                          "OK runs", box=box.SIMPLE_HEAD)  # fmt: skip
            for col in self.groups:
                stats.add_column(col, no_wrap=True)
            for col in ("runs", "OK", "median", "p95", "worst"):
                stats.add_column(col, justify="right", no_wrap=True)
            for _, row in self.summary.iterrows():
                values = [
                    engineering(row[f"{metric}_{s}"], "m") for s in ("median", "p95", "worst")
                ]
                stats.add_row(*(str(row[g]) for g in self.groups), str(row["runs"]),
                              str(row["OK"]), *values)  # fmt: skip
            tables.append(stats)
        if len(self.worst):
            worst = Table(title=f"worst {len(self.worst)} runs by RMS error")
            for col in ("run_id", *self.groups, "RMS e", "max |e|", "parameters"):
                right = col in ("run_id", "RMS e", "max |e|")
                worst.add_column(escape(col), justify="right" if right else "left")
            for _, row in self.worst.iterrows():
                worst.add_row(str(row["run_id"]), *(str(row[g]) for g in self.groups),
                              engineering(row["rms_error"], "m"),
                              engineering(row["max_error"], "m"),
                              _params_text(row, self.parameters))  # fmt: skip
            tables.append(worst)
        if len(self.failed):
            failed = Table(title=f"{len(self.failed)} runs not OK")
            for col in ("run_id", *self.groups, "status", "reason", "parameters"):
                failed.add_column(col)
            for _, row in self.failed.head(50).iterrows():
                failed.add_row(str(row["run_id"]), *(str(row[g]) for g in self.groups),
                               row["status"], row["reason"],
                               _params_text(row, self.parameters))  # fmt: skip
            tables.append(failed)
        if len(self.sensitivity):
            sens = Table(title="influence on RMS error: Spearman rank correlation (ok runs)")
            sens.add_column("parameter")
            for col in self.sensitivity.columns:
                sens.add_column(col, justify="right")
            for name, row in self.sensitivity.iterrows():
                mark = " *" if name == self.influential else ""
                sens.add_row(f"{name}{mark}", *(_rho(v) for v in row))
            tables.append(sens)
        return tables


def _rho(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{value:+.3f}"


def _params_text(row: pd.Series, parameters: list[str]) -> str:
    return ", ".join(f"{p} = {row[p]:.6g}" if isinstance(row[p], float) else f"{p} = {row[p]}"
                     for p in parameters if not pd.isna(row[p]))  # fmt: skip


def _read(path: Path) -> tuple[pd.DataFrame, list[str]]:
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowInvalid) as err:
        raise ReportError(f"{str(path)!r}: not a readable Parquet file ({err})") from None
    names = [n for n in schema.names if not n.startswith("trace.")]
    missing = [c for c in BASE_COLUMNS if c not in names]
    if missing:
        raise ReportError(
            f"{str(path)!r}: not a sweep results file (no column {missing[0]!r}); "
            "write one with servogantry sweep"
        )
    raw = (schema.metadata or {}).get(METADATA_KEY)
    record = json.loads(raw) if raw else {}
    parameters = record.get("columns") or [n for n in names if n not in BASE_COLUMNS]
    frame = pq.read_table(path, columns=names).to_pandas()
    # one spelling of statuses: the Status name (files of older versions wrote "ok")
    frame["status"] = frame["status"].astype(str).str.upper()
    if frame.empty:
        raise ReportError(f"{str(path)!r}: no rows")
    return frame, [p for p in parameters if p in frame.columns]


def _summary(frame: pd.DataFrame, groups: list[str]) -> pd.DataFrame:
    rows = []
    for key, group in frame.groupby(groups, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        ok = group[group["status"] == "OK"]
        row = dict(zip(groups, key, strict=True))
        row |= {"runs": len(group), "OK": len(ok)}
        for metric in STATISTICS:
            values = ok[metric].to_numpy()
            have = values.size > 0
            row[f"{metric}_median"] = float(np.median(values)) if have else np.nan
            row[f"{metric}_p95"] = float(np.percentile(values, 95)) if have else np.nan
            row[f"{metric}_worst"] = float(values.max()) if have else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _numeric(series: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


def _sensitivity(ok: pd.DataFrame, parameters: list[str]) -> pd.DataFrame:
    """Spearman rho with rms_error per controller; ``mean_abs_rho`` over controllers."""
    controllers = list(dict.fromkeys(ok["controller"]))
    table = {}
    for p in parameters:
        if not _numeric(ok[p]) or p.rsplit(".", 1)[-1] == "seed":
            continue  # a random-number seed is a label, not an ordered quantity
        rhos = {}
        for c in controllers:
            sub = ok.loc[(ok["controller"] == c) & ok[p].notna(), [p, "rms_error"]]
            if len(sub) < 3 or sub[p].nunique() < 2 or sub["rms_error"].nunique() < 2:
                rhos[c] = np.nan
                continue
            rhos[c] = float(sub[p].rank().corr(sub["rms_error"].rank()))
        values = [abs(v) for v in rhos.values() if np.isfinite(v)]
        if values:
            table[p] = {**rhos, "mean_abs_rho": float(np.mean(values))}
    if not table:
        return pd.DataFrame(columns=[*controllers, "mean_abs_rho"])
    out = pd.DataFrame.from_dict(table, orient="index")
    out.index.name = "parameter"
    return out.sort_values("mean_abs_rho", ascending=False)


def build_report(path: str | Path, worst: int = 10) -> SweepReport:
    """Read a results file of ``servogantry sweep`` and summarise it.

    Parameters
    ----------
    path : str or Path
        The results file (Parquet).
    worst : int
        Number of worst ok runs to list; >= 1.

    Returns
    -------
    SweepReport
    """
    path = Path(path)
    frame, parameters = _read(path)
    many = frame["scenario"].nunique() > 1
    groups = ["scenario", "controller"] if many else ["controller"]
    ok = frame[frame["status"] == "OK"]
    keep = ["run_id", "scenario", "controller", *parameters, "rms_error", "max_error"]
    worst_rows = ok.sort_values("rms_error", ascending=False).head(worst)[keep]
    failed = frame[frame["status"] != "OK"][
        ["run_id", "scenario", "controller", "status", "reason", "samples", *parameters]
    ]
    sensitivity = _sensitivity(ok, parameters)
    influential = sensitivity.index[0] if len(sensitivity) else None
    return SweepReport(
        source=path,
        frame=frame,
        parameters=parameters,
        summary=_summary(frame, groups),
        worst=worst_rows.reset_index(drop=True),
        failed=failed.reset_index(drop=True),
        sensitivity=sensitivity,
        influential=influential,
    )


def _log_scale(values: np.ndarray) -> bool:
    values = values[np.isfinite(values)]
    return values.size > 1 and values.min() > 0 and values.max() / values.min() > 10


def parameter_unit(path: str, scenarios=()) -> str:
    """The unit of a swept parameter (``friction.Fs`` -> ``N``), from its field's description
    in the models: in the first of ``scenarios`` (built-in names) that has the field, else
    in the default scenario; ``-`` when the field names none (a pure number)."""
    from pydantic import BaseModel

    from servogantry.controllers import CONTROLLERS
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario

    parts = path.split(".")
    if parts[0] == "gains" and len(parts) >= 3 and parts[1] in CONTROLLERS:
        roots, parts = [CONTROLLERS[parts[1]]()], parts[2:]
    else:
        roots = [BUILTIN_SCENARIOS[n] for n in scenarios if n in BUILTIN_SCENARIOS] + [Scenario()]
    for obj in roots:
        for name in parts[:-1]:
            value = getattr(obj, name, None)
            if value is None and name.startswith("nominal_"):
                value = getattr(obj, name.removeprefix("nominal_"), None)
            obj = value
        field = type(obj).model_fields.get(parts[-1]) if isinstance(obj, BaseModel) else None
        if field is not None:
            found = re.search(r"\[([^\]]+)\]", field.description or "")
            return found.group(1) if found else "-"
    return "-"


def distribution_figure(report: SweepReport, path: Path) -> Path:
    """Box plot of the RMS error per controller (ok runs) [µm], with every run as a point
    in the controller's colour and marker."""
    return _distribution(report, Path(path))


@styled
def _distribution(report: SweepReport, path: Path) -> Path:
    ok = report.frame[report.frame["status"] == "OK"]
    groups = report.groups
    labels, data, names = [], [], []
    for key, group in ok.groupby(groups, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        labels.append("\n".join(str(k) for k in reversed(key)))
        data.append(group["rms_error"].to_numpy() * UM)
        names.append(str(key[-1]))
    fig = new_figure(max(5.0, 1.4 * len(labels) + 2), 4.2)
    ax = fig.subplots()
    ax.boxplot(data, showfliers=False, widths=0.5, medianprops={"color": "0.2"})
    ax.set_xticks(range(1, len(labels) + 1), labels)
    rng = np.random.default_rng(0)  # fixed jitter: the same figure every time
    for i, (values, name) in enumerate(zip(data, names, strict=True), start=1):
        ax.plot(i + rng.uniform(-0.15, 0.15, values.size), values, ms=4, alpha=0.6,
                **marker_style(name))  # fmt: skip
    if data and _log_scale(np.concatenate(data)):
        ax.set_yscale("log")
        plain_log_axis(ax.yaxis)
    ax.set_xlabel("controller" if groups == ["controller"] else "scenario / controller")
    ax.set_ylabel("RMS error [µm]")
    ax.set_title(f"RMS error per controller ({len(ok)} OK runs of {len(report.frame)})")
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return save_png(fig, path)


def influence_figure(report: SweepReport, path: Path) -> Path:
    """RMS error [µm] against the most influential swept parameter (in its unit), a colour
    and marker per controller."""
    return _influence(report, Path(path))


@styled
def _influence(report: SweepReport, path: Path) -> Path:
    p = report.influential
    ok = report.frame[(report.frame["status"] == "OK") & report.frame[p].notna()]
    fig = new_figure(6.4, 4.4)
    ax = fig.subplots()
    for controller, group in ok.groupby("controller", sort=False):
        ax.plot(group[p], group["rms_error"] * UM, ms=4, alpha=0.7, label=controller,
                **marker_style(controller))  # fmt: skip
    if _log_scale(ok[p].to_numpy(dtype=float)):
        ax.set_xscale("log")
        plain_log_axis(ax.xaxis)
    if _log_scale(ok["rms_error"].to_numpy()):
        ax.set_yscale("log")
        plain_log_axis(ax.yaxis)
    rho = report.sensitivity.loc[p, "mean_abs_rho"]
    ax.set_xlabel(f"{p} [{parameter_unit(p, ok['scenario'].unique())}]")
    ax.set_ylabel("RMS error [µm]")
    ax.set_title(f"RMS error against {p}\n(most influential swept parameter: "
                 f"mean |Spearman rho| = {rho:.2f})")  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path)


def _markdown(frame: pd.DataFrame, index: bool = False) -> str:
    if index:
        frame = frame.reset_index()
    if frame.empty:
        return "(none)\n"

    def cell(v) -> str:
        if isinstance(v, float):
            return f"{v:.6g}"
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(map(str, frame.columns)) + " |",
             "|" + "---|" * len(frame.columns)]  # fmt: skip
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(False)]
    return "\n".join(lines) + "\n"


def write_report(report: SweepReport, out_dir: str | Path, figures: bool = True) -> list[Path]:
    """Write ``summary.csv``, ``worst.csv``, ``failed.csv``, ``sensitivity.csv``,
    ``summary.md`` (SI units) and the PNG figures into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, frame, index in (("summary", report.summary, False),
                               ("worst", report.worst, False),
                               ("failed", report.failed, False),
                               ("sensitivity", report.sensitivity, True)):  # fmt: skip
        path = out / f"{name}.csv"
        frame.to_csv(path, index=index)
        written.append(path)
    influential = (
        f"most influential swept parameter: {report.influential} (mean |Spearman rho| = "
        f"{report.sensitivity.loc[report.influential, 'mean_abs_rho']:.3f})"
        if report.influential
        else "no numeric swept parameter varies over the ok runs"
    )
    text = "\n".join([
        f"# Sweep report: {report.source.name}", "",
        f"{len(report.frame)} runs, {int((report.frame['status'] == 'OK').sum())} OK. "
        "Errors in metres (SI); statistics over the ok runs.", "",
        "## Per controller", "", _markdown(report.summary),
        f"## Worst {len(report.worst)} runs by RMS error", "", _markdown(report.worst),
        "## Runs not OK (stopped, saturated or unstable)", "", _markdown(report.failed),
        "## Sensitivity (Spearman rho with rms_error)", "", influential, "",
        _markdown(report.sensitivity, index=True),
    ])  # fmt: skip
    path = out / "summary.md"
    path.write_text(text)
    written.append(path)
    if figures and (report.frame["status"] == "OK").any():
        written.append(distribution_figure(report, out / "rms_error_by_controller.png"))
        if report.influential:
            name = f"rms_error_vs_{report.influential}.png"
            written.append(influence_figure(report, out / name))
    return written
