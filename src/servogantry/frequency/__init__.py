"""Frequency-domain tools: linear models of a stage and its controllers
(python-control systems, :mod:`.linear_plant`, :mod:`.linear_control`), and
frequency-response (FRF) measurement with margins (:mod:`.frf`)."""

from servogantry.frequency.frf import FrfResult, FrfSettings, measure_frf, measure_loop, write_frf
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
