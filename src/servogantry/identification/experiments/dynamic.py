"""Presliding experiment: open-loop force steps below the Coulomb level."""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from servogantry.identification.data import ExperimentData
from servogantry.identification.experiments.virtual import (
    _data_from,
    _defaults,
    simulate_open_loop,
)
from servogantry.models.base import Params
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor

__all__ = ["DynamicExperiment", "run_dynamic_experiment"]


class DynamicExperiment(Params):
    """Presliding experiment: open-loop force steps below Fc.

    The stage starts at rest; the force steps through ``0, F_1, 0, F_2, 0,
    ...``, each level held ``hold_time``. Levels well below the Coulomb
    level keep the contact in presliding: the displacement is elastic,
    about ``F / beta0`` (micrometres), eq. (5), with the transient damped
    by ``beta1`` (and the bristle nonlinearity of eq. (4) growing with
    ``|F| / Fc``). Open loop is safe here: below ``Fc`` the stage cannot
    slide away.

    Parameters
    ----------
    force_levels : tuple of float
        Applied force levels [N]; each ``|F| < Fc`` of the stage.
    hold_time : float
        Time each level (and each return to 0) is held [s]; > 0. Several
        periods of the presliding mode ``sqrt(beta0 / M)`` (20 ms by default).
    rest_time : float
        Zero force at the start [s]; >= 0.
    Ts : float
        Sample period [s]; > 0.
    """

    force_levels: tuple[float, ...] = (0.25, -0.25, 0.5, -0.5, 0.7, -0.7)
    hold_time: float = Field(0.05, gt=0, description="hold per level [s]")
    rest_time: float = Field(0.02, ge=0, description="zero force at the start [s]")
    Ts: float = Field(1e-4, gt=0, le=0.01, description="sample period [s]")

    @model_validator(mode="after")
    def _check(self) -> DynamicExperiment:
        if not self.force_levels:
            raise ValueError("force_levels: at least one level")
        return self

    def force_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, F)`` at the samples [s, N]: rest, then each level and 0 in turn."""
        n_rest = round(self.rest_time / self.Ts)
        n_hold = max(1, round(self.hold_time / self.Ts))
        parts = [np.zeros(n_rest)]
        for level in self.force_levels:
            parts += [np.full(n_hold, float(level)), np.zeros(n_hold)]
        force = np.concatenate(parts)
        return np.arange(force.size) * self.Ts, force

    @property
    def duration(self) -> float:
        """Recorded time [s]."""
        return self.force_profile()[0].size * self.Ts


def run_dynamic_experiment(
    settings: DynamicExperiment | None = None,
    *,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
) -> ExperimentData:
    """Run the presliding experiment on the simulator.

    The command is ``F / (K_F K_u)``, held over each sample (zero-order
    hold, as a DAC does).

    Parameters
    ----------
    settings : DynamicExperiment, optional
        Experiment design (default ``DynamicExperiment()``).
    axis : Axis, optional
        True virtual stage (default ``Axis()``).
    friction : FrictionModel, optional
        True friction (default ``LuGre()``).
    sensor : Sensor, optional
        Encoder (default :data:`EXPERIMENT_SENSOR`).
    disturbance : Disturbance, optional
        External force (default none).

    Returns
    -------
    ExperimentData
        ``time``, measured ``position``, ``command``.
    """
    s = settings or DynamicExperiment()
    axis, friction, sensor, disturbance = _defaults(axis, friction, sensor, disturbance)
    _, force = s.force_profile()
    result = simulate_open_loop(
        force / (axis.K_F * axis.K_u), s.Ts, axis, friction, sensor, disturbance
    )
    return _data_from(result, "dynamic", s, axis, friction, sensor, disturbance)
