"""The signals of the inverse-dynamics fit: filtered, differentiated, selected.

:func:`inverse_signals` turns a record into the samples the equation of
motion is fitted on (:func:`.fit_inverse_dynamics`) and gives the output-error
fit its filtered starting states.
"""

from __future__ import annotations

import math

import numpy as np

from servogantry.identification.data import ExperimentData
from servogantry.identification.fitting.checks import lowpass
from servogantry.identification.fitting.filtered_columns import FilteredColumns
from servogantry.identification.fitting.report import UnusableFitError
from servogantry.identification.fitting.signals import _force
from servogantry.lazy import lazy_module
from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis

signal = lazy_module("scipy.signal")  # imported on first use

__all__ = ["InverseSignals", "inverse_signals"]

#: Friction shapes of the inverse fit.
MODELS = ("stribeck", "coulomb_viscous")


class InverseSignals:
    """The filtered, differentiated and selected signals of one record.

    Attributes: ``time, y, v, a, F`` (arrays of the kept samples, SI),
    ``cutoff_hz``, ``decimate``, ``source`` (``"position"`` or ``"velocity"``),
    ``Ts`` (of the kept samples), ``K`` (spring constant subtracted),
    ``a_noise_var`` (variance of the measurement noise in ``a``), and the
    full-rate filtered ``time_full, y_full, v_full`` (for the starting states of
    the output-error fit).
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _check_options(Ts, mass, model, cutoff_hz, decimate, window, min_speed, context):
    if model not in MODELS:
        raise ParameterError(f"{context}: model = {model!r}: one of {', '.join(MODELS)}")
    if mass is not None and not (
        isinstance(mass, int | float) and math.isfinite(mass) and mass > 0
    ):
        raise ParameterError(f"{context}: mass = {mass!r}: a number > 0 kg, or None to fit it")
    nyq = 0.5 / Ts
    if cutoff_hz is not None and not (isinstance(cutoff_hz, int | float) and 0 < cutoff_hz < nyq):
        raise ParameterError(
            f"{context}: cutoff_hz = {cutoff_hz!r}: between 0 and the Nyquist frequency "
            f"{nyq:g} Hz (exclusive), or None to choose it from the record"
        )
    if decimate is not None and not (isinstance(decimate, int) and decimate >= 1):
        raise ParameterError(f"{context}: decimate = {decimate!r}: an integer >= 1, or None")
    if window is not None:
        ok = (
            isinstance(window, tuple | list)
            and len(window) == 2
            and all(w is None or isinstance(w, int | float) for w in window)
            and (None in window or window[0] < window[1])
        )
        if not ok:
            raise ParameterError(
                f"{context}: window = {window!r}: (start, stop) in s with start < stop "
                "(None: open end)"
            )
    if min_speed is not None and not (isinstance(min_speed, int | float) and min_speed >= 0):
        raise ParameterError(f"{context}: min_speed = {min_speed!r}: a speed >= 0 m/s, or None")


def _auto_cutoff(x: np.ndarray, Ts: float) -> float:
    """Cut-off [Hz] where the spectrum of ``x`` (a velocity) meets its noise floor.

    The highest frequency whose Welch power exceeds 100 times the median power of the
    upper half of the band (the floor), doubled; within [``20 / T``, ``Nyquist / 4``].
    """
    nyq = 0.5 / Ts
    n = x.size
    x = signal.detrend(x)
    f, P = signal.welch(x, fs=1.0 / Ts, nperseg=min(n, 4096))
    floor = float(np.median(P[f > 0.5 * nyq])) if np.any(f > 0.5 * nyq) else 0.0
    above = f[(100.0 * floor < P) & (f > 0)] if floor > 0 else f[f > 0]
    fc = 2.0 * float(above.max()) if above.size else 0.1 * nyq
    lo = min(20.0 / (n * Ts), 0.05 * nyq)
    return float(min(max(fc, lo), 0.25 * nyq))


def _noise_in_acceleration(raw: np.ndarray, fc: float, Ts: float, by_velocity: bool) -> float:
    """Variance [m^2/s^4] of the measurement noise in the fit's acceleration column.

    The white noise level of the measured motion ``raw`` (the position, or the
    velocity column) from its part above half the Nyquist frequency (``raw``
    less its low-pass there; the motion has no content that high), scaled by
    the high-pass's noise gain; propagated through the fit's own chain (the
    low-pass at ``fc``, one or two central differences): ``sigma^2 sum(h^2)``
    of its impulse response ``h``.
    """
    n = raw.size
    edge = int(math.ceil(1.0 / (fc * Ts)))
    length = min(n, 16 * edge + 401) | 1
    if length < 41:
        return 0.0
    unit = np.zeros(length)
    unit[length // 2] = 1.0
    hi = 0.25 / Ts  # half the Nyquist frequency
    gain_hp = float(np.sum((unit - lowpass(unit, hi, Ts)) ** 2))
    hp = raw - lowpass(raw, hi, Ts)
    sigma2 = float(np.mean(hp**2)) / gain_hp
    h = np.gradient(lowpass(unit, fc, Ts)) / Ts
    if not by_velocity:
        h = np.gradient(h) / Ts
    return sigma2 * float(np.sum(h**2))


def _use_velocity(data: ExperimentData) -> bool:
    """The velocity column, not the position, is the measured motion (position derived)."""
    derived = (data.metadata or {}).get("derived") or {}
    return data.velocity is not None and "position" in derived


def inverse_signals(
    data: ExperimentData,
    axis: Axis | None,
    *,
    cutoff_hz: float | None = None,
    decimate: int | None = None,
    min_speed: float | None = None,
    presliding_distance: float = 5e-5,
    filter_columns: bool = False,
    window: tuple[float | None, float | None] | None = None,
    context: str = "inverse-dynamics fit",
) -> InverseSignals:
    """Filter, differentiate, select and decimate a record for the inverse fit.

    Zero-phase Butterworth low-pass (order 4, ``sosfiltfilt``) of the position
    (or of the velocity column when the position was derived from it), of the
    force and of the command (re-centred half a sample: zero-order hold); central
    differences for velocity and acceleration; the edges (one filter time constant
    ``1 / cutoff``) dropped; samples slower than ``min_speed`` (default 1 % of the
    99th percentile of the speed) or within ``presliding_distance`` after a
    reversal (not on the steady-state friction curve) left out; every
    ``decimate``-th sample kept (default: five samples per cut-off period).

    ``filter_columns``: the friction columns are computed from the unfiltered
    velocity and low-passed by the same filter as the force
    (:class:`.FilteredColumns`), and the reversal zone is not widened by the
    filter's support. ``window``: only samples with ``start <= t < stop`` are
    kept; the filter runs over the whole record (no edges lost inside it).
    """
    Ts = data.Ts
    by_velocity = _use_velocity(data)
    raw_v = data.velocity if by_velocity else np.gradient(data.position) / Ts
    fc = float(cutoff_hz) if cutoff_hz is not None else _auto_cutoff(raw_v, Ts)
    if by_velocity:
        v = lowpass(data.velocity, fc, Ts)
        y = data.position[0] + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * Ts)))
    else:
        y = lowpass(data.position, fc, Ts)
        v = np.gradient(y) / Ts
    a = np.gradient(v) / Ts
    axis_ = axis or Axis()
    F = lowpass(_force(data, axis_), fc, Ts)
    if data.force is None:  # a held command acts half a sample late
        F = np.r_[F[0], 0.5 * (F[1:] + F[:-1])]
    K = axis.K if axis is not None else 0.0
    F = F - K * y
    n = y.size
    edge = int(math.ceil(1.0 / (fc * Ts)))
    if n <= 2 * edge + 20:
        raise UnusableFitError(
            f"{context}: {n} samples are too few for the cut-off {fc:.3g} Hz (the filter's "
            f"edges take {edge} samples at each end); a longer record or a higher cutoff_hz"
        )
    speed = np.abs(v)
    if min_speed is None:
        min_speed = 0.01 * float(np.percentile(speed[edge:-edge], 99))
    keep = np.zeros(n, dtype=bool)
    keep[edge:-edge] = True
    keep &= speed >= min_speed
    sgn = np.sign(v)
    flips = np.flatnonzero(np.diff(sgn) != 0) + 1
    for start, end in zip(flips, np.r_[flips[1:], n], strict=True):
        travelled = np.abs(y[start:end] - y[start])
        inside = np.flatnonzero(travelled >= presliding_distance)
        # the zone, widened by the filter's support (a filtered sign jump reaches that far)
        stop = start + (inside[0] if inside.size else end - start)
        widen = 0 if filter_columns else edge
        keep[max(start - widen, 0) : stop + widen] = False
    if window is not None:
        lo, hi = window
        keep &= (data.time >= (-math.inf if lo is None else lo - 1e-9 * abs(lo))) & (
            data.time < (math.inf if hi is None else hi)
        )
    d = decimate if decimate is not None else max(1, int(1.0 / (5.0 * fc * Ts)))
    grid = np.zeros(n, dtype=bool)
    grid[::d] = True
    idx = np.flatnonzero(keep & grid)
    raw = data.velocity if by_velocity else data.position
    return InverseSignals(
        a_noise_var=_noise_in_acceleration(np.asarray(raw, dtype=float), fc, Ts, by_velocity),
        time=data.time[idx],
        y=y[idx],
        v=v[idx],
        a=a[idx],
        F=F[idx],
        cutoff_hz=fc,
        decimate=d,
        source="velocity" if by_velocity else "position",
        Ts=Ts,
        K=K,
        min_speed=float(min_speed),
        index=idx,
        time_full=data.time,
        y_full=y,
        v_full=v,
        F_full=F + K * y,
        columns=FilteredColumns(raw_v, idx, fc, Ts) if filter_columns else None,
    )
