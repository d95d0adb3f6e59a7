"""Frequency-domain tools: linear models of a stage and its controllers
(python-control systems, :mod:`.linear_plant`, :mod:`.linear_control`), and
frequency-response (FRF) measurement with margins (:mod:`.frf`)."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.frequency.frf import (
        FrfResult,
        FrfSettings,
        measure_frf,
        measure_loop,
        write_frf,
    )
    from servogantry.frequency.linear_control import (
        filter_chain_model,
        pid_model,
        scenario_controller_model,
    )
    from servogantry.frequency.linear_plant import (
        discrete_plant_model,
        plant_model,
        scenario_plant_model,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "FrfResult",
    "FrfSettings",
    "discrete_plant_model",
    "filter_chain_model",
    "measure_frf",
    "measure_loop",
    "pid_model",
    "plant_model",
    "scenario_controller_model",
    "scenario_plant_model",
    "write_frf",
]
