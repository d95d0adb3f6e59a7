"""``servogantry sweep`` and ``servogantry sweep-report``: parameter sweeps (docs/sweeps.md).

``servogantry sweep SWEEP.yaml --out results.parquet`` expands the sweep
file, runs every run (locally, or on Dask with ``--scheduler``/``--workers``)
with a progress bar and writes one row per run; rerunning the same command
after an interruption (even ``kill -9``) finishes the sweep without redoing
finished runs. ``servogantry sweep-report results.parquet`` prints a table
per controller and writes figures and summaries. Usage and sweep-file errors
exit with code 2 and a message naming the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from servogantry.cli.output import (
    MAX_EVALUATIONS_HELP,
    MAX_MEMORY_HELP,
    check_output_path,
    console,
    limits,
    write_errors,
)
from servogantry.cli.output import fail as _error
from servogantry.errors import ParameterError


def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="sweep file (YAML, docs/sweeps.md)")],
    out: Annotated[
        Path | None, typer.Option(help="results file, .parquet [<sweep file stem>.parquet]")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="run on this Dask scheduler, tcp://HOST:PORT")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(min=1, help="run on a local Dask cluster of N processes")
    ] = None,
    threads: Annotated[
        int | None,
        typer.Option(
            min=1, help="numba threads per process (default: all cores; cores/N with --workers)"
        ),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option(help="discard results of a different sweep at --out")
    ] = False,
    dry_run: Annotated[
        bool, typer.Option(help="check the sweep file and count the runs; run nothing")
    ] = False,
    max_runs: Annotated[
        int | None, typer.Option(min=1, help="runs a sweep may have (default 100000)")
    ] = None,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
    max_evaluations: Annotated[float | None, typer.Option(help=MAX_EVALUATIONS_HELP)] = None,
) -> None:
    """Run (or resume) a parameter sweep; one row per run in a Parquet file."""
    if scheduler is not None and workers is not None:
        _error("--scheduler and --workers: give one of them, not both")
    out = out or Path(f"{sweep_file.stem}.parquet")
    if out.suffix.lower() not in {".parquet", ".pq"}:
        _error(f"--out {str(out)!r}: must end in .parquet")
    if not dry_run:
        check_output_path(out, "file")
    with limits(max_memory, max_evaluations, max_runs):  # expansion's and every run's checks
        _sweep(sweep_file, out, scheduler, workers, threads, overwrite, dry_run)


def _sweep(sweep_file, out, scheduler, workers, threads, overwrite, dry_run) -> None:
    from servogantry.sweeps.runner import ClusterError, run_sweep
    from servogantry.sweeps.spec import load_sweep
    from servogantry.sweeps.store import StoreError

    try:
        spec = load_sweep(sweep_file)
    except ParameterError as err:
        _error(str(err))
    swept = ", ".join(spec.columns) or "none"
    console.print(
        f"sweep {spec.name}: {len(spec)} runs ({', '.join(spec.scenarios)} x "
        f"{', '.join(dict.fromkeys(c for cs in spec.controllers.values() for c in cs))}); "
        f"swept: {swept}",
        highlight=False,
        markup=False,
    )
    if dry_run:
        return
    where = (f"Dask scheduler {scheduler}" if scheduler else
             f"local Dask cluster of {workers} workers" if workers else "this machine")  # fmt: skip
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(f"{spec.name} on {where}", total=len(spec))

        def progress(done: float, total: int) -> None:
            bar.update(task, completed=done, total=total)

        try:
            outcome = run_sweep(
                spec,
                out,
                scheduler=scheduler,
                workers=workers,
                threads=threads,
                overwrite=overwrite,
                progress=progress,
            )
        except (ParameterError, StoreError, ClusterError) as err:
            bar.stop()
            _error(str(err))
        except OSError as err:
            bar.stop()
            _error(f"--out {str(out)!r}: writing {err.filename or out} failed: "
                   f"{err.strerror or err}")  # fmt: skip
        except KeyboardInterrupt:
            bar.stop()
            console.print(
                "interrupted: finished chunks are saved; rerun the same command to resume",
                highlight=False,
            )
            raise typer.Exit(code=130) from None
    if outcome.nothing_to_do:
        console.print(f"nothing to do: all {outcome.total} runs are in {out}", highlight=False)
        return
    counts = ", ".join(f"{n} {status}" for status, n in sorted(outcome.statuses.items()))
    resumed = f" ({outcome.skipped} already done)" if outcome.skipped else ""
    console.print(
        f"{outcome.ran} runs in {outcome.seconds:.1f} s{resumed}; {counts}",
        highlight=False,
        markup=False,
    )
    console.print(f"results written to {outcome.out.resolve()}", highlight=False, markup=False)
    if outcome.statuses and not any(status.lower() == "ok" for status in outcome.statuses):
        console.print(f"[red]error:[/red] every run failed ({escape(counts)})", highlight=False)
        raise typer.Exit(code=1)


def sweep_report(
    results: Annotated[Path, typer.Argument(help="results file of servogantry sweep")],
    out: Annotated[
        Path | None, typer.Option(help="output folder [<results stem>-report next to it]")
    ] = None,
    worst: Annotated[int, typer.Option(min=1, help="worst runs to list")] = 10,
    figures: Annotated[bool, typer.Option(help="write PNG figures")] = True,
) -> None:
    """Summarise a sweep: statistics per controller, worst runs, figures."""
    from servogantry.sweeps.report import ReportError, build_report, write_report

    target = out or results.with_name(f"{results.stem}-report")
    check_output_path(target, "dir")
    try:
        report = build_report(results, worst=worst)
    except ReportError as err:
        _error(str(err))
    for table in report.rich_tables():
        console.print(table)
    with write_errors("--out", target):
        written = write_report(report, target, figures=figures)
    for path in written:
        console.print(f"written {path.resolve()}", highlight=False, markup=False)
