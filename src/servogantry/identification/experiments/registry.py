"""The experiments by name: :func:`run_experiment`."""

from __future__ import annotations

from servogantry.identification.data import ExperimentData
from servogantry.identification.experiments.dynamic import (
    DynamicExperiment,
    run_dynamic_experiment,
)
from servogantry.identification.experiments.plant import PlantExperiment, run_plant_experiment
from servogantry.identification.experiments.static import (
    StaticExperiment,
    run_static_experiment,
)
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor

__all__ = ["run_experiment"]


_RUNNERS = {
    "plant": (PlantExperiment, run_plant_experiment),
    "static": (StaticExperiment, run_static_experiment),
    "dynamic": (DynamicExperiment, run_dynamic_experiment),
}


def run_experiment(
    kind: str,
    settings: Params | None = None,
    *,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
) -> ExperimentData:
    """Run the virtual experiment ``kind`` (plant, static, dynamic).

    Parameters
    ----------
    kind : str
        Which experiment.
    settings : PlantExperiment, StaticExperiment or DynamicExperiment, optional
        Its design (default settings of that class).
    axis, friction, sensor, disturbance : parameter sets, optional
        The virtual stage (defaults of the ``run_*`` functions).

    Returns
    -------
    ExperimentData
    """
    if kind not in _RUNNERS:
        raise ParameterError(f"experiment {kind!r}: must be one of {', '.join(_RUNNERS)}")
    cls, runner = _RUNNERS[kind]
    if settings is not None and not isinstance(settings, cls):
        raise ParameterError(
            f"experiment {kind!r}: settings must be a {cls.__name__}, got {type(settings).__name__}"
        )
    return runner(settings, axis=axis, friction=friction, sensor=sensor, disturbance=disturbance)
