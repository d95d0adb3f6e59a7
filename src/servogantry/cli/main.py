"""``servogantry`` command line: run, report, scenarios, show-scenario, tune, --version."""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
import threading
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import Progress, SpinnerColumn, TimeElapsedColumn
from rich.table import Table

from servogantry.cli.output import (
    MAX_EVALUATIONS_HELP,
    MAX_MEMORY_HELP,
    check_output_path,
    console,
    limits,
    warn,
    write_errors,
)
from servogantry.cli.output import fail as _fail
from servogantry.cli.scenarios import gains_for_run, load_scenario_argument, load_scenario_source
from servogantry.cli.tables import contour_table, metrics_table, verdict_line
from servogantry.controllers.names import CONTROLLER_NAMES
from servogantry.errors import CompilationNotice, ParameterError
from servogantry.simulation.catalogue import BUILTIN_LISTING

app = typer.Typer(
    help="servogantry: precision servo stages with dynamic friction (SI units throughout).",
    no_args_is_help=False,
    add_completion=False,
)


def _kernels_ready(sc) -> bool:
    """Whether the scenario's compiled sample loop needs no compiling."""
    from servogantry.simulation.engine import kernels_cached
    from servogantry.simulation.gantry import gantry_kernels_cached

    if sc.is_gantry:
        return gantry_kernels_cached()
    return kernels_cached(sc.integrator, sc.friction, sc.disturbance)


_SCENARIO_NAMES = ", ".join(BUILTIN_LISTING)
_CONTROLLER_NAMES = ", ".join(CONTROLLER_NAMES)
#: Whether this process has run a simulation yet (the kernels then are compiled or loaded).
_SIMULATED = False


def _preload(module: str, then: str | None = None) -> threading.Thread:
    """Import ``module`` in a background thread and call its function ``then`` (started;
    join it before forking). An import that fails there fails again, with its message,
    where the module is used."""

    def load() -> None:
        with contextlib.suppress(Exception):
            loaded = importlib.import_module(module)
            if then:
                getattr(loaded, then)()

    thread = threading.Thread(target=load, name=f"import {module}", daemon=True)
    thread.start()
    return thread


def _say(message: str) -> None:
    """A progress line, printed also when the output is not a terminal."""
    console.print(escape(message), highlight=False)


@app.command(
    help="Simulate a scenario with each controller; print and save the comparison "
    f"(metrics.json, traces, figures, report.html). Scenarios: {_SCENARIO_NAMES}. "
    f"Controllers: {_CONTROLLER_NAMES}."
)
def run(
    scenario: Annotated[
        str, typer.Argument(help=f"built-in name ({_SCENARIO_NAMES}) or FILE.yaml")
    ] = "sine",
    controllers: Annotated[
        str | None,
        typer.Option(help=f"comma-separated, from {_CONTROLLER_NAMES} (default: the scenario's)"),
    ] = None,
    out: Annotated[Path | None, typer.Option(help="output folder (default: runs/SCENARIO)")] = None,
    protocol: Annotated[
        str | None,
        typer.Option(
            help="bandwidth (equal design bandwidth), activity (tuned), both (default: "
            "bandwidth; activity with --gains)"
        ),
    ] = None,
    gains: Annotated[
        Path | None,
        typer.Option(help="gains file of `servogantry tune --out` (protocol 2's gains)"),
    ] = None,
    force_gains: Annotated[
        bool, typer.Option(help="use --gains even if tuned on another stage (with a warning)")
    ] = False,
    figures: Annotated[bool, typer.Option(help="write PNG figures")] = True,
    traces: Annotated[
        str, typer.Option(help="traces at every sample (full), 1 in 10 (decimated) or none")
    ] = "full",
    csv: Annotated[
        bool, typer.Option(help="also write traces as plain CSV (+ JSON metadata)")
    ] = False,
    mat: Annotated[bool, typer.Option(help="also write traces as MATLAB .mat")] = False,
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...)")
    ] = None,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
    max_evaluations: Annotated[float | None, typer.Option(help=MAX_EVALUATIONS_HELP)] = None,
) -> None:
    global _SIMULATED
    from servogantry.comparison import PROTOCOLS, run_comparison, write_comparison
    from servogantry.comparison.output import (
        TRACE_MODES,
        OutputFolderError,
        check_output_folder,
        commit_folder,
        staging_folder,
    )
    from servogantry.simulation.assessment import EXIT_NOT_OK
    from servogantry.simulation.results import Status

    sc = load_scenario_argument(scenario, params)
    names = sc.controllers if controllers is None else [c.strip() for c in controllers.split(",")]
    if not any(names):
        _fail(f"--controllers: at least one controller is needed, from {_CONTROLLER_NAMES}")
    from servogantry.controllers import controller_class

    for name in names:
        try:
            controller_class(name, "--controllers")
        except ParameterError as err:
            _fail(str(err))
    protocol = protocol or ("activity" if gains is not None else "bandwidth")
    protocols = PROTOCOLS if protocol == "both" else (protocol,)
    if protocol != "both" and protocol not in PROTOCOLS:
        _fail(f"--protocol = {protocol!r}: must be bandwidth, activity or both")
    gains_file = gains_for_run(gains, sc, names, scenario, params, protocol, force_gains)
    if traces not in TRACE_MODES:
        _fail(f"--traces = {traces!r}: must be one of {', '.join(TRACE_MODES)}")
    formats = ("parquet", *(["csv"] if csv else []), *(["mat"] if mat else []))
    out_dir = out or Path("runs") / sc.name
    check_output_path(out_dir, "dir")
    try:
        check_output_folder(out_dir)
    except OutputFolderError as err:
        _fail(str(err))
    staging = None
    diverged: list[str] = []
    not_ok: list[str] = []
    preload = None
    try:
        for proto in protocols:
            if not _SIMULATED and not _kernels_ready(sc):
                _announce_compiling()
                if not sc.is_gantry:  # the plant step and the controllers at once, 2 cores
                    from servogantry.simulation.engine.warmup import compile_in_two

                    compile_in_two(sc.integrator, sc.friction, sc.disturbance,
                                   waiting=lambda: console.status("compiling kernels"))  # fmt: skip
            if figures and preload is None:  # after the fork of compile_in_two, if any:
                # matplotlib loads in a thread while the compiled loops run or compile (both
                # release the GIL: nogil loops, LLVM's passes)
                preload = _preload("servogantry.comparison.figures", then="warm_up")
            _say(f"simulating {sc.name} [{proto}]: {', '.join(names)}")
            with Progress(SpinnerColumn(), *Progress.get_default_columns(), TimeElapsedColumn(),
                          console=console, transient=True) as bar:  # fmt: skip
                task = bar.add_task(f"{sc.name} [{proto}]", total=len(names))
                try:
                    with limits(max_memory, max_evaluations):
                        comparison = run_comparison(
                            sc,
                            names,
                            proto,
                            on_done=lambda *_, t=task: bar.advance(t),
                            gains=gains_file if proto == "activity" else None,
                            force_gains=True,  # checked by gains_for_run (its warning shown)
                        )
                except (KeyError, ParameterError) as err:
                    _fail(str(err).strip('"'))
            _SIMULATED = True
            console.print(metrics_table(comparison))
            if comparison.is_gantry:
                console.print(contour_table(comparison))
            for text in comparison.warnings:
                warn(text)
            console.print(escape(verdict_line(comparison)), highlight=False)
            diverged += [f"{name} [{proto}]: {result.status} ({result.status.message})"
                         for name, result in comparison.results.items()
                         if result.status != Status.OK]  # fmt: skip
            not_ok += [f"{name} [{proto}]: {comparison.status(name).status}"
                       for name in comparison.results
                       if comparison.status(name).status in ("SATURATED", "UNSTABLE")]  # fmt: skip
            if preload is not None:
                preload.join()  # before the figures' second process is forked
            with write_errors("--out", out_dir):
                staging = staging or staging_folder(out_dir)
                target = staging if len(protocols) == 1 else staging / proto
                write_comparison(comparison, target, figures=figures, traces=traces,
                                 formats=formats, progress=_say)  # fmt: skip
        try:
            with write_errors("--out", out_dir):
                commit_folder(staging, out_dir)
        except OutputFolderError as err:
            _fail(str(err))
        staging = None
    finally:
        if staging is not None:
            import shutil

            shutil.rmtree(staging, ignore_errors=True)
    console.print(f"results written to {out_dir.resolve()}", highlight=False, markup=False)
    for line in diverged:
        console.print(f"[red]diverged:[/red] {escape(line)}", highlight=False)
    for line in not_ok:
        console.print(f"[red]not OK:[/red] {escape(line)}", highlight=False)
    if diverged:
        raise typer.Exit(code=1)
    if not_ok:
        raise typer.Exit(code=EXIT_NOT_OK)


@app.command()
def report(
    source: Annotated[
        Path,
        typer.Argument(
            help="a run folder, a sweep result (.parquet) or an identify parameter file"
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(help="HTML file (default: DIR/report.html, or <stem>-report.html beside it)"),
    ] = None,
) -> None:
    """Write one self-contained HTML report (tables, figures, parameters, versions)."""
    from servogantry.comparison.report import ReportSourceError, write_report

    if out is not None:
        check_output_path(out, "file")
    try:
        with write_errors("--out", out or source):
            path = write_report(source, out)
    except ReportSourceError as err:
        _fail(str(err))
    console.print(f"report written to {path.resolve()}", highlight=False, markup=False)


#: Whether this process has said that it compiles (a first run's one line).
_ANNOUNCED = False
_shown_before = warnings.showwarning


def _announce_compiling() -> None:
    global _ANNOUNCED
    if not _ANNOUNCED:
        _ANNOUNCED = True
        _say("compiling kernels, first run only (a few seconds; later runs load them from "
             "the cache)")  # fmt: skip


def _show_warning(message, category, *args, **kwargs) -> None:
    """Warnings as usual; a first compilation's notice as the command line's one line."""
    if issubclass(category, CompilationNotice):
        _announce_compiling()
    else:
        _shown_before(message, category, *args, **kwargs)


def _version(value: bool) -> None:
    if value:
        from servogantry.about import package_version

        typer.echo(f"servogantry {package_version()}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="print the version"),
    ] = False,
) -> None:
    """servogantry: precision servo stages with dynamic friction (SI units throughout)."""
    if warnings.showwarning is not _show_warning:  # once per process
        global _shown_before
        _shown_before = warnings.showwarning
        warnings.showwarning = _show_warning


@app.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    table = Table(title="built-in scenarios")
    table.add_column("name")
    table.add_column(escape("duration [s]"), justify="right")
    table.add_column("description")
    for name, duration, description in BUILTIN_LISTING.values():
        table.add_row(name, f"{duration:g}", description)
    console.print(table)


@app.command("show-scenario")
def show_scenario(name: Annotated[str, typer.Argument(help="built-in scenario name")]) -> None:
    """Print a scenario as YAML, to start a file of your own from."""
    typer.echo(load_scenario_source(name).to_yaml(), nl=False)


def main() -> None:
    """The ``servogantry`` console script: the command, then, once its output is flushed, an
    exit without the interpreter's teardown of every module it loaded (numba's, matplotlib's:
    0.3-0.8 s of a warm run). An error that escapes the command ends the usual way."""
    try:
        app()
        code: int | str | None = 0
    except SystemExit as stop:
        code = stop.code
    if isinstance(code, str):  # SystemExit("message"): printed, exit status 1
        print(code, file=sys.stderr)
        code = 1
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    if "logging" in sys.modules:  # its handlers flushed and closed, as at a normal exit
        sys.modules["logging"].shutdown()
    os._exit(code or 0)


from servogantry.cli.identify import experiment, identify  # noqa: E402
from servogantry.cli.tuning import frontier, tune  # noqa: E402

app.command()(tune)
app.command()(frontier)

app.command()(experiment)
app.command()(identify)

from servogantry.cli.validate import validate  # noqa: E402

app.command()(validate)

from servogantry.cli.codegen import codegen, runner_log  # noqa: E402
from servogantry.cli.fmu import fmu  # noqa: E402

app.command()(codegen)
app.command("runner-log")(runner_log)
app.command()(fmu)

from servogantry.cli.realtime import realtime, recover_log  # noqa: E402
from servogantry.cli.virtual_hw import virtual_hw  # noqa: E402

app.command()(realtime)
app.command("virtual-hw")(virtual_hw)
app.command("recover-log")(recover_log)

from servogantry.cli.rtcheck import rt_check  # noqa: E402

app.command("rt-check")(rt_check)

from servogantry.cli.sweep import sweep, sweep_report  # noqa: E402

app.command()(sweep)
app.command("sweep-report")(sweep_report)

from servogantry.cli.frf import frf  # noqa: E402

app.command()(frf)
