"""``servogantry`` command line: run, scenarios, show-scenario, tune."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import Progress
from rich.table import Table

from servogantry.cli.output import console
from servogantry.cli.output import fail as _fail
from servogantry.models.base import ParameterError

app = typer.Typer(
    help="servogantry: precision servo stages with dynamic friction (SI units throughout).",
    no_args_is_help=False,
    add_completion=False,
)

_UM = 1e6


def _load(source: str):
    from servogantry.simulation.scenario import load_scenario

    try:
        return load_scenario(source)
    except ParameterError as err:
        _fail(str(err))


def _table(comparison) -> Table:
    table = Table(title=f"{comparison.scenario.name}: {comparison.protocol} protocol")
    for col in (
        "controller",
        "RMS e [um]",
        "max |e| [um]",
        "mean |e| [um]",
        "steady RMS e [um]",
        "RMS u [V]",
        "TV u [V/s]",
        "status",
    ):
        table.add_column(escape(col), justify="right" if col != "controller" else "left")
    for name, metrics in comparison.metrics.items():
        rows = ({f"{name} {a}": metrics[a] for a in ("x", "y")} if comparison.is_gantry
                else {name: metrics})  # fmt: skip
        for label, m in rows.items():
            table.add_row(
                label, f"{m['rms_error'] * _UM:.4f}", f"{m['max_error'] * _UM:.3f}",
                f"{m['mean_abs_error'] * _UM:.4f}", f"{m['rms_error_steady'] * _UM:.4f}",
                f"{m['rms_u']:.4f}", f"{m['u_total_variation_per_s']:.1f}",
                comparison.results[name].status.name,
            )  # fmt: skip
    return table


def _contour_table(comparison) -> Table:
    table = Table(title=f"{comparison.scenario.name}: contour ({comparison.protocol} protocol)")
    for col in ("controller", "contour RMS [um]", "contour max [um]", "reversal peak [um]"):
        table.add_column(escape(col), justify="right" if col != "controller" else "left")
    for name, metrics in comparison.metrics.items():
        m = metrics["xy"]
        table.add_row(name, f"{m['contour_rms'] * _UM:.4f}", f"{m['contour_max'] * _UM:.3f}",
                      f"{m['reversal_peak'] * _UM:.3f}")  # fmt: skip
    return table


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="built-in name or FILE.yaml")] = "sine",
    controllers: Annotated[
        str | None, typer.Option(help="comma-separated, e.g. asmc,pid,smc")
    ] = None,
    out: Annotated[Path | None, typer.Option(help="output folder [runs/<scenario>]")] = None,
    protocol: Annotated[
        str, typer.Option(help="bandwidth (equal design bandwidth), activity (tuned), both")
    ] = "bandwidth",
    figures: Annotated[bool, typer.Option(help="write PNG figures")] = True,
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...)")
    ] = None,
) -> None:
    """Simulate a scenario with each controller; print and save the comparison."""
    from servogantry.controllers import CONTROLLERS
    from servogantry.simulation.compare import PROTOCOLS, run_comparison, write_comparison

    sc = _load(scenario)
    if params is not None:
        from servogantry.simulation.scenario import apply_parameter_file

        try:
            sc = apply_parameter_file(sc, params)
        except ParameterError as err:
            _fail(str(err))
    names = [c.strip() for c in controllers.split(",")] if controllers else sc.controllers
    for name in names:
        if name not in CONTROLLERS:
            _fail(f"--controllers: {name!r} is not one of {', '.join(sorted(CONTROLLERS))}")
    protocols = PROTOCOLS if protocol == "both" else (protocol,)
    if protocol != "both" and protocol not in PROTOCOLS:
        _fail(f"--protocol = {protocol!r}: must be bandwidth, activity or both")
    out_dir = out or Path("runs") / sc.name
    for proto in protocols:
        with Progress(console=console, transient=True) as bar:
            task = bar.add_task(f"{sc.name} [{proto}]", total=len(names))
            try:
                comparison = run_comparison(
                    sc, names, proto, on_done=lambda *_, t=task: bar.advance(t)
                )
            except (KeyError, ParameterError) as err:
                _fail(str(err).strip('"'))
        console.print(_table(comparison))
        if comparison.is_gantry:
            console.print(_contour_table(comparison))
        target = out_dir if len(protocols) == 1 else out_dir / proto
        write_comparison(comparison, target, figures=figures)
        console.print(f"results written to {target.resolve()}", highlight=False)


@app.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS

    table = Table(title="built-in scenarios")
    table.add_column("name")
    table.add_column(escape("duration [s]"), justify="right")
    table.add_column("description")
    for name, sc in BUILTIN_SCENARIOS.items():
        table.add_row(name, f"{sc.duration:g}", sc.description)
    console.print(table)


@app.command("show-scenario")
def show_scenario(name: Annotated[str, typer.Argument(help="built-in scenario name")]) -> None:
    """Print a scenario as YAML, to start a file of your own from."""
    typer.echo(_load(name).to_yaml(), nl=False)


@app.command()
def tune(
    scenario: Annotated[str, typer.Argument(help="built-in name or FILE.yaml")],
    controller: Annotated[str, typer.Option(help="controller to tune")],
    max_evaluations: Annotated[int, typer.Option(min=1, help="simulation budget")] = 60,
    out: Annotated[Path | None, typer.Option(help="write the result as JSON here")] = None,
) -> None:
    """Tune a controller's gains to equal-activity caps (comparison protocol 2)."""
    from servogantry.tuning import TUNABLE
    from servogantry.tuning import tune as run_tune

    if controller not in TUNABLE:
        _fail(f"--controller: {controller!r} is not one of {', '.join(sorted(TUNABLE))}")
    sc = _load(scenario)
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"tuning {controller} on {sc.name}", total=max_evaluations)
        result = run_tune(
            sc,
            controller,
            max_evaluations=max_evaluations,
            progress=lambda n, cost: bar.update(task, completed=n),
        )
    doc = {
        "scenario": result.scenario, "controller": result.controller, "gains": result.gains,
        "metrics": result.metrics, "feasible": result.feasible,
        "budget": {"rms_u": result.budget.rms_u, "tv_u": result.budget.tv_u},
        "evaluations": result.evaluations,
    }  # fmt: skip
    text = json.dumps(doc, indent=2)
    typer.echo(text)
    if out is not None:
        out.write_text(text + "\n")


def main() -> None:  # pragma: no cover
    app()


from servogantry.cli.identify import experiment, identify  # noqa: E402

app.command()(experiment)
app.command()(identify)

from servogantry.cli.codegen import codegen  # noqa: E402

app.command()(codegen)

from servogantry.cli.realtime import realtime, virtual_hw  # noqa: E402

app.command()(realtime)
app.command("virtual-hw")(virtual_hw)

from servogantry.cli.sweep import sweep, sweep_report  # noqa: E402

app.command()(sweep)
app.command("sweep-report")(sweep_report)
