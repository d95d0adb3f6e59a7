"""Controllers: one law per module, each a compiled step kernel plus a parameter set;
loop-shaping command filters (:mod:`.filters`)."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.controllers.asmc import ASMC, SMC
    from servogantry.controllers.asmc_variants import ASMCFixed, ASMCIntegral
    from servogantry.controllers.base import (
        CompiledController,
        ControlContext,
        Controller,
        ControllerRuntime,
        CustomController,
    )
    from servogantry.controllers.cascade import Cascade
    from servogantry.controllers.filters import LowPass, Notch
    from servogantry.controllers.openloop import OpenLoopCommand
    from servogantry.controllers.pd import PD
    from servogantry.controllers.pid import PID
    from servogantry.controllers.pid_lugre import PIDLuGre
    from servogantry.controllers.registry import CONTROLLERS, controller_class
    from servogantry.controllers.velocity import VelocityEstimator

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "ASMC",
    "CONTROLLERS",
    "PD",
    "PID",
    "SMC",
    "ASMCFixed",
    "ASMCIntegral",
    "Cascade",
    "CompiledController",
    "ControlContext",
    "Controller",
    "ControllerRuntime",
    "CustomController",
    "LowPass",
    "Notch",
    "OpenLoopCommand",
    "PIDLuGre",
    "VelocityEstimator",
    "controller_class",
]
