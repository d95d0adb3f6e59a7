"""Lissajous figures, the contour error refined on the curve."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import Field

from servogantry.simulation.paths.base import Trajectory2D, _within
from servogantry.simulation.paths.distance import check_points, nearest_on_polyline
from servogantry.simulation.trajectories import check_sample_times

#: Coarse polyline vertices per period and per unit of max(a, b) of a Lissajous figure.
LISSAJOUS_VERTICES = 1024


class Lissajous(Trajectory2D):
    """Lissajous figure (a figure eight by default).

    ``x = Ax sin(a w t + delta)``, ``y = Ay sin(b w t)`` with
    ``w = 2 pi f``, positions about ``center``; a:b = 1:2 with
    ``delta = 0`` (the default) is a figure eight. Derivatives are analytic.
    The contour error is computed from a polyline of one period with
    ``LISSAJOUS_VERTICES * max(a, b)`` segments (nearest segment, exact),
    then refined on the curve itself: a safeguarded Newton iteration on
    the curve parameter, bracketed by the neighbouring segments, finds the
    foot point to rounding (|error| < 1e-12 m for points within a fraction
    of the radius of curvature). Where no bracket exists (far from the
    curve, near the medial axis) the best of the curve points tried is
    kept, an over-estimate by at most the chord error
    ``h^2 kappa_max / 8`` (``h`` the segment length, ``kappa_max`` the
    largest curvature).

    Parameters
    ----------
    amplitude_x, amplitude_y : float
        ``Ax``, ``Ay`` [m]; > 0.
    a, b : int
        Frequency ratios of x and y; >= 1.
    frequency : float
        Base frequency ``f`` [Hz]; > 0. The figure repeats every
        ``1 / (f gcd(a, b))`` s.
    delta : float
        Phase of x [rad].
    center : (float, float)
        [m].
    """

    kind: ClassVar[str] = "lissajous"
    amplitude_x: float = Field(2e-3, gt=0, description="x amplitude [m]")
    amplitude_y: float = Field(1e-3, gt=0, description="y amplitude [m]")
    a: int = Field(1, ge=1, le=1000, description="x frequency ratio")
    b: int = Field(2, ge=1, le=1000, description="y frequency ratio")
    frequency: float = Field(0.5, gt=0, description="base frequency [Hz]")
    delta: float = Field(0.0, description="x phase [rad]")
    center: tuple[float, float] = (0.0, 0.0)

    def _curve(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Point, first and second time derivative on the curve, each (n, 2)."""
        w = 2.0 * np.pi * self.frequency
        wx, wy = self.a * w, self.b * w
        ax, ay = wx * t + self.delta, wy * t
        Ax, Ay = self.amplitude_x, self.amplitude_y
        p = np.column_stack([self.center[0] + Ax * np.sin(ax), self.center[1] + Ay * np.sin(ay)])
        dp = np.column_stack([Ax * wx * np.cos(ax), Ay * wy * np.cos(ay)])
        ddp = np.column_stack([-Ax * wx * wx * np.sin(ax), -Ay * wy * wy * np.sin(ay)])
        return p, dp, ddp

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Positions, velocities and accelerations at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 2, 3)
            ``[:, axis, (position [m], velocity [m/s], acceleration [m/s^2])]``.
        """
        t = check_sample_times(t, "Lissajous.sample")
        return np.stack(self._curve(t), axis=2)

    @property
    def natural_duration(self) -> float:
        """One period, ``1 / (f gcd(a, b))`` [s]."""
        return 1.0 / (self.frequency * math.gcd(self.a, self.b))

    def contour_error(self, points: np.ndarray) -> np.ndarray:
        """Distance to the figure (polyline, refined on the curve).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Actual positions [m].

        Returns
        -------
        ndarray, shape (n,)
            Distance [m] (see the class notes for the accuracy).
        """
        p = check_points(points, "Lissajous.contour_error")
        period = self.natural_duration
        count = LISSAJOUS_VERTICES * max(self.a, self.b)
        h = period / count
        vertices = self._curve(np.arange(count + 1) * h)[0]
        _, seg, frac = nearest_on_polyline(p, vertices)
        best = np.minimum(
            np.hypot(*(p - vertices[seg]).T), np.hypot(*(p - vertices[seg + 1]).T)
        )  # true curve points: upper bounds of the distance

        def slope(tau):  # g = (L - p) . L', half the derivative of |L - p|^2
            c, dc, ddc = self._curve(tau)
            r = c - p
            return np.sum(r * dc, axis=1), np.sum(dc * dc, axis=1) + np.sum(r * ddc, axis=1)

        lo, hi = (seg - 1.0) * h, (seg + 2.0) * h  # the curve is periodic: no clipping
        bracketed = (slope(lo)[0] < 0.0) & (slope(hi)[0] > 0.0)
        tau = (seg + frac) * h
        for _ in range(60):
            g, dg = slope(tau)
            lo = np.where(g < 0.0, tau, lo)
            hi = np.where(g >= 0.0, tau, hi)
            newton = tau - g / np.where(dg > 0.0, dg, 1.0)
            ok = (dg > 0.0) & (newton > lo) & (newton < hi)
            step = np.where(ok, newton, 0.5 * (lo + hi)) - tau
            tau = tau + step
            if np.all(np.abs(step[bracketed]) <= 4 * np.finfo(float).eps * period):
                break
        refined = np.hypot(*(self._curve(tau)[0] - p).T)
        return np.minimum(best, refined)  # the local minimum where bracketed

    def reversal_times(self, t: np.ndarray) -> np.ndarray:
        """Reversals: zeros of ``cos(a w t + delta)`` and ``cos(b w t)``.

        Counted strictly inside ``(t[0], t[-1])``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (r,)
            Reversal instants [s], increasing.
        """
        t = check_sample_times(t, "Lissajous.reversal_times")
        if t.size < 2:
            return np.zeros(0)
        w = 2.0 * np.pi * self.frequency
        times = []
        for rate, shift in ((self.a * w, self.delta), (self.b * w, 0.0)):
            lo, hi = rate * t[0] + shift, rate * t[-1] + shift
            k = np.arange(math.floor((lo - 0.5 * np.pi) / np.pi), math.ceil(hi / np.pi) + 1)
            times.append((0.5 * np.pi + k * np.pi - shift) / rate)
        return _within(np.concatenate(times), t)
