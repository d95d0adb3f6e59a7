"""Motion metrics from a logged run: per-move settling and overshoot, standstill jitter,
moving statistics and the cumulative power spectrum of the error (docs/scenarios.md).

They need the trace and the reference's moves, so unlike :mod:`.metrics` they are not
accumulated in the batch loop. The error is ``e = x1 - yd`` [m] at the sample instants.

Definitions (SI units):

- a move runs from ``start`` to ``end`` [s], where the reference reaches its ``target``;
  it is judged until the next move starts (or the run ends);
- settling band [m]: ``max(settle_fraction * |target - from|, settle_floor)``, by default
  0.01 % of the move or 10 encoder counts, whichever is larger (1 µm for the built-in
  10 mm move and 0.1 µm encoder; the classical 2 % band would be 200 µm, which every
  controller here is within throughout);
- settling time [s]: from ``end`` to the first sample after which ``|x1 - target|`` stays
  within the band until the next move (0: never left it; NaN: still outside at the last
  sample);
- overshoot [m]: the largest excursion of ``x1`` past ``target`` in the direction of the
  move, from ``start`` until the next move (0: none); also in % of the move distance;
- standstill jitter [m]: RMS ``e`` over the samples where the reference holds, in the steady
  window ``t >= steady_after``, leaving out each move's settling (and the holds after a move
  that does not settle);
- moving mean and standard deviation [m]: of ``e`` over a trailing window of
  ``round(window / Ts)`` samples (population std); reported as the largest ``|mean|`` and
  std over the windows lying wholly in the steady window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import Field

from servogantry.models.base import Params
from servogantry.simulation.metrics import steady_start_index
from servogantry.simulation.results import SimulationResult

#: Default moving-statistics window [s].
MOVING_WINDOW = 0.01
#: Default settling band, as a fraction of the move distance [-].
SETTLE_FRACTION = 1e-4
#: Default floor of the settling band, in encoder counts [-].
SETTLE_COUNTS = 10


class MotionSettings(Params):
    """How a run's motion metrics are taken (scenario key ``motion``).

    Parameters
    ----------
    moving_window : float
        Window of the moving mean and standard deviation of ``e`` [s]; > 0.
    settle_fraction : float
        Settling band as a fraction of the move distance [-]; in [0, 1).
    settle_floor : float or None
        Smallest settling band [m]; >= 0. None: ``SETTLE_COUNTS`` encoder counts.
    """

    moving_window: float = Field(MOVING_WINDOW, gt=0, le=1e3, description="moving window [s]")
    settle_fraction: float = Field(SETTLE_FRACTION, ge=0, lt=1, description="band / move [-]")
    settle_floor: float | None = Field(None, ge=0, description="smallest band [m]")


#: Scalar motion metrics written beside :data:`~.metrics.METRIC_NAMES` in metrics.json.
MOTION_METRIC_NAMES = (
    "settling_time_max",
    "overshoot_max",
    "overshoot_max_percent",
    "standstill_jitter",
    "moving_mean_max",
    "moving_std_max",
)
#: Unit of each metric of :data:`MOTION_METRIC_NAMES`.
MOTION_METRIC_UNITS = {
    "settling_time_max": "s",
    "overshoot_max": "m",
    "overshoot_max_percent": "%",
    "standstill_jitter": "m",
    "moving_mean_max": "m",
    "moving_std_max": "m",
}
#: One line each (report, schema); null in metrics.json where undefined (no move, no hold).
MOTION_METRIC_DESCRIPTIONS = {
    "settling_time_max": "longest settling time of the moves (into the settling band, from "
    "the end of the reference's move)",
    "overshoot_max": "largest overshoot of a move past its target",
    "overshoot_max_percent": "largest overshoot of a move, in % of its distance",
    "standstill_jitter": "RMS e while the reference holds, after settling, t >= steady_after",
    "moving_mean_max": "largest |moving mean of e| over the steady window",
    "moving_std_max": "largest moving standard deviation of e over the steady window",
}
#: Keys of each move in :func:`move_metrics` (units: s, s, m, m, m, s, m, %).
MOVE_KEYS = ("start", "end", "from", "to", "band", "settling_time", "overshoot",
             "overshoot_percent")  # fmt: skip


def _moves_of(trajectory) -> tuple[list, list]:
    """``(moves, holds)`` of a trajectory (none for references without set-points)."""
    if trajectory is None or not hasattr(trajectory, "moves"):
        return [], []
    return list(trajectory.moves()), list(trajectory.holds())


def default_settle_floor(result: SimulationResult) -> float:
    """:data:`SETTLE_COUNTS` encoder counts [m] (0 when the run has no sensor parameters)."""
    sensor = result.params.get("sensor") or {}
    return SETTLE_COUNTS * float(sensor.get("resolution", 0.0))


def move_metrics(
    result: SimulationResult,
    moves: Sequence[tuple[float, float, float, float]],
    settle_fraction: float = SETTLE_FRACTION,
    settle_floor: float | None = None,
) -> list[dict[str, float]]:
    """Settling time and overshoot of each move (definitions: the module's docstring).

    Parameters
    ----------
    result : SimulationResult
    moves : sequence of (start [s], end [s], from [m], to [m])
        E.g. ``PointToPoint.moves()``, in time order.
    settle_fraction : float
        Settling band as a fraction of the move distance [-].
    settle_floor : float, optional
        Smallest band [m] (default :func:`default_settle_floor`).

    Returns
    -------
    list of dict
        One per move, keys :data:`MOVE_KEYS`.
    """
    floor = default_settle_floor(result) if settle_floor is None else settle_floor
    t = result.time
    x = result["reference"] + result["error"]
    out = []
    for i, (start, end, p0, p1) in enumerate(moves):
        stop = moves[i + 1][0] if i + 1 < len(moves) else math.inf
        distance = abs(p1 - p0)
        band = max(settle_fraction * distance, floor)
        after = (t >= end) & (t < stop)
        outside = np.flatnonzero(np.abs(x[after] - p1) > band)
        tk = t[after]
        if tk.size == 0 or (outside.size and outside[-1] == tk.size - 1):
            settling = math.nan
        else:
            settling = float(tk[outside[-1] + 1] - end) if outside.size else 0.0
        during = (t >= start) & (t < stop)
        past = np.sign(p1 - p0) * (x[during] - p1)
        over = max(float(past.max()), 0.0) if past.size and p1 != p0 else math.nan
        percent = 100.0 * over / distance if distance > 0 else math.nan
        out.append(dict(zip(MOVE_KEYS, (start, end, p0, p1, band, settling, over, percent),
                            strict=True)))  # fmt: skip
    return out


def moving_statistics(
    result: SimulationResult, window: float = MOVING_WINDOW
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moving mean and standard deviation of ``e`` over a trailing ``window`` [s].

    Returns
    -------
    time, mean, std : ndarray, shape (n,)
        [s, m, m]; sample ``k`` covers samples ``k - N + 1 .. k``, ``N = round(window / Ts)``
        (>= 1); NaN for ``k < N - 1``. Population standard deviation (ddof 0).
    """
    if not window > 0:
        raise ValueError(f"window = {window!r}: must be > 0 [s]")
    n = max(1, round(window / result.params["Ts"]))
    e = np.asarray(result["error"], dtype=np.float64)
    mean = np.full(e.size, np.nan)
    std = np.full(e.size, np.nan)
    if e.size >= n:
        # window sums from cumulative sums of e - c (c: e's mean, so that the sums stay
        # small and their differences keep their digits)
        c = float(e.mean())
        s1 = np.concatenate([[0.0], np.cumsum(e - c)])
        s2 = np.concatenate([[0.0], np.cumsum((e - c) ** 2)])
        m1 = (s1[n:] - s1[:-n]) / n
        mean[n - 1 :] = m1 + c
        std[n - 1 :] = np.sqrt(np.maximum((s2[n:] - s2[:-n]) / n - m1**2, 0.0))
    return result.time, mean, std


def cumulative_spectrum(
    result: SimulationResult, steady_after: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative power spectrum of ``e`` over the steady window ``t >= steady_after`` [s].

    Periodogram (boxcar window, no detrending), so by Parseval the last value is the RMS
    of ``e`` over the window (``rms_error_steady``).

    Returns
    -------
    frequency, rms : ndarray
        [Hz] from 0 to the Nyquist frequency; cumulative RMS [m] of ``e`` up to each.
    """
    e = np.asarray(result["error"][steady_start_index(result.time, steady_after) :])
    n = e.size
    if n < 2:
        return np.zeros(0), np.zeros(0)
    Ts = result.params["Ts"]
    # one-sided periodogram (scipy.signal.periodogram's, boxcar, no detrending) by the FFT
    # alone: scipy.signal costs a second to import, more than the spectrum itself
    psd = np.abs(np.fft.rfft(e)) ** 2 * (2.0 * Ts / n)
    psd[0] /= 2.0
    if n % 2 == 0:
        psd[-1] /= 2.0
    f = np.fft.rfftfreq(n, Ts)
    return f, np.sqrt(np.cumsum(psd) * (f[1] - f[0]))


def motion_metrics(
    result: SimulationResult,
    trajectory=None,
    steady_after: float = 1.0,
    window: float = MOVING_WINDOW,
    settle_fraction: float = SETTLE_FRACTION,
    settle_floor: float | None = None,
) -> tuple[dict[str, float], list[dict[str, float]]]:
    """The metrics of :data:`MOTION_METRIC_NAMES` and :func:`move_metrics` of a run.

    Parameters
    ----------
    result : SimulationResult
    trajectory : Trajectory, optional
        The run's reference; its ``moves()`` and ``holds()`` (``PointToPoint``, ``Hold``)
        give the moves and the holds; other references have neither (their settling,
        overshoot and jitter are NaN).
    steady_after : float
        Start of the steady window [s].
    window : float
        Moving-statistics window [s].
    settle_fraction, settle_floor
        Settling band (:func:`move_metrics`) [-, m].

    Returns
    -------
    metrics : dict
        :data:`MOTION_METRIC_NAMES`, units :data:`MOTION_METRIC_UNITS`.
    moves : list of dict
        One per move (:func:`move_metrics`).
    """
    moves, holds = _moves_of(trajectory)
    per_move = move_metrics(result, moves, settle_fraction, settle_floor)
    t, e = result.time, result["error"]
    standstill = np.zeros(t.size, dtype=bool)
    settled_at = {m["end"]: m["end"] + m["settling_time"] for m in per_move}
    for start, end, _ in holds:
        start = settled_at.get(start, start)  # a hold after a move: once settled (NaN: never)
        if not math.isnan(start):
            standstill |= (t >= start) & (t < end)
    standstill &= t >= steady_after
    k0 = steady_start_index(t, steady_after)
    _, mean, std = moving_statistics(result, window)
    n = max(1, round(window / result.params["Ts"]))
    steady = slice(k0 + n - 1, None)  # windows wholly in the steady window
    settling = np.array([m["settling_time"] for m in per_move])
    metrics = {  # one move that never settles makes settling_time_max NaN
        "settling_time_max": float(settling.max()) if settling.size else math.nan,
        "overshoot_max": _max(m["overshoot"] for m in per_move),
        "overshoot_max_percent": _max(m["overshoot_percent"] for m in per_move),
        "standstill_jitter": math.sqrt(np.mean(e[standstill] ** 2)) if standstill.any()
        else math.nan,
        "moving_mean_max": _max(np.abs(mean[steady])),
        "moving_std_max": _max(std[steady]),
    }  # fmt: skip
    return metrics, per_move


def _max(values) -> float:
    """Largest of the non-NaN ``values`` (NaN when there is none)."""
    values = np.fromiter(values, dtype=np.float64)
    values = values[~np.isnan(values)]
    return float(values.max()) if values.size else math.nan
