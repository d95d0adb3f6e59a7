"""Build the FMU of a controller or of the plant in one call."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from servogantry.codegen.fmu.build import build_fmu
from servogantry.codegen.fmu.controller import controller_model
from servogantry.codegen.fmu.plant import plant_model
from servogantry.codegen.generate import generate, resolve_controller
from servogantry.controllers.base import ControlContext, Controller
from servogantry.controllers.filters import CommandFilter
from servogantry.models.base import ParameterError

#: FMI versions ``servogantry fmu --fmi`` accepts, and the ones it can build.
FMI_VERSIONS = (2, 3)
SUPPORTED_FMI_VERSIONS = (2, 3)


def check_fmi_version(fmi, option: str = "fmi") -> int:
    """``fmi`` as an int if this version can be built; else a :class:`ParameterError`.

    Parameters
    ----------
    fmi : int or str
        Requested FMI major version.
    option : str
        Name of the option, for the message.

    Returns
    -------
    int
    """
    # "2", 2 or "3", 3 only (not 2.5, True, "02")
    version = int(fmi) if str(fmi).strip() in {str(v) for v in FMI_VERSIONS} else None
    if version not in FMI_VERSIONS:
        raise ParameterError(
            f"{option} = {fmi!r}: must be 2 or 3 (FMI 2.0 or FMI 3.0 co-simulation)"
        )
    if version not in SUPPORTED_FMI_VERSIONS:
        raise ParameterError(
            f"{option} = {version}: FMI {version}.0 is not supported yet; use 2 (FMI 2.0 "
            "co-simulation)"
        )
    return version


def controller_fmu(
    controller: Controller | str,
    ctx: ControlContext | None = None,
    out_dir: str | Path = ".",
    *,
    fmi: int = 2,
    name: str | None = None,
    source: dict | None = None,
    cc: str = "cc",
    command_filters: Sequence[CommandFilter | dict] = (),
) -> Path:
    """Generate the C of a controller and build its co-simulation FMU.

    Parameters
    ----------
    controller : Controller or str
        The controller, or a name of ``CONTROLLERS`` (defaults).
    ctx : ControlContext, optional
        Control period [s] and nominal model; default ``ControlContext(Ts=1e-4)``.
    out_dir : str or Path
        Folder of ``<name>.fmu``.
    fmi : int
        FMI version: 2 or 3.
    name : str, optional
        C prefix and ``modelIdentifier``; default the controller name.
    source : dict, optional
        Where the parameters came from (recorded in the header).
    cc : str
        C compiler command.
    command_filters : sequence of Notch, LowPass or mappings
        The command filter chain (a scenario's ``command_filters``),
        discretised for ``ctx.Ts`` and generated into the step as
        :func:`~servogantry.codegen.generate` does: the FMU's ``command`` is
        then the filtered command, as the simulator's. Default none.

    Returns
    -------
    Path
        The ``.fmu`` file.

    Raises
    ------
    ParameterError
        As :func:`~servogantry.codegen.generate` (a filter at or above the
        Nyquist frequency, a controller without a clip window for a chain).
    """
    fmi = check_fmi_version(fmi)
    ctrl = resolve_controller(controller)
    ctx = ctx or ControlContext(Ts=1e-4)
    code = generate(ctrl, ctx, name=name, source=source, command_filters=command_filters)
    return build_fmu(controller_model(code, ctrl, ctx.Ts), out_dir, cc=cc, fmi=fmi)


def plant_fmu(out_dir: str | Path = ".", *, fmi: int = 2, cc: str = "cc", **plant) -> Path:
    """Build the co-simulation FMU of one axis with friction.

    Parameters
    ----------
    out_dir : str or Path
        Folder of ``<identifier>.fmu``.
    fmi : int
        FMI version: 2 or 3.
    cc : str
        C compiler command.
    **plant
        Keyword arguments of :func:`~servogantry.codegen.fmu.plant.plant_model`
        (``axis``, ``friction``, ``Ts``, ``integrator``, ``initial_state``,
        ``identifier``, ``dynamics``: rigid only).

    Returns
    -------
    Path
    """
    fmi = check_fmi_version(fmi)
    return build_fmu(plant_model(**plant), out_dir, cc=cc, fmi=fmi)
