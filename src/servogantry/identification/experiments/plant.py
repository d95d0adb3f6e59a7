"""Plant experiment: a low-gain PD loop tracks a multisine reference."""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from servogantry.controllers import PD
from servogantry.identification.data import ExperimentData
from servogantry.identification.experiments.references import Multisine
from servogantry.identification.experiments.virtual import _data_from, _defaults
from servogantry.models.base import Params
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine import simulate

__all__ = ["PlantExperiment", "run_plant_experiment"]


class PlantExperiment(Params):
    """Plant experiment: multisine reference, low-gain PD loop.

    Tones at integer multiples of ``f_min`` (so that ``periods`` whole
    periods of ``1/f_min`` hold every tone a whole number of times),
    log-spaced up to ``f_max``, Schroeder phases (low crest factor). Each
    tone's amplitude is ``tone_force / max(M w^2, K, C w)`` of the nominal
    stage (so inertia, stiffness and, near resonance, damping of eq. (1)
    are all excited), capped at ``max_amplitude``.

    Parameters
    ----------
    f_min : float
        Lowest tone and frequency resolution [Hz]; > 0.
    f_max : float
        Highest tone [Hz]; > f_min.
    n_tones : int
        Number of tones; >= 3 (three parameters of eq. (2)).
    periods : int
        Whole periods ``1/f_min`` recorded after the fade-in; >= 1.
    fade_time : float
        Raised-cosine fade-in of the reference [s], not used by the fit; >= 0.
    tone_force : float
        Force per tone on the nominal stage [N]; > 0. Large against the
        Coulomb friction so that friction is a small nuisance.
    max_amplitude : float
        Cap on each tone's position amplitude [m]; > 0.
    bandwidth_hz : float
        Bandwidth of the PD loop [Hz]; > 0. Low gain: the loop only keeps
        the stage centred; the reference does the exciting.
    Ts : float
        Sample period [s]; > 0.
    """

    f_min: float = Field(0.5, gt=0, description="lowest tone [Hz]")
    f_max: float = Field(20.0, gt=0, description="highest tone [Hz]")
    n_tones: int = Field(10, ge=3, le=200, description="number of tones")
    periods: int = Field(2, ge=1, le=1000, description="whole periods recorded")
    fade_time: float = Field(0.5, ge=0, description="fade-in [s]")
    tone_force: float = Field(3.0, gt=0, description="force per tone [N]")
    max_amplitude: float = Field(5e-3, gt=0, description="amplitude cap [m]")
    bandwidth_hz: float = Field(5.0, gt=0, description="PD bandwidth [Hz]")
    Ts: float = Field(1e-4, gt=0, le=0.01, description="sample period [s]")

    @model_validator(mode="after")
    def _check(self) -> PlantExperiment:
        if self.f_max <= self.f_min:
            raise ValueError(f"f_max = {self.f_max!r} must be > f_min = {self.f_min!r}")
        if self.f_max > 0.1 / self.Ts:
            raise ValueError(
                f"f_max = {self.f_max!r} Hz: must be below a tenth of the sample rate "
                f"({0.1 / self.Ts:g} Hz)"
            )
        return self

    def harmonics(self) -> np.ndarray:
        """Distinct integers ``k``, tone frequencies ``k f_min``, log-spaced."""
        kmax = max(1, round(self.f_max / self.f_min))
        ks = np.unique(np.round(np.geomspace(1, kmax, self.n_tones)).astype(int))
        return ks

    def reference(self, axis: Axis) -> Multisine:
        """The multisine for nominal stage ``axis`` (tone amplitudes above)."""
        ks = self.harmonics()
        f = ks * self.f_min
        w = 2.0 * np.pi * f
        amp = self.tone_force / np.maximum.reduce(
            [axis.M * w * w, np.full_like(w, axis.K), axis.C * w]
        )
        amp = np.minimum(amp, self.max_amplitude)
        n = ks.size
        phases = -np.pi * np.arange(n) * (np.arange(n) + 1) / n  # Schroeder
        return Multisine(
            amplitudes=tuple(map(float, amp)),
            frequencies=tuple(map(float, f)),
            phases=tuple(map(float, phases)),
            fade_time=self.fade_time,
        )

    @property
    def duration(self) -> float:
        """Recorded time: fade-in plus the whole periods [s]."""
        return self.fade_time + self.periods / self.f_min


def run_plant_experiment(
    settings: PlantExperiment | None = None,
    *,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
    nominal_axis: Axis | None = None,
) -> ExperimentData:
    """Run the plant experiment on the simulator (eqs. (1)-(6)).

    Parameters
    ----------
    settings : PlantExperiment, optional
        Experiment design (default ``PlantExperiment()``).
    axis : Axis, optional
        True virtual stage (default ``Axis()``).
    friction : FrictionModel, optional
        True friction (default ``LuGre()``).
    sensor : Sensor, optional
        Encoder (default :data:`EXPERIMENT_SENSOR`).
    disturbance : Disturbance, optional
        External force ``d`` of eq. (1) (default none: see
        docs/identification.md).
    nominal_axis : Axis, optional
        What the experimenter believes before identifying: sets the PD gains
        and the tone amplitudes (default ``Axis()``).

    Returns
    -------
    ExperimentData
        ``time``, measured ``position``, ``command``; the fade-in is dropped
        so that the record holds whole periods.
    """
    s = settings or PlantExperiment()
    axis, friction, sensor, disturbance = _defaults(axis, friction, sensor, disturbance)
    nominal = nominal_axis or Axis()
    ref = s.reference(nominal)
    duration = round(s.duration / s.Ts) * s.Ts
    result = simulate(
        PD(bandwidth_hz=s.bandwidth_hz),
        trajectory=ref,
        duration=duration,
        Ts=s.Ts,
        axis=axis,
        friction=friction,
        sensor=sensor,
        disturbance=disturbance,
        nominal_axis=nominal,
    )
    data = _data_from(result, "plant", s, axis, friction, sensor, disturbance)
    return data.window(s.fade_time, None)
