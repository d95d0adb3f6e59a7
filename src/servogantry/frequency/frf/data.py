"""The FRF of a measured log: time, command ``u``, position ``y`` and, for the loop,
the excitation ``r`` that was added at the plant input.

The log is cut into whole periods of the excitation from its first sample
(a trailing part period is dropped); the first ``transient_periods`` are
dropped, the rest averaged (:mod:`~servogantry.frequency.frf.estimate`).
The period is given, or detected from ``r`` (the shortest lag at which it
repeats). The tones are the bins where ``|R|`` exceeds ``tone_threshold``
times its largest tone; without ``r`` the bins where the averaged command
stands 40 dB above its median bin (a sparse multisine), and only the plant
``P = Y / U`` is estimated.

The command is checked for an oscillation of its own
(:func:`~servogantry.frequency.frf.stability.detect_oscillation`): an
unstable loop is a warning, and its margins are not given. With the
encoder's step ``resolution`` the lines its quantisation limits are flagged
(:mod:`~servogantry.frequency.frf.quantisation`; the log's own noise is not
known and not counted).
"""

from __future__ import annotations

import numpy as np

from servogantry.frequency.frf.estimate import detect_period, estimate_periodic, period_spectra
from servogantry.frequency.frf.quantisation import quantisation_floor
from servogantry.frequency.frf.result import FrfResult
from servogantry.frequency.frf.stability import detect_oscillation, instability_warning
from servogantry.models.base import ParameterError
from servogantry.simulation.results import package_version

__all__ = ["frf_from_log"]

#: Relative deviation of a sample interval from the median allowed in ``time``.
UNIFORM_TOLERANCE = 1e-3
#: Without ``r``: a tone stands this many times (amplitude) above the median bin of U.
COMMAND_TONE_RATIO = 100.0


def _column(values, name: str, n: int | None, source: str) -> np.ndarray:
    try:
        x = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{source}: column {name!r} must hold numbers") from None
    if x.ndim != 1 or (n is not None and x.size != n):
        raise ParameterError(
            f"{source}: column {name!r} must be 1-D with {n} samples, got shape {x.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ParameterError(f"{source}: column {name!r} row {int(bad[0])}: not a finite number")
    return x


def _sample_time(t: np.ndarray, source: str) -> float:
    if t.size < 16:
        raise ParameterError(f"{source}: {t.size} samples; an FRF needs whole periods of many")
    dt = np.diff(t)
    Ts = float(np.median(dt))
    if not Ts > 0:
        raise ParameterError(f"{source}: column 'time' must increase")
    worst = int(np.argmax(np.abs(dt - Ts)))
    if abs(dt[worst] - Ts) > UNIFORM_TOLERANCE * Ts:
        raise ParameterError(
            f"{source}: column 'time' is not uniformly sampled: rows {worst} to {worst + 1} "
            f"are {dt[worst]:.6g} s apart, the median interval is {Ts:.6g} s"
        )
    return Ts


def frf_from_log(
    time,
    command,
    position,
    excitation=None,
    *,
    period: float | None = None,
    transient_periods: int = 1,
    tone_threshold: float = 1e-4,
    resolution: float | None = None,
    source: str = "log",
) -> FrfResult:
    """Estimate the FRF of a log (module docstring).

    Parameters
    ----------
    time : array_like
        Sample instants [s], uniformly spaced.
    command : array_like
        Applied command ``u`` [V] (excitation included).
    position : array_like
        Encoder position ``y`` [m].
    excitation : array_like, optional
        The excitation ``r`` [V] added at the plant input; needed for ``S``,
        ``L``, ``T`` and the margins.
    period : float, optional
        Excitation period [s]; a whole number of samples. Default: detected from ``r``.
    transient_periods : int
        Whole periods dropped first; >= 0. Default 1.
    tone_threshold : float
        Tones: bins where ``|R|`` exceeds this fraction of its largest; in (0, 1).
    resolution : float, optional
        The encoder's step [m]; > 0. Given: the lines its quantisation limits are
        flagged. Default: not known, no flags.
    source : str
        Name of the log in messages.

    Returns
    -------
    FrfResult
    """
    t = _column(time, "time", None, source)
    n_all = t.size
    u = _column(command, "command", n_all, source)
    y = _column(position, "position", n_all, source)
    r = None if excitation is None else _column(excitation, "excitation", n_all, source)
    Ts = _sample_time(t, source)
    if isinstance(transient_periods, bool) or not (
        isinstance(transient_periods, int) and transient_periods >= 0
    ):
        raise ParameterError(f"transient_periods = {transient_periods!r}: an integer >= 0")
    if not 0 < tone_threshold < 1:
        raise ParameterError(f"tone_threshold = {tone_threshold!r}: must be in (0, 1)")
    if resolution is not None and not (
        isinstance(resolution, int | float)
        and not isinstance(resolution, bool)
        and np.isfinite(resolution)
        and resolution > 0
    ):
        raise ParameterError(
            f"resolution (--resolution) = {resolution!r}: the encoder's step, a number > 0 [m]"
        )
    if period is not None:
        if isinstance(period, bool) or not isinstance(period, int | float):
            raise ParameterError(f"period (--period) = {period!r}: a number of seconds > 0")
        if not (np.isfinite(period) and period > 0):
            raise ParameterError(f"period (--period) = {period!r}: must be > 0 [s]")
        n = round(period / Ts)
        if n < 8 or abs(period / Ts - n) > 0.01:
            raise ParameterError(
                f"period (--period) = {period:g} s is not a whole number (>= 8) of samples "
                f"of Ts = {Ts:.6g} s"
            )
    elif r is not None:
        n = detect_period(r, min_samples=8)
    else:
        raise ParameterError(
            f"{source}: without an excitation column the period must be given (--period)"
        )
    periods = n_all // n - transient_periods
    if periods < 2:
        raise ParameterError(
            f"{source}: {n_all} samples hold {n_all // n} whole periods of {n} samples; "
            f"{transient_periods} are dropped as transient and at least 2 must remain"
        )
    inner = np.arange(1, (n - 1) // 2 + 1)
    if r is not None:
        amp = np.abs(period_spectra(r, n, transient_periods, periods).mean(axis=0))[inner]
        bins = inner[amp > tone_threshold * amp.max()]
    else:
        amp = np.abs(period_spectra(u, n, transient_periods, periods).mean(axis=0))[inner]
        bins = inner[amp > COMMAND_TONE_RATIO * np.median(amp)]
    if bins.size == 0:
        raise ParameterError(f"{source}: no excited tone found (is the excitation periodic?)")
    power = np.abs(period_spectra(u, n, transient_periods, periods).mean(axis=0))[bins]
    if not np.all(power > 0.0):
        raise ParameterError(
            f"{source}: the command column has no power at {int(np.sum(power <= 0))} of the "
            f"{bins.size} excited tones: is it the applied command u, excitation included "
            "(--columns command=...)?"
        )
    est = estimate_periodic(u, y, r, n, Ts, bins, transient_periods, periods)
    osc = detect_oscillation(u, n, transient_periods, periods, Ts)
    warn = [instability_warning(osc, simulated=False)] if osc.unstable else []
    quant = None
    if resolution is not None:
        quant = quantisation_floor(y, n, transient_periods, periods, float(resolution))
    context = {
        "source": source,
        "controller": None,
        "regime": None,
        "Ts": Ts,
        "amplitude": None if r is None else float(np.max(np.abs(r))),
        "period": n * Ts,
        "period_detected": period is None,
        "periods": periods,
        "transient_periods": transient_periods,
        "f_min": float(est.frequencies_hz[0]),
        "f_max": float(est.frequencies_hz[-1]),
        "tones": int(bins.size),
        "report_loop": r is not None,
        "package_version": package_version(),
    }
    return FrfResult.build(est, Ts, context, warn, oscillation=osc, quantisation=quant)
