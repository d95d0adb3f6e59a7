"""``servogantry tune`` (protocol-2 gains files) and ``servogantry frontier`` (the
error-activity trade-off across design bandwidths), on any scenario."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import Progress

from servogantry.cli.output import check_output_path, console, write_errors
from servogantry.cli.output import fail as _fail
from servogantry.cli.scenarios import load_scenario_argument, same_stage_args
from servogantry.models.base import ParameterError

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
        int, typer.Option(min=1, help="simulations per controller variant (the ASMC has 4)")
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
) -> None:
    """Tune gains to equal-activity caps (comparison protocol 2) and a robustness limit
    (the measured sensitivity peak Ms), and write a gains file."""
    from servogantry.tuning import (
        TUNABLE,
        activity_budget,
        gains_file,
        total_evaluations,
        write_gains_file,
    )
    from servogantry.tuning import tune as run_tune

    if controller is not None and controllers is not None:
        _fail("--controller and --controllers: give one of them")
    sc = load_scenario_argument(scenario, params)
    tunable = sorted(TUNABLE)
    default = [n for n in sc.controllers if n in TUNABLE]
    names = _names("--controller" if controller else "--controllers", controller or controllers,
                   tunable, default)  # fmt: skip
    if out is not None:
        check_output_path(out, "file")
    total = sum(total_evaluations(n, max_evaluations) - 1 for n in names) + 1
    console.print(
        f"tuning {', '.join(names)} on {sc.name}: at most {total} simulations in all "
        f"({max_evaluations} per variant; "
        + ", ".join(f"{n} {len(TUNABLE[n]['variants'])}" for n in names)
        + " variants; 1 for the activity budget)",
        highlight=False, markup=False,
    )  # fmt: skip
    results = {}
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"tuning on {sc.name}", total=total)
        budget = activity_budget(sc, max_sensitivity_db=max_sensitivity_db if robustness else None)
        done = 1
        bar.update(task, completed=done)
        for name in names:
            results[name] = run_tune(
                sc, name, budget, max_evaluations=max_evaluations,
                progress=lambda n, cost, base=done: bar.update(task, completed=base + n),
            )  # fmt: skip
            done += results[name].evaluations
    spent = 1 + sum(r.evaluations for r in results.values())
    for name, r in results.items():
        console.print(
            f"{name:14s} RMS e {r.metrics['rms_error'] * 1e6:.4f} µm, RMS u "
            f"{r.metrics['rms_u']:.4f} V, TV u {r.metrics['u_total_variation_per_s']:.1f} V/s"
            + (f", Ms {r.metrics['sensitivity_peak_db']:.2f} dB"
               if "sensitivity_peak_db" in r.metrics else "")
            + f"{'' if r.feasible else ' (NOT within the budget)'}; {r.gains}",
            highlight=False, markup=False,
        )  # fmt: skip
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
    against control total variation), and where each controller is on the frontier."""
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
