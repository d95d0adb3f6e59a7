"""Contour error: the distance from the actual point to the desired path.

Unlike the time-synchronous tracking error ``p(t) - p_d(t)``, the contour
error is geometric: the distance from the actual point to the nearest
point of the whole desired path, wherever along the path that lies. It is
what a drawing tool's line shows. The distances to line segments, circular
arcs and polylines are in :mod:`servogantry.simulation.paths.distance`
(re-exported here). :func:`contour_metrics` sums a run up as ``contour_rms``,
``contour_max`` and ``reversal_peak``, the largest error shortly after a
velocity reversal of either axis (the "quadrant glitch" that friction
causes when an axis has to stop and start the other way).

All lengths in metres, times in seconds, float64.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.simulation.paths.distance import (
    POLYLINE_NEIGHBOURS,
    check_points,
    nearest_on_polyline,
    point_arc_distance,
    point_polyline_distance,
    point_segment_distance,
)
from servogantry.simulation.trajectories import check_sample_times

if TYPE_CHECKING:
    from servogantry.simulation.paths import Trajectory2D

__all__ = [
    "POLYLINE_NEIGHBOURS",
    "check_points",
    "contour_metrics",
    "nearest_on_polyline",
    "point_arc_distance",
    "point_polyline_distance",
    "point_segment_distance",
    "reversal_peaks",
]


def reversal_peaks(t, error, reversal_times, window: float) -> np.ndarray:
    """Largest error within ``window`` after each reversal.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample instants [s], non-decreasing.
    error : array_like, shape (n,)
        Contour error at ``t`` [m].
    reversal_times : array_like, shape (r,)
        Reversal instants [s].
    window : float
        Length of the window [s]; samples with ``tau <= t <= tau + window``
        count.

    Returns
    -------
    ndarray, shape (r,)
        Peak error per reversal [m]; NaN where the window holds no sample.
    """
    t = np.asarray(t, dtype=np.float64)
    error = np.asarray(error, dtype=np.float64)
    times = np.asarray(reversal_times, dtype=np.float64).reshape(-1)
    lo = np.searchsorted(t, times, side="left")
    hi = np.searchsorted(t, times + window, side="right")
    return np.array(
        [np.max(error[i0:i1]) if i1 > i0 else np.nan for i0, i1 in zip(lo, hi, strict=True)],
        dtype=np.float64,
    )


def contour_metrics(trajectory2d: Trajectory2D, t, points, window: float = 0.05) -> dict:
    """Contour metrics of a 2-D run, SI units (m, s).

    The reversal instants are those of ``trajectory2d.reversal_times(t)``:
    every sign change of the reference velocity of either axis in
    ``(t[0], t[-1])`` (an axis at rest between two moves reverses when it
    starts the other way; simultaneous reversals of both axes count once).

    Parameters
    ----------
    trajectory2d : Trajectory2D
        The desired path (:mod:`servogantry.simulation.paths`).
    t : array_like, shape (n,)
        Sample instants [s]; finite, non-decreasing, n >= 1.
    points : array_like, shape (n, 2)
        Actual positions ``(x, y)`` at ``t`` [m].
    window : float
        Window after each reversal searched for the glitch [s]; > 0
        (default 0.05).

    Returns
    -------
    dict
        ``contour_rms`` and ``contour_max`` [m] of the contour error over
        all samples; ``reversal_peak`` [m], the largest contour error in
        ``[tau, tau + window]`` over all reversal instants ``tau`` (NaN if
        the reference has no reversal); ``reversal_peaks`` (list, [m], one
        per reversal) and ``reversal_times`` (list, [s]).
    """
    t = check_sample_times(t, "contour_metrics")
    points = check_points(points, "contour_metrics")
    if t.size == 0:
        raise ParameterError("contour_metrics: t is empty: at least one sample is needed")
    if points.shape[0] != t.size:
        raise ParameterError(
            f"contour_metrics: points have {points.shape[0]} rows but t has {t.size} samples"
        )
    if not (isinstance(window, int | float) and np.isfinite(window) and window > 0):
        raise ParameterError(
            f"contour_metrics: window = {window!r}: must be a finite number > 0 [s]"
        )
    error = trajectory2d.contour_error(points)
    times = np.asarray(trajectory2d.reversal_times(t), dtype=np.float64)
    peaks = reversal_peaks(t, error, times, float(window))
    return {
        "contour_rms": float(np.sqrt(np.mean(error**2))),
        "contour_max": float(np.max(error)),
        "reversal_peak": float(np.nanmax(peaks)) if np.any(np.isfinite(peaks)) else float("nan"),
        "reversal_peaks": [float(v) for v in peaks],
        "reversal_times": [float(v) for v in times],
    }
