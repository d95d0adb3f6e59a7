"""``servogantry tune`` (protocol-2 gains files) and ``servogantry frontier`` (the
error-activity trade-off across design bandwidths), on any scenario."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import Progress

from servogantry.cli.output import check_output_path, console, warn, write_errors
from servogantry.cli.output import fail as _fail
from servogantry.cli.scenarios import load_scenario_argument, same_stage_args
from servogantry.errors import ParameterError

SCENARIO_HELP = "built-in name or FILE.yaml"
PARAMS_HELP = "parameter file (YAML: axis, friction, ...) applied to the scenario"


def _names(option: str, text: str | None, allowed, default) -> list[str]:
    names = list(default) if text is None else [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        _fail(f"{option}: at least one controller is needed, from {', '.join(allowed)}")
    for name in names:
        if name not in allowed:
            _fail(f"{option}: {name!r} is not one of {', '.join(allowed)}")
    return names


def tune(
    scenario: Annotated[str, typer.Argument(help=SCENARIO_HELP)],
    controller: Annotated[
        str | None, typer.Option(help="one controller to tune (or --controllers)")
    ] = None,
    controllers: Annotated[
        str | None,
        typer.Option(help="comma-separated controllers to tune (default: the scenario's)"),
    ] = None,
    max_evaluations: Annotated[
        int, typer.Option(min=1, help="simulations per controller (the search's evaluations)")
    ] = 60,
    params: Annotated[Path | None, typer.Option(help=PARAMS_HELP)] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="gains file to write (YAML; .json: the same as JSON), for run --gains"),
    ] = None,
    max_sensitivity_db: Annotated[
        float,
        typer.Option(
            min=1.0, max=20.0, help="robustness: the measured sensitivity peak Ms at most this [dB]"
        ),
    ] = 6.0,
    robustness: Annotated[
        bool, typer.Option(help="measure Ms and keep it within --max-sensitivity-db")
    ] = True,
    max_work: Annotated[
        float | None,
        typer.Option(
            help="slope evaluations the tuning's simulations may take in all, estimated "
            "before they start (a time limit; default 1e10, tens of minutes)"
        ),
    ] = None,
) -> None:
    """Tune gains to equal-activity caps (comparison protocol 2) and a robustness limit
    (the measured sensitivity peak Ms), and write a gains file.

    Each controller is tuned as itself (asmc: the paper's law). Every tuned run is
    judged: OK, SATURATED, UNSTABLE or the simulator's stop; one that is not OK is not
    feasible, its status is recorded in the gains file and printed as a warning.
    Exit code 0: every tuned controller OK; 2: bad input, refused before any
    simulation (a gantry scenario, a tuning too long for --max-work, a stage whose
    reference design is not OK); 3: a tuned controller is not OK."""
    from servogantry.simulation.assessment import EXIT_NOT_OK
    from servogantry.simulation.engine import work_limits
    from servogantry.tuning import (
        TUNABLE,
        activity_budget,
        gains_file,
        total_evaluations,
        write_gains_file,
    )
    from servogantry.tuning import tune as run_tune
    from servogantry.tuning.tuner import check_tuning

    if controller is not None and controllers is not None:
        _fail("--controller and --controllers: give one of them")
    if max_work is not None and not (math.isfinite(max_work) and max_work > 0):
        _fail(f"--max-work = {max_work!r}: must be a finite number > 0 (slope evaluations)")
    sc = load_scenario_argument(scenario, params)
    tunable = list(TUNABLE)
    default = [n for n in sc.controllers if n in TUNABLE]
    names = _names("--controller" if controller else "--controllers", controller or controllers,
                   tunable, default)  # fmt: skip
    if out is not None:
        check_output_path(out, "file")
    with work_limits(evaluations=max_work):
        try:
            check_tuning(sc, names, max_evaluations)
        except ParameterError as err:
            _fail(str(err))
        total = sum(total_evaluations(n, max_evaluations) - 1 for n in names) + 1
        console.print(
            f"tuning {', '.join(names)} on {sc.name}: at most {total} simulations in all "
            f"({max_evaluations} per controller; 1 for the activity budget)",
            highlight=False, markup=False,
        )  # fmt: skip
        results = _run(sc, names, total, max_evaluations, max_sensitivity_db, robustness,
                       activity_budget, run_tune)  # fmt: skip
    budget = next(iter(results.values())).budget
    spent = 1 + sum(r.evaluations for r in results.values())
    not_ok = []
    for name, r in results.items():
        console.print(_line(name, r), highlight=False, markup=False)
        if r.status != "OK":
            not_ok.append(f"{name}: {r.status}")
            warn(
                f"{name}: the tuned run is {r.status}, so not feasible (no gains tried gave "
                f"an OK run within the limits): {'; '.join(r.reasons) or 'no reason given'}"
            )
    robust = ("" if budget.max_sensitivity_db is None
              else f", Ms <= {budget.max_sensitivity_db:g} dB (measured FRF)")  # fmt: skip
    console.print(f"{spent} simulations; budget RMS u <= {budget.rms_u:.4g} V, TV u <= "
                  f"{budget.tv_u:.4g} V/s{robust}", highlight=False, markup=False)  # fmt: skip
    if out is not None:
        doc = gains_file(sc, results)
        with write_errors("--out", out):
            if out.suffix.lower() == ".json":
                out.write_text(json.dumps(doc.to_dict(), indent=2) + "\n")
            else:
                write_gains_file(out, doc)
        args = same_stage_args(scenario, params)
        console.print(
            f"gains written to {out}; use them with `servogantry run {args} --controllers "
            f"{','.join(names)} --protocol activity --gains {out}`",
            highlight=False,
            markup=False,
        )
    for line in not_ok:
        console.print(f"[red]not OK:[/red] {escape(line)}", highlight=False)
    if not_ok:
        raise typer.Exit(code=EXIT_NOT_OK)


def _run(sc, names, total, max_evaluations, max_sensitivity_db, robustness, budget_of, tune_one):
    """The activity budget, then each controller's tuning, under one progress bar; a
    refusal (:class:`ParameterError`) exits 2."""
    results = {}
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"tuning on {sc.name}", total=total)
        try:
            budget = budget_of(sc, max_sensitivity_db=max_sensitivity_db if robustness else None)
            done = 1
            bar.update(task, completed=done)
            for name in names:
                results[name] = tune_one(
                    sc, name, budget, max_evaluations=max_evaluations,
                    progress=lambda n, cost, base=done: bar.update(task, completed=base + n),
                )  # fmt: skip
                done += results[name].evaluations
        except ParameterError as err:
            bar.stop()
            _fail(str(err))
    return results


def _line(name: str, r) -> str:
    """One controller's printed result: its metrics and gains (or why no run finished)."""
    m = r.metrics
    if "rms_u" not in m:  # every run stopped: the simulator's status is all there is
        return f"{name:14s} no run finished ({r.status}); {r.gains}"
    return (
        f"{name:14s} RMS e {m['rms_error'] * 1e6:.4f} µm, RMS u {m['rms_u']:.4f} V, TV u "
        f"{m['u_total_variation_per_s']:.1f} V/s"
        + (f", Ms {m['sensitivity_peak_db']:.2f} dB" if "sensitivity_peak_db" in m else "")
        + f", {r.status}"
        + ("" if r.feasible or r.status != "OK" else " (NOT within the budget)")
        + f"; {r.gains}"
    )


def frontier(
    scenario: Annotated[str, typer.Argument(help=SCENARIO_HELP)] = "sine",
    controllers: Annotated[
        str | None, typer.Option(help="comma-separated (default: the scenario's comparison)")
    ] = None,
    bandwidths: Annotated[
        str, typer.Option(help="design bandwidths [Hz], comma-separated")
    ] = "20,30,40,60,80,100,120,150",
    params: Annotated[Path | None, typer.Option(help=PARAMS_HELP)] = None,
    out: Annotated[
        Path | None, typer.Option(help="output folder (default: runs/SCENARIO-frontier)")
    ] = None,
) -> None:
    """Every controller at every design bandwidth: frontier.csv and frontier.png (RMS error
    against control total variation), and where each controller is on the frontier. Runs
    that saturate or go unstable are marked and left out of the frontier. Exit codes: 0
    (at least one run OK), 1 (no run OK), 2 (bad input)."""
    from servogantry.comparison.frontier import check_bandwidths, run_frontier, write_frontier
    from servogantry.comparison.report import write_frontier_report
    from servogantry.controllers import CONTROLLERS

    sc = load_scenario_argument(scenario, params)
    names = _names("--controllers", controllers, list(CONTROLLERS), sc.controllers)
    try:
        values = check_bandwidths(float(b) for b in bandwidths.split(",") if b.strip())
    except ValueError as err:
        _fail(f"--bandwidths: {err}")
    out_dir = out or Path("runs") / f"{sc.name}-frontier"
    check_output_path(out_dir, "dir")
    console.print(f"frontier of {sc.name}: {len(names)} controllers x {len(values)} "
                  "bandwidths, one compiled batch", highlight=False, markup=False)  # fmt: skip
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"{sc.name} frontier", total=1.0)
        try:
            frame = run_frontier(
                sc, names, values, progress=lambda f: bar.update(task, completed=f)
            )
        except ParameterError as err:
            _fail(str(err))
    with write_errors("--out", out_dir):
        written = write_frontier(frame, out_dir, sc)
        write_frontier_report(out_dir)
    for line in json.loads(written[-1].read_text())["verdicts"]:
        console.print(line, highlight=False, markup=False)
    console.print(f"results written to {out_dir.resolve()}", highlight=False, markup=False)
    counts = frame["status"].value_counts()
    if "OK" not in counts.index:
        summary = ", ".join(f"{n} {status}" for status, n in counts.items())
        console.print(f"[red]error:[/red] no run is OK ({escape(summary)})", highlight=False)
        raise typer.Exit(code=1)
