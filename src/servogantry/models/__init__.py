"""Plant of eqs. (1)-(3), friction of eqs. (4)-(6), their parameters, and what a real
stage adds: a two-mass stage, further modes, actuator dynamics (:mod:`.dynamics`)."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.models.base import ParameterError, Params
    from servogantry.models.dynamics import Actuator, Dynamics, Mode, TwoMass
    from servogantry.models.friction import (
        FRICTION_MODELS,
        CoulombViscous,
        Dahl,
        FrictionModel,
        LuGre,
        Stribeck,
        force_response,
    )
    from servogantry.models.parameters import Axis, Disturbance, Sensor, y_axis

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "FRICTION_MODELS",
    "Actuator",
    "Axis",
    "CoulombViscous",
    "Dahl",
    "Disturbance",
    "Dynamics",
    "FrictionModel",
    "LuGre",
    "Mode",
    "ParameterError",
    "Params",
    "Sensor",
    "Stribeck",
    "TwoMass",
    "force_response",
    "y_axis",
]
