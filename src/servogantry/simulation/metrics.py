"""Tracking metrics of docs/scenarios.md, from a result or accumulated in the loop.

One compiled accumulator (:func:`accumulate_metrics`) serves both the
single run (over its logged signals) and the batch loop (sample by sample,
without a log), so a batch run's metrics equal the single run's exactly.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import HOT
from servogantry.simulation.results import SimulationResult

#: Metric names, in SI units (m, m, m, m, m, V, V/s); see :func:`tracking_metrics`.
METRIC_NAMES = (
    "rms_error",
    "max_error",
    "mean_abs_error",
    "rms_error_steady",
    "max_error_steady",
    "rms_u",
    "u_total_variation_per_s",
)
#: Unit of each metric of :data:`METRIC_NAMES` (SI), as written in ``metrics.json``.
METRIC_UNITS = {
    "rms_error": "m",
    "max_error": "m",
    "mean_abs_error": "m",
    "rms_error_steady": "m",
    "max_error_steady": "m",
    "rms_u": "V",
    "u_total_variation_per_s": "V/s",
}
#: What each metric of :data:`METRIC_NAMES` is, one line each (tables, reports, schema).
METRIC_DESCRIPTIONS = {
    "rms_error": "RMS tracking error e = x1 - yd over the whole run",
    "max_error": "largest |e| over the whole run",
    "mean_abs_error": "mean |e| over the whole run",
    "rms_error_steady": "RMS e over the steady window t >= steady_after",
    "max_error_steady": "largest |e| over the steady window t >= steady_after",
    "rms_u": "RMS of the applied command u",
    "u_total_variation_per_s": "sum |u_k - u_(k-1)| divided by the duration",
}
#: Length of the accumulator array of :func:`accumulate_metrics`: the sums of the metrics
#: (slots 0-7), the settings of the steady window's assessment written by
#: :func:`new_accumulator` (8-10) and its counts (11-15; see :mod:`.assessment`).
ACCUMULATOR_SIZE = 16


def new_accumulator(samples: int = 0, steady_start: int = 0, u_max: float = 0.0) -> np.ndarray:
    """A zeroed accumulator for a run of ``samples`` samples whose steady window starts at
    ``steady_start``, with the command clip ``u_max`` [V] (0: the clip and the thirds of
    the steady window are not counted)."""
    acc = np.zeros(ACCUMULATOR_SIZE)
    if u_max > 0.0:
        acc[8] = clip_level(u_max)
        acc[9], acc[10] = steady_thirds(steady_start, samples)
    return acc


def clip_level(u_max: float) -> float:
    """|u| [V] from which a command counts as at the clip ``u_max`` [V] (rounding spared)."""
    return u_max * (1.0 - 1e-12)


def steady_thirds(steady_start: int, samples: int) -> tuple[int, int]:
    """Sample indices ``(end of the first third, start of the last third)`` of the steady
    window ``steady_start <= k < samples``."""
    third = (samples - steady_start) // 3
    return steady_start + third, samples - third


@nb.njit(**HOT)
def accumulate_metrics(acc, k, e, u, u_prev, steady_start):
    """Add sample ``k`` (error ``e`` [m], command ``u`` [V]) to ``acc``:
    ``[sum e^2, max |e|, sum |e|, sum e^2 (k >= steady_start), n steady,
    sum u^2, sum |u_k - u_(k-1)|, max |e| (k >= steady_start)]``, then, when
    :func:`new_accumulator` set a clip ``acc[8]``, the steady samples at the clip
    ``acc[11]`` and ``sum e^2, n`` of the steady window's first ``acc[12:14]`` and last
    third ``acc[14:16]``."""
    ae = abs(e)
    acc[0] += e * e
    if ae > acc[1]:
        acc[1] = ae
    acc[2] += ae
    if k >= steady_start:
        acc[3] += e * e
        acc[4] += 1.0
        if ae > acc[7]:
            acc[7] = ae
        if acc[8] > 0.0:
            if abs(u) >= acc[8]:
                acc[11] += 1.0
            if k < acc[9]:
                acc[12] += e * e
                acc[13] += 1.0
            elif k >= acc[10]:
                acc[14] += e * e
                acc[15] += 1.0
    acc[5] += u * u
    if k > 0:
        acc[6] += abs(u - u_prev)


@nb.njit(**HOT)
def _accumulate_all(e, u, steady_start, acc):
    for k in range(e.shape[0]):
        accumulate_metrics(acc, k, e[k], u[k], u[k - 1] if k > 0 else 0.0, steady_start)


def finish_metrics(acc: np.ndarray, samples: int, Ts: float) -> dict[str, float]:
    """The metrics of :data:`METRIC_NAMES` from an accumulator over ``samples`` samples."""
    if samples == 0:
        return dict.fromkeys(METRIC_NAMES, math.nan)
    return {
        "rms_error": math.sqrt(acc[0] / samples),
        "max_error": float(acc[1]),
        "mean_abs_error": float(acc[2] / samples),
        "rms_error_steady": math.sqrt(acc[3] / acc[4]) if acc[4] > 0 else math.nan,
        "max_error_steady": float(acc[7]) if acc[4] > 0 else math.nan,
        "rms_u": math.sqrt(acc[5] / samples),
        "u_total_variation_per_s": float(acc[6] / (samples * Ts)),
    }


def steady_start_index(times: np.ndarray, steady_after: float) -> int:
    """Number of samples before the steady window ``t >= steady_after`` [s]."""
    return int(np.count_nonzero(times < steady_after))


def tracking_metrics(result: SimulationResult, steady_after: float = 1.0) -> dict[str, float]:
    """Metrics at the sample instants, SI units (m, V, V/s).

    Parameters
    ----------
    result : SimulationResult
        A run (possibly stopped early: the metrics cover what ran).
    steady_after : float
        Start of the steady-state window [s] (default 1.0).

    Returns
    -------
    dict
        ``rms_error``, ``max_error``, ``mean_abs_error``,
        ``rms_error_steady`` and ``max_error_steady`` (t >= ``steady_after`` s), ``rms_u`` and
        ``u_total_variation_per_s`` (sum |u_k - u_{k-1}| / duration).
        Error is true position minus reference.
    """
    e = np.ascontiguousarray(result["error"])
    u = np.ascontiguousarray(result["command"])
    acc = np.zeros(ACCUMULATOR_SIZE)
    _accumulate_all(e, u, steady_start_index(result.time, steady_after), acc)
    return finish_metrics(acc, e.size, result.params["Ts"])
