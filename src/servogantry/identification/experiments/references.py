"""Reference signals of the experiments: multisine and velocity sweep.

Both are trajectories ``[yd, yd', yd'']`` with exact derivatives: the
multisine drives the plant experiment, the velocity sweep the static one.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from servogantry.simulation.trajectories import Trajectory

__all__ = ["Multisine", "VelocitySweep"]


class Multisine(Trajectory):
    """Sum of sines faded in by a raised cosine.

    ``yd = w(t) sum_i A_i sin(2 pi f_i t + phi_i)``, ``w = (1 - cos(pi t /
    T_f)) / 2`` for ``t < T_f`` and 1 after; velocity and acceleration are
    the exact derivatives (product rule).

    Parameters
    ----------
    amplitudes : tuple of float
        ``A_i`` [m]; >= 0.
    frequencies : tuple of float
        ``f_i`` [Hz]; > 0, same length as ``amplitudes``.
    phases : tuple of float
        ``phi_i`` [rad]; same length as ``amplitudes``.
    fade_time : float
        ``T_f`` [s]: fade-in length (0: none); >= 0.
    """

    kind: ClassVar[str] = "multisine"
    amplitudes: tuple[float, ...]
    frequencies: tuple[float, ...]
    phases: tuple[float, ...]
    fade_time: float = Field(0.0, ge=0, description="fade-in length [s]")

    @model_validator(mode="after")
    def _check(self) -> Multisine:
        n = len(self.amplitudes)
        if len(self.frequencies) != n or len(self.phases) != n:
            raise ValueError(
                f"amplitudes ({n}), frequencies ({len(self.frequencies)}) and phases "
                f"({len(self.phases)}) must have the same length"
            )
        if any(f <= 0 for f in self.frequencies) or any(a < 0 for a in self.amplitudes):
            raise ValueError("frequencies must be > 0 Hz and amplitudes >= 0 m")
        return self

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``[yd, yd', yd'']`` at ``t`` [s], shape (n, 3)."""
        t = np.asarray(t, dtype=np.float64)
        s = np.zeros((t.size, 3))
        for a, f, ph in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            w = 2.0 * np.pi * f
            arg = w * t + ph
            s[:, 0] += a * np.sin(arg)
            s[:, 1] += a * w * np.cos(arg)
            s[:, 2] -= a * w * w * np.sin(arg)
        win = np.ones((t.size, 3))
        win[:, 1:] = 0.0
        if self.fade_time > 0:
            inside = t < self.fade_time
            c = np.pi / self.fade_time
            win[inside, 0] = 0.5 * (1.0 - np.cos(c * t[inside]))
            win[inside, 1] = 0.5 * c * np.sin(c * t[inside])
            win[inside, 2] = 0.5 * c * c * np.cos(c * t[inside])
        out = np.empty_like(s)
        out[:, 0] = win[:, 0] * s[:, 0]
        out[:, 1] = win[:, 1] * s[:, 0] + win[:, 0] * s[:, 1]
        out[:, 2] = win[:, 2] * s[:, 0] + 2.0 * win[:, 1] * s[:, 1] + win[:, 0] * s[:, 2]
        return out


class VelocitySweep(Trajectory):
    """Constant-velocity plateaus joined by smooth transitions.

    Starting at rest at ``offset``, the velocity moves to ``velocities[0]``,
    holds it for ``durations[0]``, moves to ``velocities[1]``, and so on, and
    finally back to rest. Each transition from ``v_a`` to ``v_b`` is a
    half cosine, ``v = v_a + (v_b - v_a)(1 - cos(pi tau / T_r)) / 2``, with
    ``T_r = pi |v_b - v_a| / (2 a_max)`` so that the peak acceleration is
    ``acceleration``.

    Parameters
    ----------
    velocities : tuple of float
        Plateau velocities [m/s], signed.
    durations : tuple of float
        Plateau lengths [s]; > 0, one per velocity.
    acceleration : float
        Peak acceleration of the transitions ``a_max`` [m/s^2]; > 0.
    start_time : float
        Rest before the first transition [s]; >= 0.
    offset : float
        Starting position [m].
    """

    kind: ClassVar[str] = "velocity-sweep"
    velocities: tuple[float, ...]
    durations: tuple[float, ...]
    acceleration: float = Field(2.0, gt=0, description="transition acceleration [m/s^2]")
    start_time: float = Field(0.05, ge=0, description="rest before the first ramp [s]")
    offset: float = Field(0.0, description="starting position [m]")

    @model_validator(mode="after")
    def _check(self) -> VelocitySweep:
        if len(self.durations) != len(self.velocities) or not self.velocities:
            raise ValueError(
                f"velocities ({len(self.velocities)}) and durations ({len(self.durations)}) "
                "must be non-empty and of the same length"
            )
        if any(d <= 0 for d in self.durations):
            raise ValueError(f"durations = {list(self.durations)}: each must be > 0 s")
        return self

    def _segments(self) -> list[tuple[float, float, float, float, bool]]:
        """``(t_start, length, v_a, v_b, is_transition)`` in order."""
        segs = [(0.0, self.start_time, 0.0, 0.0, False)] if self.start_time > 0 else []
        t, v = self.start_time, 0.0
        for vb, dur in zip((*self.velocities, 0.0), (*self.durations, 0.0), strict=True):
            if vb != v:
                tr = math.pi * abs(vb - v) / (2.0 * self.acceleration)
                segs.append((t, tr, v, vb, True))
                t += tr
            if dur > 0:
                segs.append((t, dur, vb, vb, False))
                t += dur
            v = vb
        return segs

    @property
    def total_time(self) -> float:
        """End of the last transition back to rest [s]."""
        t0, length, *_ = self._segments()[-1]
        return t0 + length

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``[yd, yd', yd'']`` at ``t`` [s], shape (n, 3); at rest after the end."""
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros((t.size, 3))
        out[:, 0] = self.offset
        y0 = self.offset
        for t0, length, va, vb, ramp in self._segments():
            inside = (t >= t0) & (t < t0 + length)
            tau = t[inside] - t0
            if ramp:
                c = math.pi / length
                dv = vb - va
                out[inside, 0] = y0 + va * tau + dv * (0.5 * tau - np.sin(c * tau) / (2 * c))
                out[inside, 1] = va + 0.5 * dv * (1.0 - np.cos(c * tau))
                out[inside, 2] = 0.5 * dv * c * np.sin(c * tau)
                y0 += va * length + 0.5 * dv * length
            else:
                out[inside, 0] = y0 + va * tau
                out[inside, 1] = va
                y0 += va * length
        out[t >= self.total_time, 0] = y0
        return out
