"""A circle traversed at constant speed (exact contour error)."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from servogantry.simulation.paths.base import Trajectory2D, _within
from servogantry.simulation.paths.distance import check_points
from servogantry.simulation.trajectories import check_sample_times


class Circle(Trajectory2D):
    """Circle at constant speed, ``p = c + R (cos theta, sin theta)``.

    ``theta = phase + 2 pi f t`` counter-clockwise (``- 2 pi f t`` clockwise);
    the circle starts at angle ``phase`` at t = 0 (at full speed ``2 pi f R``).
    Contour error is exact, ``| |p - c| - R |``. Each axis reverses
    twice per revolution: x at theta = 0, pi and y at pi/2, 3 pi/2.

    Parameters
    ----------
    radius : float
        ``R`` [m]; > 0.
    frequency : float
        Revolutions per second ``f`` [Hz]; > 0.
    center : (float, float)
        ``c`` [m].
    phase : float
        Start angle [rad] (0: at ``c + (R, 0)``).
    direction : {"ccw", "cw"}
        Counter-clockwise or clockwise.
    """

    kind: ClassVar[str] = "circle"
    radius: float = Field(2e-3, gt=0, description="radius [m]")
    frequency: float = Field(0.5, gt=0, description="revolutions per second [Hz]")
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = Field(0.0, description="start angle [rad]")
    direction: Literal["ccw", "cw"] = "ccw"

    @property
    def _turn(self) -> float:
        return 1.0 if self.direction == "ccw" else -1.0

    def angle(self, t: np.ndarray) -> np.ndarray:
        """Polar angle of the reference about the centre.

        Parameters
        ----------
        t : array_like, shape (n,)
            Instants [s].

        Returns
        -------
        ndarray, shape (n,)
            ``theta(t)`` [rad], unwrapped.
        """
        return self.phase + self._turn * 2.0 * np.pi * self.frequency * np.asarray(t, float)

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
        t = check_sample_times(t, "Circle.sample")
        theta = self.angle(t)
        w = 2.0 * np.pi * self.frequency
        R, d = self.radius, self._turn
        cos, sin = np.cos(theta), np.sin(theta)
        out = np.empty((t.size, 2, 3))
        out[:, 0, 0] = self.center[0] + R * cos
        out[:, 1, 0] = self.center[1] + R * sin
        out[:, 0, 1] = -R * d * w * sin
        out[:, 1, 1] = R * d * w * cos
        out[:, 0, 2] = -R * w * w * cos
        out[:, 1, 2] = -R * w * w * sin
        return out

    def contour_error(self, points: np.ndarray) -> np.ndarray:
        """Distance to the circle, ``| |p - c| - R |`` (exact).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Actual positions [m].

        Returns
        -------
        ndarray, shape (n,)
            Distance [m].
        """
        p = check_points(points, "Circle.contour_error")
        r = np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1])
        return np.abs(r - self.radius)

    @property
    def natural_duration(self) -> float:
        """One revolution, ``1 / f`` [s]."""
        return 1.0 / self.frequency

    def reversal_times(self, t: np.ndarray) -> np.ndarray:
        """Reversals: the instants where theta is a multiple of pi/2.

        Counted strictly inside ``(t[0], t[-1])``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (r,)
            Reversal instants [s], increasing (4 per revolution).
        """
        t = check_sample_times(t, "Circle.reversal_times")
        if t.size < 2:
            return np.zeros(0)
        quarter = 0.5 * np.pi
        lo, hi = sorted(float(a) for a in self.angle(t[[0, -1]]))
        k = np.arange(math.floor(lo / quarter), math.ceil(hi / quarter) + 1)
        times = (k * quarter - self.phase) / (self._turn * 2.0 * np.pi * self.frequency)
        return _within(times, t)
