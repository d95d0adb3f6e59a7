"""The type checks of the simulation entry points' arguments, before any work.

:func:`simulate`, ``simulate_gantry``, ``simulate_batch`` and the
identification's ``simulate_open_loop`` pass each argument through these
helpers: a wrong type ends in a :class:`ParameterError` naming the argument,
what it accepts and what it got, never in an ``AttributeError`` deep inside.
A parameter set is accepted as its instance or as a mapping of its fields
(``axis={"M": 1.2}`` is ``Axis(M=1.2)``, validated the same way); a friction
mapping names its model (``{"model": "lugre", "Fc": 1.5}``, default LuGre).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from servogantry.controllers.base import CompiledController, Controller, CustomController
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import FRICTION_MODELS, FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.trajectories import Trajectory

__all__ = ["check_arguments", "check_params", "describe"]


def describe(value: Any) -> str:
    """``type name value`` of a rejected argument, shortened."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _fields(cls: type[Params]) -> str:
    return ", ".join(cls.model_fields)


def check_params(context: str, name: str, value: Any, cls: type[Params]) -> Params | None:
    """``value`` as a ``cls``: None (the caller's default), an instance, or a
    mapping of its fields (validated; its errors are prefixed by ``name``)."""
    if value is None or isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            raise ParameterError(
                f"{context}: {name}: the keys of a mapping must be field names "
                f"({_fields(cls)}), got {describe(value)}"
            )
        try:
            return cls(**value)
        except ParameterError as err:
            raise ParameterError(f"{context}: {name}: {err}") from None
        except TypeError as err:  # e.g. an abstract base class
            raise ParameterError(f"{context}: {name}: {err}") from None
    article = "an" if cls.__name__[0] in "AEIOU" else "a"
    raise ParameterError(
        f"{context}: {name} must be {article} {cls.__name__} or a mapping of its fields "
        f"({_fields(cls)}), got {describe(value)}"
    )


def check_friction(context: str, name: str, value: Any) -> FrictionModel | None:
    """``value`` as a friction model: None, a model, or ``{"model": NAME, **fields}``
    (``model`` one of ``FRICTION_MODELS``, default ``"lugre"``)."""
    if value is None or isinstance(value, FrictionModel):
        return value
    models = ", ".join(FRICTION_MODELS)
    if isinstance(value, Mapping):
        fields = dict(value)
        model = fields.pop("model", "lugre")
        if not isinstance(model, str) or model not in FRICTION_MODELS:
            raise ParameterError(f"{context}: {name}['model'] = {model!r}: one of {models}")
        return check_params(context, name, fields, FRICTION_MODELS[model])
    raise ParameterError(
        f"{context}: {name} must be a friction model ({models}; e.g. LuGre()) or a mapping "
        f"{{'model': name, field: value, ...}}, got {describe(value)}"
    )


def check_controller(context: str, name: str, value: Any, required: bool):
    """A Controller, CustomController or CompiledController (None unless ``required``)."""
    if value is None and not required:
        return None
    if isinstance(value, Controller | CustomController | CompiledController):
        return value
    raise ParameterError(
        f"{context}: {name} must be a Controller (e.g. PID(), ASMC(), a CustomController), "
        f"got {describe(value)}"
    )


def check_trajectory(context: str, name: str, value: Any, cls: type = Trajectory):
    """None or an instance of ``cls`` (1-D ``Trajectory`` by default)."""
    if value is None or isinstance(value, cls):
        return value
    what = "a 1-D trajectory (e.g. Sine(), Hold(), PointToPoint())"
    if cls is not Trajectory:
        what = "a 2-D path (e.g. Circle(), square(...), Lissajous())"
    raise ParameterError(f"{context}: {name} must be {what}, got {describe(value)}")


def check_state(context: str, name: str, value: Any) -> tuple[float, float, float]:
    """Three finite numbers (x1 [m], x2 [m/s], z [m])."""
    ok = isinstance(value, tuple | list | np.ndarray) and np.ndim(value) == 1 and len(value) == 3
    ok = ok and all(
        isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_) and math.isfinite(v)
        for v in value
    )
    if not ok:
        raise ParameterError(
            f"{context}: {name} = {value!r}: 3 finite numbers (x1 [m], x2 [m/s], z [m])"
        )
    return tuple(float(v) for v in value)


def check_optional(context: str, name: str, value: Any, kind: type, what: str):
    """None or an instance of ``kind`` (``what`` describes it)."""
    if value is None or isinstance(value, kind):
        return value
    raise ParameterError(f"{context}: {name} must be {what} or None, got {describe(value)}")


def check_callable(context: str, name: str, value: Any) -> Callable | None:
    if value is None or callable(value):
        return value
    raise ParameterError(
        f"{context}: {name} must be a function of the finished fraction, or None, "
        f"got {describe(value)}"
    )


def check_arguments(
    context: str,
    *,
    controller: Any = None,
    controller_required: bool = False,
    trajectory: Any = None,
    axis: Any = None,
    friction: Any = None,
    sensor: Any = None,
    disturbance: Any = None,
    integrator: Any = None,
    nominal_axis: Any = None,
    nominal_friction: Any = None,
    initial_state: Any = (0.0, 0.0, 0.0),
    metadata: Any = None,
    progress: Any = None,
    prefix: str = "",
) -> dict[str, Any]:
    """Check every argument of one axis' run; returns them converted (mappings
    to parameter sets, ``initial_state`` to floats). ``prefix`` is put before
    each argument name in messages (``"runs[3]."``)."""
    p = prefix
    return {
        "controller": check_controller(context, p + "controller", controller, controller_required),
        "trajectory": check_trajectory(context, p + "trajectory", trajectory),
        "axis": check_params(context, p + "axis", axis, Axis),
        "friction": check_friction(context, p + "friction", friction),
        "sensor": check_params(context, p + "sensor", sensor, Sensor),
        "disturbance": check_params(context, p + "disturbance", disturbance, Disturbance),
        "integrator": check_params(context, p + "integrator", integrator, Integrator),
        "nominal_axis": check_params(context, p + "nominal_axis", nominal_axis, Axis),
        "nominal_friction": check_friction(context, p + "nominal_friction", nominal_friction),
        "initial_state": check_state(context, p + "initial_state", initial_state),
        "metadata": check_optional(context, p + "metadata", metadata, dict, "a dict"),
        "progress": check_callable(context, p + "progress", progress),
    }
