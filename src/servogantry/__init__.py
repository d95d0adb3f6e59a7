"""servogantry: simulate, control, identify and deploy precision servo stages with friction.

The names below load on first use (``import servogantry`` itself is light, so
that a command imports only what it uses); ``servogantry.friction`` is the
friction module :mod:`servogantry.models.friction` under its short public name.
"""

from typing import TYPE_CHECKING

from servogantry.about import package_version
from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.controllers import PD, Controller, VelocityEstimator
    from servogantry.errors import CompilationNotice
    from servogantry.models import (
        Axis,
        CoulombViscous,
        Dahl,
        Disturbance,
        LuGre,
        ParameterError,
        Sensor,
        Stribeck,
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

#: The installed version (read from the package's metadata on first use).
__version__: str
_exported, __dir__ = lazy_exports(__name__, __file__, submodules=("friction",))


def __getattr__(name: str) -> object:
    """An export on first use; ``__version__`` from the package's metadata."""
    if name == "__version__":
        return package_version()
    return _exported(name)


__all__ = [
    "PD",
    "Axis",
    "Circle",
    "CompilationNotice",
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
