"""Identification experiments, runnable on the simulator as virtual experiments.

Three experiments, each designed so that the fit of :mod:`.fitting` can
determine its parameters (docs/identification.md tells how to run each on a
real machine):

- **plant** (:class:`PlantExperiment`): a low-gain PD loop tracks a
  multisine position reference; position and command over whole periods
  give ``b = K_F K_u / M``, ``a1 = C/M``, ``a2 = K/M`` of eq. (2) by linear
  least squares on eq. (1), with a Coulomb term as a nuisance.
- **static** (:class:`StaticExperiment`): a PID loop tracks constant-velocity
  traverses at speeds log-spaced around ``vs``, alternating direction; the
  mean force on each plateau is the steady-state friction
  ``F_ss(v) = g(v) sign(v) + (C + sigma2) v`` of docs/theory.md section 2.
- **dynamic** (:class:`DynamicExperiment`): open-loop force steps well below
  the Coulomb level (presliding, micrometre displacements); the response is
  fitted by simulating eqs. (1), (4)-(5) for ``beta0`` and ``beta1``.

Each ``run_*`` function returns :class:`~.data.ExperimentData` holding only
what a real machine records (time, measured position, command) plus, as
metadata, the true parameters of the virtual stage.
"""

from servogantry.identification.experiments.dynamic import (
    DynamicExperiment,
    run_dynamic_experiment,
)
from servogantry.identification.experiments.plant import PlantExperiment, run_plant_experiment
from servogantry.identification.experiments.references import Multisine, VelocitySweep
from servogantry.identification.experiments.registry import run_experiment
from servogantry.identification.experiments.static import (
    StaticExperiment,
    run_static_experiment,
)
from servogantry.identification.experiments.virtual import EXPERIMENT_SENSOR, simulate_open_loop

__all__ = [
    "EXPERIMENT_SENSOR",
    "DynamicExperiment",
    "Multisine",
    "PlantExperiment",
    "StaticExperiment",
    "VelocitySweep",
    "run_dynamic_experiment",
    "run_experiment",
    "run_plant_experiment",
    "run_static_experiment",
    "simulate_open_loop",
]
