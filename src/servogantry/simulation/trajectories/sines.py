"""Sinusoidal references: sine, multi-sine and chirp (swept sine)."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.simulation.trajectories.base import Trajectory, check_sample_times


class Sine(Trajectory):
    """``yd = offset + A sin(2 pi f t + phase)``.

    Parameters
    ----------
    amplitude : float
        ``A`` [m]; >= 0.
    frequency : float
        ``f`` [Hz]; >= 0.
    phase : float
        [rad].
    offset : float
        [m].
    """

    kind: ClassVar[str] = "sine"
    amplitude: float = Field(1e-3, ge=0, description="amplitude [m]")
    frequency: float = Field(0.5, ge=0, description="frequency [Hz]")
    phase: float = Field(0.0, description="phase [rad]")
    offset: float = Field(0.0, description="offset [m]")

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s].

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        w = 2.0 * np.pi * self.frequency
        arg = w * np.asarray(t, dtype=np.float64) + self.phase
        sin = np.sin(arg)
        out = np.empty((arg.size, 3))
        out[:, 0] = self.offset + self.amplitude * sin
        out[:, 1] = self.amplitude * w * np.cos(arg)
        out[:, 2] = -self.amplitude * w * w * sin
        return out


class MultiSine(Trajectory):
    """Sum of sines (multi-sine excitation).

    ``yd = offset + sum_k A_k sin(2 pi f_k t + phi_k)``; velocity and
    acceleration are the analytic derivatives.

    Parameters
    ----------
    amplitudes : sequence of float, shape (K,)
        ``A_k`` [m]; each >= 0; K >= 1 components.
    frequencies : sequence of float, shape (K,)
        ``f_k`` [Hz]; each >= 0.
    phases : sequence of float, shape (K,) or empty
        ``phi_k`` [rad]; empty (the default) means all zero.
    offset : float
        [m].
    """

    kind: ClassVar[str] = "multi-sine"
    amplitudes: tuple[float, ...] = (1e-3, 0.5e-3)
    frequencies: tuple[float, ...] = (0.5, 1.5)
    phases: tuple[float, ...] = ()
    offset: float = Field(0.0, description="offset [m]")

    @model_validator(mode="after")
    def _components(self) -> MultiSine:
        k = len(self.amplitudes)
        if k == 0:
            raise ValueError("amplitudes = (): at least one component is needed")
        if len(self.frequencies) != k:
            raise ValueError(
                f"frequencies = {self.frequencies}: needs {k} entries, one per amplitude"
            )
        if self.phases and len(self.phases) != k:
            raise ValueError(f"phases = {self.phases}: needs {k} entries (or none: all zero)")
        for name in ("amplitudes", "frequencies"):
            for i, value in enumerate(getattr(self, name)):
                if not value >= 0:
                    raise ValueError(f"{name}[{i}] = {value!r}: must be >= 0")
        return self

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        t = check_sample_times(t, "MultiSine.sample")
        amplitude = np.asarray(self.amplitudes)
        w = 2.0 * np.pi * np.asarray(self.frequencies)
        phase = np.asarray(self.phases) if self.phases else np.zeros_like(w)
        arg = t[:, None] * w + phase  # (n, K)
        sin, cos = np.sin(arg), np.cos(arg)
        out = np.empty((t.size, 3))
        out[:, 0] = self.offset + sin @ amplitude
        out[:, 1] = cos @ (amplitude * w)
        out[:, 2] = -(sin @ (amplitude * w * w))
        return out


class Chirp(Trajectory):
    """Swept sine from ``f0`` to ``f1`` over ``sweep_duration``.

    ``yd = offset + A sin(phase + Phi(t))`` with the phase
    ``Phi(t) = 2 pi int_0^t f(tau) dtau`` of the instantaneous frequency

    - linear: ``f(t) = f0 + (f1 - f0) t / T``,
    - logarithmic: ``f(t) = f0 (f1 / f0)^(t / T)``,

    for ``0 <= t <= T``; before 0 the frequency stays ``f0`` and after ``T``
    it stays ``f1`` (phase continuous, so position and velocity are
    continuous; the acceleration steps by ``A cos(.) 2 pi f'`` there).
    Derivatives are analytic:
    ``yd' = A cos(.) 2 pi f``, ``yd'' = -A sin(.) (2 pi f)^2 + A cos(.) 2 pi f'``.

    Parameters
    ----------
    amplitude : float
        ``A`` [m]; >= 0.
    f0, f1 : float
        Start and end frequencies [Hz]; >= 0 (> 0 if logarithmic).
    sweep_duration : float
        ``T`` [s]; > 0.
    method : {"linear", "logarithmic"}
        Frequency law of the sweep.
    phase : float
        [rad].
    offset : float
        [m].
    """

    kind: ClassVar[str] = "chirp"
    amplitude: float = Field(1e-3, ge=0, description="amplitude [m]")
    f0: float = Field(0.1, ge=0, description="start frequency [Hz]")
    f1: float = Field(5.0, ge=0, description="end frequency [Hz]")
    sweep_duration: float = Field(10.0, gt=0, description="sweep time [s]")
    method: Literal["linear", "logarithmic"] = "linear"
    phase: float = Field(0.0, description="phase [rad]")
    offset: float = Field(0.0, description="offset [m]")

    @model_validator(mode="after")
    def _positive_log_frequencies(self) -> Chirp:
        if self.method == "logarithmic":
            for name in ("f0", "f1"):
                if not getattr(self, name) > 0:
                    raise ValueError(
                        f"{name} = {getattr(self, name)!r}: must be > 0 for a logarithmic sweep"
                    )
        return self

    def frequency(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sweep phase, instantaneous frequency and its rate.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s].

        Returns
        -------
        Phi : ndarray, shape (n,)
            ``2 pi int_0^t f`` [rad] (without ``phase``).
        f : ndarray, shape (n,)
            Instantaneous frequency [Hz].
        f_dot : ndarray, shape (n,)
            ``df/dt`` [Hz/s] (0 outside the sweep).
        """
        t = np.asarray(t, dtype=np.float64)
        T, f0, f1 = self.sweep_duration, self.f0, self.f1
        tc = np.clip(t, 0.0, T)
        sweeping = (t >= 0.0) & (t <= T)
        if self.method == "linear" or f0 == f1:
            rate = (f1 - f0) / T
            f = f0 + rate * tc
            cycles = f0 * tc + 0.5 * rate * tc * tc
            f_dot = np.where(sweeping, rate, 0.0)
        else:
            k = math.log(f1 / f0) / T  # f = f0 exp(k t)
            f = f0 * np.exp(k * tc)
            cycles = f0 * np.expm1(k * tc) / k
            f_dot = np.where(sweeping, k * f, 0.0)
        # outside the sweep the frequency is held: f0 before 0, f1 after T
        cycles = cycles + np.where(t < 0.0, f0 * t, 0.0) + np.where(t > T, f1 * (t - T), 0.0)
        return 2.0 * np.pi * cycles, f, f_dot

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        t = check_sample_times(t, "Chirp.sample")
        Phi, f, f_dot = self.frequency(t)
        arg = self.phase + Phi
        w = 2.0 * np.pi * f
        A = self.amplitude
        out = np.empty((t.size, 3))
        out[:, 0] = self.offset + A * np.sin(arg)
        out[:, 1] = A * np.cos(arg) * w
        out[:, 2] = -A * np.sin(arg) * w * w + A * np.cos(arg) * 2.0 * np.pi * f_dot
        return out
