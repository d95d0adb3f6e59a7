"""The runner of a two-axis gantry: what ``sg_runner.c`` needs beyond one axis.

With ``SG_N_AXES 2`` the template drives both axes in one loop (protocol
version 3 of :mod:`servogantry.realtime.protocol`): one controller code,
compiled per axis with its own nominal model (its parameter initialiser), one
supervisor parameter set per axis, and the contour-error check of the
gantry's supervisor. :class:`GantrySpec` carries the second axis and the
path's contour-error function to :func:`~servogantry.codegen.runner.generate_runner`;
this module writes their C (the ``sg_runner_config.h`` lines), the log's and
the reference's column names.

The contour error in C is a closed form of the path: the circle's exact
``| |p - c| - R |`` (:func:`circle_contour_c`); the caller refuses paths
without one (``docs/runner.md``, The gantry).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from servogantry.codegen.generate import GeneratedCode
from servogantry.models.base import ParameterError

#: Axis names, in the order of the program's axes.
AXIS_NAMES = ("x", "y")
#: Columns of one axis in the log (those of the single-axis log), in ``log_axis`` order.
AXIS_LOG_COLUMNS = (
    "position", "reference", "reference_velocity", "reference_acceleration", "error",
    "velocity_estimate", "controller_command", "command", "applied_command",
)  # fmt: skip
#: Columns of one axis in ``reference.bin``.
AXIS_REFERENCE_COLUMNS = ("reference", "reference_velocity", "reference_acceleration")


@dataclass(frozen=True)
class GantrySpec:
    """The second axis and the contour check of a gantry runner.

    Attributes
    ----------
    controller_y : GeneratedCode
        The controller generated for the y axis' nominal model, with the same C prefix
        and code as the x axis' (only its parameter values differ).
    supervisor_params_y : ndarray
        The y axis' packed supervisor parameters (``SupervisorConfig.to_array``).
    contour_c : str
        C expression of the contour error [m] in the measured ``x``, ``y`` [m] (e.g.
        :func:`circle_contour_c`).
    contour_max : float
        Contour-error limit [m] (> 0): beyond it both axes trip ``CONTOUR_ERROR``.
    contour_code : int
        The ``TripReason`` code of ``CONTOUR_ERROR``.
    path : str
        The path's kind (shown in ``runner.json``).
    """

    controller_y: GeneratedCode
    supervisor_params_y: np.ndarray
    contour_c: str
    contour_max: float
    contour_code: int
    path: str


def circle_contour_c(center: tuple[float, float], radius: float) -> str:
    """C of the circle's contour error ``| |p - c| - R |`` [m] (``Circle.contour_error``).

    Parameters
    ----------
    center : (float, float)
        ``c`` [m].
    radius : float
        ``R`` [m]; > 0.
    """
    cx, cy = (float(v) for v in center)
    if not (math.isfinite(cx) and math.isfinite(cy)):
        raise ParameterError(f"circle: center = {center!r}: must be finite [m]")
    if not (math.isfinite(radius) and radius > 0):
        raise ParameterError(f"circle: radius = {radius!r}: must be a finite number > 0 m")
    return f"fabs(hypot((x) - {cx!r}, (y) - {cy!r}) - {float(radius)!r})"


def gantry_log_columns(single: tuple[str, ...]) -> tuple[str, ...]:
    """The gantry log's columns from the single-axis ones: axis x's where one axis has
    them (suffixed ``_x``), axis y's after them (``_y``), then ``contour_error``.

    Parameters
    ----------
    single : tuple of str
        The single-axis log's columns (``RUNNER_LOG_COLUMNS``).
    """
    x = tuple(f"{c}_x" if c in AXIS_LOG_COLUMNS else c for c in single)
    return (*x, *(f"{c}_y" for c in AXIS_LOG_COLUMNS), "contour_error")


def gantry_reference_columns() -> tuple[str, ...]:
    """``reference.bin``'s columns of a gantry: x's three, then y's (suffixed)."""
    return tuple(f"{c}_{a}" for a in AXIS_NAMES for c in AXIS_REFERENCE_COLUMNS)


def _params_block(code: GeneratedCode) -> tuple[str, str]:
    """``(initialiser, header without it)`` of a controller's ``<P>_PARAMS_INIT``."""
    macro = f"{code.name.upper()}_PARAMS_INIT"
    found = re.search(rf"^#define {macro} (\{{.*?^\}})\n", code.header, re.MULTILINE | re.DOTALL)
    if found is None:
        raise ParameterError(f"runner: {code.name}.h has no {macro} to compile the y axis with")
    body = found.group(1)
    rest = code.header.replace(found.group(0), "")
    return body, rest.split("*/", 1)[1]  # the comment (what it was generated from) differs


def second_axis_params(x: GeneratedCode, y: GeneratedCode) -> str:
    """The y axis' controller initialiser, checked to fit x's code (one C pair, two
    parameter sets); the macro body of ``SG_CTRL_PARAMS_INIT_1``.

    Parameters
    ----------
    x, y : GeneratedCode
        The controllers generated for the x and the y axis' nominal models (same name).

    Raises
    ------
    ParameterError
        The two differ in more than their parameter values (e.g. friction models of
        other kinds per axis).
    """
    init_x, rest_x = _params_block(x)
    init_y, rest_y = _params_block(y)
    names = re.compile(r"^\s*\.(\w+) = ", re.MULTILINE)
    if x.source != y.source or rest_x != rest_y or names.findall(init_x) != names.findall(init_y):
        raise ParameterError(
            "runner: the x and y axes' controllers differ in their code, not only in their "
            "parameters (e.g. other friction model kinds per axis): one runner cannot "
            "drive both; generate one runner per axis (--axis x|y)"
        )
    return init_y  # its lines continued already


def gantry_config(spec: GantrySpec, x: GeneratedCode, sup_init_y: str) -> str:
    """The ``sg_runner_config.h`` lines of the second axis and the contour check.

    Parameters
    ----------
    spec : GantrySpec
        The gantry.
    x : GeneratedCode
        The x axis' controller.
    sup_init_y : str
        The y axis' supervisor initialiser (``{ .name = value, ... }``).
    """
    p = x.name.upper()
    refs = ", ".join(
        "{" + ", ".join(f'"{c}_{a}"' for c in AXIS_REFERENCE_COLUMNS) + "}" for a in AXIS_NAMES
    )
    return f"""#define SG_N_AXES 2
#define SG_AXIS_NAMES "xy"
/** The y axis' controller: x's code, y's nominal model and gains. */
#define SG_CTRL_PARAMS_INIT_1 {second_axis_params(x, spec.controller_y)}
#define SG_CTRL_PARAMS_INITS {{ {p}_PARAMS_INIT, SG_CTRL_PARAMS_INIT_1 }}
/** The y axis' supervisor limits (SupervisorConfig.to_array for the y stage). */
#define SG_SUP_PARAMS_INIT_1 {sup_init_y}
#define SG_SUP_PARAMS_INITS {{ SGSUP_PARAMS_INIT, SG_SUP_PARAMS_INIT_1 }}
/** reference.bin's columns per axis. */
#define SG_REF_COLUMN_NAMES {{ {refs} }}
/** Contour error [m] of the measured point (x, y) [m]: the {spec.path} path's. */
#define SG_CONTOUR_ERROR(x, y) ({spec.contour_c})
/** Contour-error limit [m] (supervisor: contour_error) and its TripReason code. */
#define SG_CONTOUR_MAX {float(spec.contour_max)!r}
#define SG_REASON_CONTOUR_ERROR {int(spec.contour_code)}
"""


def single_axis_config(x: GeneratedCode) -> str:
    """The ``sg_runner_config.h`` lines of a single-axis runner (one parameter set).

    Parameters
    ----------
    x : GeneratedCode
        The controller.
    """
    refs = ", ".join(f'"{c}"' for c in AXIS_REFERENCE_COLUMNS)
    return f"""#define SG_N_AXES 1
#define SG_AXIS_NAMES "x"
#define SG_CTRL_PARAMS_INITS {{ {x.name.upper()}_PARAMS_INIT }}
#define SG_SUP_PARAMS_INITS {{ SGSUP_PARAMS_INIT }}
#define SG_REF_COLUMN_NAMES {{ {{ {refs} }} }}
"""
