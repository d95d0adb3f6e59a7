"""Static friction experiment: constant-velocity traverses under PID."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from servogantry.controllers import PID
from servogantry.identification.data import ExperimentData
from servogantry.identification.experiments.references import VelocitySweep
from servogantry.identification.experiments.virtual import _data_from, _defaults
from servogantry.models.base import Params
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine import simulate

__all__ = ["StaticExperiment", "run_static_experiment"]


class StaticExperiment(Params):
    """Static friction experiment: constant-velocity traverses.

    Speeds are log-spaced from ``v_min`` to ``v_max``; at each speed the
    stage moves forward then backward (so every plateau is bounded by
    velocity reversals). A plateau lasts ``max(min_duration, min_distance /
    |v|)``: slow plateaus are long enough for the bristles to reach steady
    state (ten ``Fs / sigma0``, 150 µm by default, are left out by the fit)
    and still leave data to average.

    Parameters
    ----------
    v_min, v_max : float
        Slowest and fastest speed [m/s]; 0 < v_min < v_max. Default 0.1 vs
        to 200 vs of the default friction; the fast end makes the viscous
        term visible, the slow end pins Fs.
    n_speeds : int
        Number of speeds; >= 4 (four parameters of the Stribeck curve).
    min_duration : float
        Shortest plateau [s]; > 0.
    min_distance : float
        Shortest plateau travel [m]; > 0.
    acceleration : float
        Peak acceleration of the transitions [m/s^2]; > 0.
    bandwidth_hz : float
        PID bandwidth [Hz]; > 0. Stiff enough to suppress stick-slip at the
        slowest speed.
    Ts : float
        Sample period [s]; > 0.
    """

    v_min: float = Field(1e-4, gt=0, description="slowest speed [m/s]")
    v_max: float = Field(0.2, gt=0, description="fastest speed [m/s]")
    n_speeds: int = Field(14, ge=4, le=200, description="number of speeds")
    min_duration: float = Field(0.15, gt=0, description="shortest plateau [s]")
    min_distance: float = Field(3e-4, gt=0, description="shortest plateau travel [m]")
    acceleration: float = Field(2.0, gt=0, description="transition acceleration [m/s^2]")
    bandwidth_hz: float = Field(40.0, gt=0, description="PID bandwidth [Hz]")
    Ts: float = Field(1e-4, gt=0, le=0.01, description="sample period [s]")

    @model_validator(mode="after")
    def _check(self) -> StaticExperiment:
        if self.v_max <= self.v_min:
            raise ValueError(f"v_max = {self.v_max!r} must be > v_min = {self.v_min!r}")
        return self

    def speeds(self) -> np.ndarray:
        """Plateau speeds [m/s], log-spaced, ascending."""
        return np.geomspace(self.v_min, self.v_max, self.n_speeds)

    def reference(self) -> VelocitySweep:
        """The plateau sequence ``+v1, -v1, +v2, -v2, ...``."""
        v = self.speeds()
        dur = np.maximum(self.min_duration, self.min_distance / v)
        return VelocitySweep(
            velocities=tuple(float(x) for s in v for x in (s, -s)),
            durations=tuple(float(x) for d in dur for x in (d, d)),
            acceleration=self.acceleration,
        )

    @property
    def duration(self) -> float:
        """Recorded time [s]: the sweep plus 50 ms at rest, whole samples."""
        return math.ceil((self.reference().total_time + 0.05) / self.Ts) * self.Ts


def run_static_experiment(
    settings: StaticExperiment | None = None,
    *,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
    nominal_axis: Axis | None = None,
) -> ExperimentData:
    """Run the static friction experiment on the simulator.

    Parameters
    ----------
    settings : StaticExperiment, optional
        Experiment design (default ``StaticExperiment()``).
    axis : Axis, optional
        True virtual stage (default ``Axis()``).
    friction : FrictionModel, optional
        True friction (default ``LuGre()``).
    sensor : Sensor, optional
        Encoder (default :data:`EXPERIMENT_SENSOR`).
    disturbance : Disturbance, optional
        External force (default none).
    nominal_axis : Axis, optional
        The PID's model of the stage (default ``Axis()``).

    Returns
    -------
    ExperimentData
        ``time``, measured ``position``, ``command``.
    """
    s = settings or StaticExperiment()
    axis, friction, sensor, disturbance = _defaults(axis, friction, sensor, disturbance)
    result = simulate(
        PID(bandwidth_hz=s.bandwidth_hz),
        trajectory=s.reference(),
        duration=s.duration,
        Ts=s.Ts,
        axis=axis,
        friction=friction,
        sensor=sensor,
        disturbance=disturbance,
        nominal_axis=nominal_axis or Axis(),
    )
    return _data_from(result, "static", s, axis, friction, sensor, disturbance)
