"""Base of the 2-D reference paths and the reversal search.

:class:`Trajectory2D` is the interface of every path (``sample``,
``contour_error``, ``reversal_times``, ``natural_duration``) with a generic
sampled search for the velocity reversals of either axis, the instants
the quadrant-glitch metric of
:func:`servogantry.simulation.contour.contour_metrics` looks after.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from servogantry.models.base import Params
from servogantry.simulation.trajectories import check_sample_times

#: Sampled velocities below this fraction of the axis' peak speed count as zero (reversals).
REVERSAL_ZERO_FRACTION = 1e-9
#: Reversal instants closer than this [s] are merged: both axes reversing at once (a star's
#: tip) count once, also when the sampled search places them microseconds apart.
REVERSAL_MERGE_TIME = 1e-5


def _within(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Sorted instants strictly inside ``(t[0], t[-1])``, near-duplicates merged.

    The ends are excluded: a reversal there cannot be seen in the samples
    (and a window after the last sample holds nothing)."""
    if t.size == 0 or times.size == 0:
        return np.zeros(0)
    eps = 1e-12 * max(1.0, abs(float(t[-1])), abs(float(t[0])))
    times = np.sort(times[(times > t[0] + eps) & (times < t[-1] - eps)])
    if times.size == 0:
        return times
    keep = np.concatenate([[True], np.diff(times) > REVERSAL_MERGE_TIME])
    return times[keep]


class Trajectory2D(Params):
    """Base of every 2-D reference path (the X-Y gantry).

    ``sample(t)`` gives an (n, 2, 3) array ``[:, axis, k]`` (axis 0 = x,
    1 = y; k = 0, 1, 2: position [m], velocity [m/s], acceleration
    [m/s^2]); ``contour_error(points)`` the distance [m] of points (n, 2)
    to the path; ``reversal_times(t)`` the velocity reversals of either
    axis; ``natural_duration`` the time [s] one traversal takes, or None.
    """

    kind: ClassVar[str] = "trajectory2d"

    def sample(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Positions, velocities and accelerations at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 2, 3)
            ``[:, axis (0 = x, 1 = y), (position [m], velocity [m/s],
            acceleration [m/s^2])]``.
        """
        raise NotImplementedError

    def contour_error(self, points: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Distance from actual points to the desired path.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Actual positions ``(x, y)`` [m].

        Returns
        -------
        ndarray, shape (n,)
            Distance [m] to the nearest point of the path.
        """
        raise NotImplementedError

    @property
    def natural_duration(self) -> float | None:
        """Time [s] by which one traversal is complete, or None."""
        return None

    def reversal_times(self, t: np.ndarray) -> np.ndarray:
        """Instants where either axis' reference velocity changes sign.

        A reversal is counted in ``(t[0], t[-1])``: a crossing through zero
        at the crossing; an axis at rest between two moves (velocity zero
        for a while) reverses when it starts moving the other way. A stop
        followed by motion in the same direction is no reversal; both axes
        reversing at one instant count once. This generic version finds
        the sign changes between the samples ``t`` (so it can miss two
        reversals closer than a sample period) and refines each by root
        finding, with velocities below ``REVERSAL_ZERO_FRACTION`` of the
        axis' peak taken as zero (a restart from rest is placed where the
        speed leaves that band, a few microseconds late for a jerk-limited
        start); subclasses with a closed form override it.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (r,)
            Reversal instants [s], increasing.
        """
        from scipy.optimize import brentq

        t = check_sample_times(t, f"{type(self).__name__}.reversal_times")
        if t.size < 2:
            return np.zeros(0)
        ref = self.sample(t)
        found = []
        for axis in (0, 1):
            v = ref[:, axis, 1]
            threshold = REVERSAL_ZERO_FRACTION * float(np.max(np.abs(v)))
            if threshold == 0.0:
                continue
            sign = np.where(v > threshold, 1, np.where(v < -threshold, -1, 0))
            moving = np.flatnonzero(sign)
            for f in np.flatnonzero(sign[moving[1:]] != sign[moving[:-1]]):
                j, i = moving[f], moving[f + 1]
                new = float(sign[i])
                # a crossing (at most one sample in the zero band): the root of v; after a
                # rest (several samples at zero): where |v| leaves the zero band
                crossing = i - j <= 2
                level = 0.0 if crossing else threshold
                lo = t[j] if crossing else t[i - 1]

                def g(tau, axis=axis, new=new, level=level):
                    return new * self.sample(np.array([tau]))[0, axis, 1] - level

                found.append(brentq(g, lo, t[i], xtol=1e-13, rtol=4 * np.finfo(float).eps))
        return _within(np.asarray(found, dtype=np.float64), t)
