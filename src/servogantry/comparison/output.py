"""Write a comparison: ``metrics.json``, traces, figures and ``report.html``.

A run folder holds a marker file (:data:`MARKER`): ``servogantry run`` replaces
a folder whole only when the marker says servogantry wrote it, and refuses any
other non-empty folder (:class:`OutputFolderError`), never deleting it. The new
run is written into a staging folder beside the target and swapped in at the
end, so a folder never mixes two runs' files.
"""

from __future__ import annotations

import datetime
import functools
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from servogantry.about import package_version
from servogantry.comparison.run import Comparison

#: Marker file of a folder written by servogantry.
MARKER = ".servogantry-run"
#: ``--traces`` choices: every sample, one sample in :data:`DECIMATE`, none.
TRACE_MODES = ("full", "decimated", "none")
#: Trace file formats; Parquet is the default, CSV and MATLAB on request.
TRACE_FORMATS = ("parquet", "csv", "mat")
#: Decimation factor of ``--traces decimated`` (10 kHz -> 1 kHz).
DECIMATE = 10


class OutputFolderError(Exception):
    """The output folder exists, is not empty and was not written by servogantry."""


def check_output_folder(path: Path) -> None:
    """Raise :class:`OutputFolderError` unless ``path`` is absent, empty, or a folder that
    servogantry wrote (it holds :data:`MARKER`)."""
    path = Path(path)
    if not path.exists():
        return
    if not path.is_dir():
        raise OutputFolderError(f"{path} exists and is not a folder: choose another --out")
    if (path / MARKER).is_file() or not any(path.iterdir()):
        return
    raise OutputFolderError(
        f"{path} is not empty and was not written by servogantry (no {MARKER} file in it): "
        "refusing to write there and leaving it untouched; choose another --out or empty it"
    )


def staging_folder(target: Path) -> Path:
    """A fresh, empty folder beside ``target`` to write a run into."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=target.parent))


def commit_folder(staging: Path, target: Path, command: list[str] | None = None) -> Path:
    """Mark ``staging`` as servogantry's and put it in place of ``target`` (which
    :func:`check_output_folder` accepts); the old run is removed whole."""
    staging, target = Path(staging), Path(target)
    check_output_folder(target)
    marker = {
        "written_by": "servogantry",
        "servogantry_version": package_version(),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": list(sys.argv if command is None else command),
    }
    (staging / MARKER).write_text(json.dumps(marker, indent=1) + "\n")
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        target.rename(old)
    staging.rename(target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return target


def _finite(obj):
    """``obj`` with NaN and inf floats replaced by ``None`` (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def write_metrics(
    comparison: Comparison,
    path: Path,
    command: list[str] | None = None,
    figures: list[Path] | None = None,
) -> Path:
    """``metrics.json`` (layout: ``metrics.schema.json``; NaN written as null); ``figures``:
    the figure files of the run, listed under ``figures`` for the report."""
    doc = comparison.to_json(command)
    doc["figures"] = [p.name for p in figures or []]
    path.write_text(json.dumps(_finite(doc), indent=2) + "\n")
    return path


def write_traces(
    comparison: Comparison, folder: Path, traces: str = "full", formats=("parquet",)
) -> list[Path]:
    """One file per controller (and axis) and format in ``folder``."""
    if traces not in TRACE_MODES:
        raise ValueError(f"traces = {traces!r}: must be one of {TRACE_MODES}")
    unknown = set(formats) - set(TRACE_FORMATS)
    if unknown:
        raise ValueError(f"trace formats {sorted(unknown)}: must be among {TRACE_FORMATS}")
    if traces == "none":
        return []
    every = DECIMATE if traces == "decimated" else 1
    folder.mkdir(exist_ok=True)
    written = []
    for name, result in comparison.results.items():
        axes = {"x": result.x, "y": result.y} if comparison.is_gantry else {"": result}
        for axis, run in axes.items():
            stem = f"{name}_{axis}" if axis else name
            for fmt in formats:
                writer = {"parquet": run.to_parquet, "csv": run.to_csv, "mat": run.to_mat}[fmt]
                written.append(writer(folder / f"{stem}.{fmt}", every=every))
                if fmt == "csv":
                    written.append(folder / f"{stem}.json")
    return written


def write_comparison(
    comparison: Comparison,
    out_dir: Path,
    figures: bool = True,
    traces: str = "full",
    formats: tuple[str, ...] = ("parquet",),
    report: bool = True,
    command: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write ``metrics.json``, traces (``traces/``: Parquet unless ``formats`` says more;
    ``traces`` = ``"full"``, ``"decimated"`` or ``"none"``), PNG figures and
    ``report.html`` into ``out_dir``; returns the paths written.

    The traces are written in a background thread while the figures are drawn, half of
    them in a second process (:func:`~servogantry.comparison.plotting.draw_in_two`).
    ``progress(message)`` is called before each stage.
    """
    say = progress or (lambda _message: None)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pngs: list[Path] = []
    if figures:  # forked first: a second process draws half the figures
        from servogantry.comparison.figures import write_figures  # matplotlib: on first use
        from servogantry.comparison.plotting import draw_in_two

        say("drawing figures")
        drawing = draw_in_two(functools.partial(write_figures, comparison, out_dir), out_dir)
    with ThreadPoolExecutor(max_workers=1) as pool:
        if traces != "none":
            say(f"writing traces ({traces}, {', '.join(formats)})")
        pending = pool.submit(write_traces, comparison, out_dir / "traces", traces, formats)
        if figures:
            pngs += drawing()
        written = [write_metrics(comparison, out_dir / "metrics.json", command, pngs), *pngs]
        written += pending.result()
    if report:
        from servogantry.comparison.report import write_run_report

        say("writing report.html")
        written.append(write_run_report(out_dir))
    return written
