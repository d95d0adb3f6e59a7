"""Stage, sensor and disturbance parameters (defaults: docs/scenarios.md).

Every field is SI and float64. Each class packs itself into a flat float64
array with ``to_array()``: that array is what the compiled kernels read.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from servogantry.models.base import Params


class Axis(Params):
    """One VCM axis, eqs. (1)-(3): ``M y'' + C y' + K y = K_F K_u u - F_f + d``.

    Parameters
    ----------
    M : float
        Moving mass [kg], eq. (1); > 0.
    C : float
        Equivalent viscous coefficient [N s/m], eq. (1); >= 0.
    K : float
        Stiffness of cable and flexure [N/m], eq. (1); >= 0.
    K_F : float
        VCM force constant [N/A]; > 0.
    K_u : float
        Current-amplifier gain [A/V]; > 0.
    u_max : float
        Command saturation [V]: the amplifier clips ``|u| <= u_max``; > 0.
    """

    M: float = Field(1.0, gt=0, description="moving mass [kg], eq. (1)")
    C: float = Field(0.4, ge=0, description="viscous coefficient [N s/m], eq. (1)")
    K: float = Field(100.0, ge=0, description="stiffness [N/m], eq. (1)")
    K_F: float = Field(10.0, gt=0, description="force constant [N/A]")
    K_u: float = Field(1.0, gt=0, description="amplifier gain [A/V]")
    u_max: float = Field(10.0, gt=0, description="command saturation [V]")

    @property
    def a1(self) -> float:
        """``C/M`` [1/s], eq. (2)."""
        return self.C / self.M

    @property
    def a2(self) -> float:
        """``K/M`` [1/s^2], eq. (2)."""
        return self.K / self.M

    @property
    def b(self) -> float:
        """Input gain ``K_F K_u / M`` [m/(s^2 V)], eq. (2)."""
        return self.K_F * self.K_u / self.M

    def to_array(self) -> np.ndarray:
        """Pack as ``[M, C, K, K_F K_u, u_max]`` (layout of ``models.plant``)."""
        return np.array([self.M, self.C, self.K, self.K_F * self.K_u, self.u_max], dtype=np.float64)


#: The Y axis of docs/scenarios.md (the X axis, which carries the Y stage, is ``Axis()``).
def y_axis() -> Axis:
    """The Y-axis defaults of docs/scenarios.md (lighter moving mass)."""
    return Axis(M=0.5, C=0.3)


class Sensor(Params):
    """Encoder model: quantised, optionally noisy and delayed position.

    Parameters
    ----------
    resolution : float
        Encoder resolution [m]; measured position is an exact multiple of it
        (round to nearest). 0 disables quantisation; >= 0.
    noise_rms : float
        Standard deviation of additive Gaussian position noise [m], applied
        before quantisation; >= 0.
    delay_samples : int
        Whole control periods between sampling and the controller seeing the
        value; >= 0.
    seed : int
        Seed of the noise generator (``numpy.random.default_rng``); >= 0.
    """

    resolution: float = Field(1e-7, ge=0, description="encoder resolution [m]")
    noise_rms: float = Field(0.0, ge=0, description="position noise rms [m]")
    delay_samples: int = Field(0, ge=0, le=1000, description="delay [samples]")
    seed: int = Field(0, ge=0, description="noise seed")

    def to_array(self) -> np.ndarray:
        """Pack as ``[resolution, delay_samples]``."""
        return np.array([self.resolution, float(self.delay_samples)], dtype=np.float64)


class Disturbance(Params):
    """External force ``d(t, y)`` [N] of eq. (1).

    ``d = sum_i A_i sin(2 pi f_i t + phi_i) + sum_j F_j [t >= t_j]
    + R sin(2 pi y / p + phi_r)``.

    Parameters
    ----------
    sine_amplitudes : tuple of float
        ``A_i`` [N].
    sine_frequencies : tuple of float
        ``f_i`` [Hz], >= 0; same length as ``sine_amplitudes``.
    sine_phases : tuple of float
        ``phi_i`` [rad]; empty means all zero, else same length.
    step_times : tuple of float
        ``t_j`` [s], >= 0.
    step_forces : tuple of float
        ``F_j`` [N]; same length as ``step_times``.
    ripple_amplitude : float
        ``R`` [N]: position-periodic force ripple (magnet cogging).
    ripple_period : float
        ``p`` [m], > 0: spatial period of the ripple.
    ripple_phase : float
        ``phi_r`` [rad].
    """

    sine_amplitudes: tuple[float, ...] = (0.2, 0.1)
    sine_frequencies: tuple[float, ...] = (1.0, 5.0)
    sine_phases: tuple[float, ...] = ()
    step_times: tuple[float, ...] = ()
    step_forces: tuple[float, ...] = ()
    ripple_amplitude: float = Field(0.0, description="ripple amplitude [N]")
    ripple_period: float = Field(0.01, gt=0, description="ripple spatial period [m]")
    ripple_phase: float = Field(0.0, description="ripple phase [rad]")

    @model_validator(mode="after")
    def _check_lengths(self) -> Disturbance:
        n = len(self.sine_amplitudes)
        if len(self.sine_frequencies) != n:
            raise ValueError(
                f"sine_frequencies has {len(self.sine_frequencies)} entries, "
                f"sine_amplitudes has {n}: they must have the same length"
            )
        if self.sine_phases and len(self.sine_phases) != n:
            raise ValueError(
                f"sine_phases has {len(self.sine_phases)} entries: must be empty or have "
                f"{n} entries like sine_amplitudes"
            )
        if any(f < 0 for f in self.sine_frequencies):
            raise ValueError(
                f"sine_frequencies = {list(self.sine_frequencies)}: each must be >= 0 Hz"
            )
        if len(self.step_times) != len(self.step_forces):
            raise ValueError(
                f"step_times has {len(self.step_times)} entries, step_forces has "
                f"{len(self.step_forces)}: they must have the same length"
            )
        if any(t < 0 for t in self.step_times):
            raise ValueError(f"step_times = {list(self.step_times)}: each must be >= 0 s")
        return self

    @classmethod
    def none(cls) -> Disturbance:
        """No disturbance at all."""
        return cls(sine_amplitudes=(), sine_frequencies=())

    def to_array(self) -> np.ndarray:
        """Pack as ``[n_sin, (A, f, phi)*n_sin, n_step, (t, F)*n_step, R, p, phi_r]``."""
        n = len(self.sine_amplitudes)
        phases = self.sine_phases or (0.0,) * n
        out = [float(n)]
        for a, f, ph in zip(self.sine_amplitudes, self.sine_frequencies, phases, strict=True):
            out += [a, f, ph]
        out.append(float(len(self.step_times)))
        for t, force in zip(self.step_times, self.step_forces, strict=True):
            out += [t, force]
        out += [self.ripple_amplitude, self.ripple_period, self.ripple_phase]
        return np.array(out, dtype=np.float64)
