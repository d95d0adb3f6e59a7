"""servogantry: simulate, control, identify and deploy precision servo stages with friction."""

import sys

from servogantry.controllers import PD, Controller, VelocityEstimator
from servogantry.models import (
    Axis,
    CoulombViscous,
    Dahl,
    Disturbance,
    LuGre,
    ParameterError,
    Sensor,
    Stribeck,
    friction,
)
from servogantry.simulation import (
    Circle,
    Coupling,
    Integrator,
    SimulationResult,
    Sine,
    simulate,
    simulate_batch,
    simulate_gantry,
    tracking_metrics,
)
from servogantry.simulation.results import package_version

__version__ = package_version()

# ``servogantry.friction`` is the friction module itself, under its short public
# name (as ``os.path`` is ``posixpath``): one module, two names, no copy.
sys.modules[f"{__name__}.friction"] = friction

__all__ = [
    "PD",
    "Axis",
    "Circle",
    "Controller",
    "CoulombViscous",
    "Coupling",
    "Dahl",
    "Disturbance",
    "Integrator",
    "LuGre",
    "ParameterError",
    "Sensor",
    "SimulationResult",
    "Sine",
    "Stribeck",
    "VelocityEstimator",
    "__version__",
    "simulate",
    "simulate_batch",
    "simulate_gantry",
    "tracking_metrics",
]
