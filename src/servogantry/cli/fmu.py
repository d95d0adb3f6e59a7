"""``servogantry fmu``: an FMI 2.0 or 3.0 co-simulation FMU of a controller or of the plant.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`. The
controller's C is generated as by ``servogantry codegen`` (same ``--scenario``,
``--params``, ``--axis``), then compiled with the FMI glue and zipped
(:mod:`servogantry.codegen.fmu`), with the scenario's ``command_filters``
chain in its step as ``codegen`` generates it. ``plant`` builds the
scenario's true axis and friction: the rigid body, so a scenario with
non-rigid ``dynamics`` is refused. Bad input exits with code 2 and a message
naming the option and the allowed values, before anything is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from servogantry.cli.codegen import _scenario_context
from servogantry.cli.output import check_output_path, write_errors
from servogantry.cli.output import fail as _fail


def fmu(
    controller: Annotated[
        str,
        typer.Argument(
            help="pid, smc, asmc, asmc-integral (also pd, pid-lugre, asmc-fixed, cascade), or plant"
        ),
    ],
    out: Annotated[Path, typer.Option(help="output folder for <name>.fmu")],
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...) for the model")
    ] = None,
    scenario: Annotated[
        str, typer.Option(help="built-in name or FILE.yaml: Ts, model, gains, command_filters")
    ] = "sine",
    fmi: Annotated[str, typer.Option(help="FMI version: 2 or 3")] = "2",
    axis: Annotated[str, typer.Option(help="axis of a gantry scenario: x or y")] = "x",
    name: Annotated[str | None, typer.Option(help="modelIdentifier and C prefix")] = None,
) -> None:
    """Build an FMI co-simulation FMU of a controller (or of the plant) from generated C."""
    from servogantry.codegen.build import CompilerError
    from servogantry.codegen.fmu import FmuError, check_fmi_version, controller_fmu, plant_fmu
    from servogantry.codegen.generate import c_name
    from servogantry.codegen.translate import TranslationError
    from servogantry.controllers import CONTROLLERS
    from servogantry.errors import ParameterError

    if controller != "plant" and controller not in CONTROLLERS:
        _fail(f"CONTROLLER: {controller!r} is not one of {', '.join(sorted(CONTROLLERS))}, plant")
    try:
        version = check_fmi_version(fmi, "--fmi")
    except ParameterError as err:
        _fail(str(err))
    if axis not in ("x", "y"):
        _fail(f"--axis = {axis!r}: must be x or y")
    check_output_path(out, "dir")
    try:
        sc, ctx, source = _scenario_context(scenario, params, axis)
        if controller == "plant":
            suffix = "_y" if axis == "y" else ""
            integrator = sc.integrator.as_rk4()  # the plant FMU integrates with RK4
            with write_errors("--out", out):
                path = plant_fmu(out, fmi=version, axis=getattr(sc, f"axis{suffix}"),
                                 friction=getattr(sc, f"friction{suffix}"), Ts=sc.Ts,
                                 integrator=integrator, dynamics=sc.dynamics,
                                 identifier=c_name(name or "servogantry_plant"))  # fmt: skip
        else:
            with write_errors("--out", out):
                path = controller_fmu(sc.controller(controller), ctx, out, fmi=version,
                                      name=name, source=source,
                                      command_filters=sc.command_filters)  # fmt: skip
    except (ParameterError, TranslationError, FmuError, CompilerError) as err:
        _fail(str(err))
    typer.echo(f"{path}\n({controller}, FMI {version}.0 co-simulation, Ts = {ctx.Ts:g} s)")
