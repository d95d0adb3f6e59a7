"""``servogantry codegen``: the C99 pair of a controller, for a scenario's model and Ts.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`.
Everything is validated before anything is written: an unknown controller,
an invalid scenario, parameter file or gain, or parameters that cannot be
deployed exit with code 2 and a message naming the key and the allowed values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from servogantry.cli.output import check_output_path, write_errors
from servogantry.cli.output import fail as _fail
from servogantry.models.base import ParameterError


def _scenario_context(scenario: str, params: Path | None, axis: str):
    """``(scenario, ControlContext, source record)`` of ``--scenario``, ``--params``, ``--axis``."""
    from servogantry.controllers import ControlContext
    from servogantry.simulation.scenario import apply_parameter_file, load_scenario

    sc = load_scenario(scenario)
    if params is not None:
        sc = apply_parameter_file(sc, params)
    suffix = "_y" if axis == "y" else ""
    if suffix and not sc.is_gantry:
        raise ParameterError(f"--axis y: scenario {sc.name!r} has one axis (x)")
    stage = getattr(sc, f"axis{suffix}")
    friction = getattr(sc, f"friction{suffix}")
    ctx = ControlContext(
        Ts=sc.Ts,
        axis=getattr(sc, f"nominal_axis{suffix}") or stage,
        friction=getattr(sc, f"nominal_friction{suffix}") or friction,
    )
    source = {"scenario": sc.name, "axis": axis}
    if params is not None:
        source["parameter_file"] = str(params)
    return sc, ctx, source


def codegen(
    controller: Annotated[
        str, typer.Argument(help="pid, smc, asmc (also pd, pid-lugre, asmc-fixed)")
    ],
    out: Annotated[Path, typer.Option(help="output folder for <name>.h and <name>.c")],
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...) for the model")
    ] = None,
    scenario: Annotated[
        str, typer.Option(help="built-in name or FILE.yaml: Ts, nominal model, gains")
    ] = "sine",
    float32: Annotated[bool, typer.Option("--float32", help="single precision")] = False,
    axis: Annotated[str, typer.Option(help="axis of a gantry scenario: x or y")] = "x",
    name: Annotated[str | None, typer.Option(help="C prefix [controller name]")] = None,
) -> None:
    """Generate C99 code of a controller (with its velocity estimator) for deployment."""
    from servogantry.codegen.generate import generate
    from servogantry.codegen.translate import TranslationError
    from servogantry.controllers import controller_class

    try:
        controller_class(controller, "CONTROLLER")
    except ParameterError as err:
        _fail(str(err))
    if axis not in ("x", "y"):
        _fail(f"--axis = {axis!r}: must be x or y")
    check_output_path(out, "dir")
    try:
        sc, ctx, source = _scenario_context(scenario, params, axis)
        code = generate(sc.controller(controller), ctx, float32=float32, name=name, source=source)
    except (ParameterError, TranslationError) as err:
        _fail(str(err))
    with write_errors("--out", out):
        header, c_file = code.write(out)
    precision = "float32" if float32 else "float64"
    typer.echo(f"{header}\n{c_file}\n({controller}, {precision}, Ts = {ctx.Ts:g} s)")
