"""Inverse-dynamics least squares: mass, offset and friction curve from any motion.

The standard method of robot and machine-tool identification: the measured
signals are low-passed without phase shift, differentiated by central
differences, decimated, and the equation of motion

``F - K y = M a + f(v) + F0``

is fitted sample by sample, with the friction curve ``f`` (Stribeck, or
Coulomb + viscous; one set of levels per direction when asymmetric)

``f(v) = Fc + (Fs - Fc) exp(-(v/vs)^2) + viscous v``           (v > 0)
``f(v) = -(Fc_neg + (Fs_neg - Fc_neg) exp(-(v/vs)^2)) + viscous_neg v``  (v < 0)

Given ``vs`` every other parameter enters linearly (variable projection: a grid
over ``vs`` with the rest solved by linear least squares, then a joint search
from the best point for the intervals). It works on accelerating sweeps in one
direction and on closed-loop records alike; which parameters such a record
determines, the report says (:mod:`.least_squares`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

from servogantry.identification.data import ExperimentData
from servogantry.identification.fitting.checks import (
    goodness_of_fit,
    lowpass,
    noise_level,
    split_check,
)
from servogantry.identification.fitting.filtered_columns import FilteredColumns, filtered_design
from servogantry.identification.fitting.least_squares import _robust_scale, least_squares_fit
from servogantry.identification.fitting.report import (
    Estimate,
    FitReport,
    UnusableFitError,
    _outcome,
    _warn,
)
from servogantry.identification.fitting.signals import _check_signals, _force
from servogantry.identification.fitting.starts import UNITS, resolve_start
from servogantry.lazy import lazy_module
from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis

signal = lazy_module("scipy.signal")  # imported on first use

__all__ = ["InverseSignals", "fit_inverse_dynamics", "inverse_signals"]

#: Friction shapes of the inverse fit.
MODELS = ("stribeck", "coulomb_viscous")
#: Parameters physical only when >= 0.
NONNEGATIVE = ("M", "Fc", "Fs", "viscous", "Fc_neg", "Fs_neg", "viscous_neg")
#: Fewest samples in the fit per parameter.
MIN_SAMPLES_PER_PARAMETER = 10


class InverseSignals:
    """The filtered, differentiated and selected signals of one record.

    Attributes: ``time, y, v, a, F`` (arrays of the kept samples, SI),
    ``cutoff_hz``, ``decimate``, ``source`` (``"position"`` or ``"velocity"``),
    ``Ts`` (of the kept samples), ``K`` (spring constant subtracted), and the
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
    return InverseSignals(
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


def _names(model: str, asymmetric: bool, offset: bool, fit_mass: bool) -> list[str]:
    names = ["M"] if fit_mass else []
    per = ["Fc", "Fs", "viscous"] if model == "stribeck" else ["Fc", "viscous"]
    names += per
    if asymmetric:
        names += [f"{n}_neg" for n in per]
    if offset:
        names.append("F0")
    return names


def _design(names: list[str], v: np.ndarray, a: np.ndarray, vs: float, columns=None) -> np.ndarray:
    """Columns of the linear parameters (all but ``vs``) at ``vs``.

    With ``columns`` (:class:`.FilteredColumns`) the friction columns are the
    filtered ones of the unfiltered velocity; ``a`` gives ``M``. The offset's
    column is then the filtered indicator of motion, the sum of the levels'
    columns: the record determines ``F0`` exactly as far as the levels leave it
    free (not through the filter's transients at a start).
    """
    if columns is not None:
        return filtered_design(names, a, vs, columns)
    pos = (v > 0).astype(np.float64)
    neg = (v < 0).astype(np.float64)
    sym = not any(n.endswith("_neg") for n in names)
    e = np.exp(-((v / vs) ** 2)) if vs > 0 else np.zeros_like(v)
    stribeck = "Fs" in names or "Fs_neg" in names
    one_minus = (1.0 - e) if stribeck else np.ones_like(v)
    cols = {
        "M": a,
        "Fc": one_minus * (np.sign(v) if sym else pos),
        "Fs": e * (np.sign(v) if sym else pos),
        "viscous": v if sym else v * pos,
        "Fc_neg": -one_minus * neg,
        "Fs_neg": -e * neg,
        "viscous_neg": v * neg,
        "F0": np.ones_like(v),
    }
    return np.column_stack([cols[n] for n in names if n != "vs"])


def _vs_grid_start(names, v, a, rhs, columns=None):
    """Best ``vs`` on a log grid with the linear parameters solved (variable projection)."""
    speed = np.abs(v)
    lin = [n for n in names if n != "vs"]
    if "Fs" not in names:
        theta, *_ = np.linalg.lstsq(_design(lin, v, a, 1.0, columns), rhs, rcond=None)
        return dict(zip(lin, map(float, theta), strict=True))
    best = (math.inf, None, None)
    lo, hi = max(float(speed.min()), 1e-9), float(speed.max())
    for vs in np.geomspace(lo / 3.0, hi, 80):
        X = _design(lin, v, a, vs, columns)
        theta, *_ = np.linalg.lstsq(X, rhs, rcond=None)
        cost = float(np.sum((X @ theta - rhs) ** 2))
        if cost < best[0]:
            best = (cost, vs, theta)
    _, vs, theta = best
    out = dict(zip(lin, map(float, theta), strict=True))
    out["vs"] = float(vs)
    return out


def _fit(names, sig, rhs, start, *, hints, context, loss, quiet=False):
    """``least_squares_fit`` of the inverse model on the selected samples."""
    lin = [n for n in names if n != "vs"]
    fixed_vs = start.get("vs") if "vs" not in names else None

    def residuals(p):
        vs = p.get("vs", fixed_vs or 1.0)
        theta = np.array([p[n] for n in lin])
        return _design(lin, sig.v, sig.a, vs, sig.columns) @ theta - rhs

    x0 = {n: start[n] for n in names}
    base = residuals(x0)
    scale = _robust_scale(base)
    kwargs = dict(
        units={n: UNITS[n] for n in names},
        positive=("vs",) if "vs" in names else (),
        bounds={"vs": (1e-3 * float(np.abs(sig.v).min() + 1e-12), 1e2 * float(np.abs(sig.v).max()))}
        if "vs" in names
        else None,
        loss=loss,
        f_scale=3.0 * scale,
        correlated=True,
        residual_scale=scale,
        nonnegative=NONNEGATIVE,
        signed=("F0",),
        hints=hints,
        context=context,
    )
    if quiet:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return (*least_squares_fit(residuals, x0, **kwargs), residuals)
    return (*least_squares_fit(residuals, x0, **kwargs), residuals)


def fit_inverse_dynamics(
    data: ExperimentData,
    *,
    axis: Axis | None = None,
    mass: float | None = None,
    model: str = "stribeck",
    asymmetric: bool = True,
    offset: bool = True,
    cutoff_hz: float | None = None,
    decimate: int | None = None,
    window: tuple[float | None, float | None] | None = None,
    min_speed: float | None = None,
    presliding_distance: float = 5e-5,
    split: bool = True,
    loss: str = "linear",
    start: object = None,
    filter_columns: bool = False,
) -> FitReport:
    """Fit mass, offset and friction curve by inverse dynamics.

    ``F - K y = M a + f(v) + F0`` (module docstring) on the zero-phase
    low-passed, centrally differentiated and decimated record
    (:func:`inverse_signals`); ``F`` is the measured force column, else
    ``K_F K_u u`` of ``axis``. The viscous coefficients are the total ones
    (eq. (1)'s ``C`` plus the friction's ``sigma2``); the parameter file's
    friction gets ``viscous - C`` (``C`` of ``axis``; without ``axis`` the axis'
    ``C`` and ``K`` are written as 0, the whole viscous term in the friction).

    After the fit the checks of :mod:`.checks` run: the fit repeated on each
    half of the record and (both directions moved) on each direction, with
    ``vs`` fixed; a parameter whose estimates disagree is UNRELIABLE. A
    residual RMS well above the force noise (its part above the cut-off, scaled
    to the fit's band) gives a warning. A significantly negative mass or friction
    level is a problem: the report is not usable.

    Parameters
    ----------
    data : ExperimentData
        Any record with motion: accelerating sweeps, traverses, closed-loop logs.
    axis : Axis, optional
        ``K_F K_u`` (a command-only record), ``K`` (spring force subtracted),
        ``C`` (split of the viscous term). Default: ``Axis()`` gains, ``K = 0``.
    mass : float, optional
        Moving mass [kg] taken as known; default None: fitted jointly.
    model : str
        ``"stribeck"`` (``Fc, Fs, vs, viscous``) or ``"coulomb_viscous"``.
    asymmetric : bool
        One set of levels per direction (``*_neg`` for v < 0).
    offset : bool
        Fit the constant force ``F0`` [N] (load-cell zero, gravity, cable).
    cutoff_hz : float, optional
        Low-pass cut-off [Hz], ``0 < cutoff_hz < Nyquist``; default from the
        record (where the velocity spectrum meets its noise floor), stated in
        ``details``.
    decimate : int, optional
        Keep every n-th sample; >= 1; default five samples per cut-off period.
    window : (float or None, float or None), optional
        Fit only the samples with ``start <= t < stop`` [s]; the filter runs over
        the whole record, so a window loses no filter edges.
    min_speed : float, optional
        Slowest speed fitted [m/s]; >= 0; default 1 % of the 99th percentile.
    presliding_distance : float
        Travel after each reversal left out [m]; >= 0.
    split : bool
        Run the split check.
    loss : str
        ``least_squares`` loss.
    start : parameter file, mapping, ``NAME=VALUE,...`` or FitReport, optional
        A further start of the joint search (:func:`.resolve_start`), beside the
        variable-projection grid; the lower cost wins.
    filter_columns : bool
        Consistent filtering: regress the filtered ``F - M a`` on the
        *filtered* friction columns of the unfiltered velocity (``sign(v)``,
        ``sign(v) exp(-(v/vs)^2)``, ``v``), not on ``f(filtered v)``. A force
        jump at a start or reversal is smeared by the filter over about
        ``1 / cutoff``; evaluated at the filtered velocity, the smear is read
        as friction at higher speeds. Off by default: the friction of the
        filtered velocity, with the reversal zone widened by the filter's
        support (on closed-loop records with many reversals the two agree).

    Returns
    -------
    FitReport
        Experiment ``"inverse"``; estimates ``M`` (when fitted), ``Fc, Fs, vs,
        viscous`` (+ ``Fc_neg, Fs_neg, viscous_neg`` when asymmetric), ``F0``.

    Raises
    ------
    UnusableFitError
        Too few moving samples to fit.
    """
    context = "inverse-dynamics fit"
    _check_signals(data, context)
    _check_options(data.Ts, mass, model, cutoff_hz, decimate, window, min_speed, context)
    if not presliding_distance >= 0:
        raise ParameterError(f"{context}: presliding_distance = {presliding_distance!r}: >= 0 m")
    sig = inverse_signals(
        data, axis, cutoff_hz=cutoff_hz, decimate=decimate, min_speed=min_speed,
        presliding_distance=presliding_distance, filter_columns=filter_columns,
        window=window, context=context,
    )  # fmt: skip
    names = _names(model, asymmetric, offset, mass is None)
    if model == "stribeck":
        names.insert(names.index("Fs") + 1, "vs")
    rhs = sig.F - (mass * sig.a if mass is not None else 0.0)
    n_pos, n_neg = int(np.sum(sig.v > 0)), int(np.sum(sig.v < 0))
    need = MIN_SAMPLES_PER_PARAMETER * len(names)
    if sig.v.size < need:
        raise UnusableFitError(
            f"{context}: {sig.v.size} usable moving samples (faster than {sig.min_speed:.3g} m/s, "
            f"away from reversals, decimated by {sig.decimate}); {need} needed for "
            f"{len(names)} parameters: record more motion, or lower min_speed / decimate"
        )
    msgs: list[str] = []
    hints: dict[str, str] = {}
    if min(n_pos, n_neg) == 0:
        one = "one direction only"
        hints = {"F0": one, "Fc": one, "Fc_neg": one, "Fs": one, "Fs_neg": one}
        msg = (
            f"{context}: the record moves in one direction only ({'v > 0' if n_pos else 'v < 0'}):"
            " the offset F0 and the Coulomb level cannot be told apart, and the other "
            "direction's levels are not measured"
        )
        _warn(msgs, msg)
        # the unmeasured direction's columns are all zero: leave them out
        if asymmetric:
            names = [n for n in names if not (n.endswith("_neg") if n_pos else
                                              n in ("Fc", "Fs", "viscous"))]  # fmt: skip
    if asymmetric and offset and n_pos and n_neg:
        both = "with levels per direction and an offset only Fc + F0 and Fc_neg - F0 are measured"
        hints.update({"F0": both, "Fc": both, "Fc_neg": both, "Fs": both, "Fs_neg": both})
    hints.setdefault("M", "the acceleration does not vary independently of the speed")
    grid = _vs_grid_start(names, sig.v, sig.a, rhs, sig.columns)
    starts = [grid]
    given = resolve_start(start, data, axis, f"{context}: start") if start != "inverse" else None
    if given:
        alt = {**grid, **{k: v for k, v in given.items() if k in grid}}
        if alt.get("vs", 1.0) > 0:
            starts.append(alt)
    best = None
    for x0 in starts:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fit = _fit(names, sig, rhs, x0, hints=hints, context=context, loss=loss)
        if best is None or fit[2].cost < best[0][2].cost:
            best = (fit, caught)
    (est, warn_msgs, res, residuals), caught = best
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    if any(math.isinf(e.stderr) and not math.isfinite(e.low) for e in est.values()):
        # a flat direction: the search wanders along it; the minimum-norm solution of the
        # linear part at the fitted vs is the convention reported (it fits equally well)
        lin = [n for n in names if n != "vs"]
        X = _design(lin, sig.v, sig.a, est["vs"].value if "vs" in est else 1.0, sig.columns)
        theta, *_ = np.linalg.lstsq(X, rhs, rcond=None)
        for n, value in zip(lin, theta, strict=True):
            e = est[n]
            shift = float(value) - e.value
            est[n] = replace(e, value=float(value), low=e.low + shift, high=e.high + shift)
    p = {k: e.value for k, e in est.items()}
    r = residuals(p)
    rms = float(np.sqrt(np.mean(r**2)))
    details: dict = {
        "cutoff_hz": sig.cutoff_hz,
        "decimate": sig.decimate,
        "filter_columns": filter_columns,
        "motion_from": sig.source,
        "min_speed": sig.min_speed,
        "samples": {"v > 0": n_pos, "v < 0": n_neg},
    }
    # goodness of fit: the residual against the force noise in the fit's band
    force_raw = _force(data, axis or Axis())
    noise = noise_level(force_raw, sig.cutoff_hz, data.Ts)
    ratio, gof = goodness_of_fit(rms, noise, sig.cutoff_hz * 2 * data.Ts, "N", context)
    details["force_noise_rms"] = noise
    details["residual_to_noise"] = ratio
    if gof:
        _warn(warn_msgs, gof)
    if split:
        parts = _split_parts(names, sig, rhs, p, hints, context, loss)
        est, split_msgs, values = split_check(est, parts, names, context)
        details["split"] = values
        for m in split_msgs:
            _warn(warn_msgs, m)
    problems = _physical_problems(est, context)
    if not res.success:
        problems.append(f"{context}: the search did not converge: {res.message}")
    return FitReport(
        experiment="inverse",
        estimates=est,
        assumed=_assumed(axis, mass, data),
        warnings=msgs + warn_msgs,
        axis_fields=_axis_fields(p, axis),
        friction_fields=friction_fields(p, model, axis.C if axis is not None else 0.0),
        residual_rms=rms,
        residual_unit="N",
        n_used=int(sig.v.size),
        **_outcome(res, data),
        curves={
            "time": sig.time,
            "measured": rhs,
            "model": rhs + r,
            "residual": r,
            "v": sig.v,
        },
        problems=problems,
        details=details,
    )


def _split_parts(names, sig, rhs, p, hints, context, loss):
    """Fits on each half in time and on each direction, ``vs`` fixed at the whole fit's."""
    lin = [n for n in names if n != "vs"]
    start = dict(p)
    n = sig.v.size
    sel = {
        "first half": np.arange(n) < n // 2,
        "second half": np.arange(n) >= n // 2,
    }
    if np.any(sig.v > 0) and np.any(sig.v < 0):
        sel["v > 0 samples"] = sig.v > 0
        sel["v < 0 samples"] = sig.v < 0
    parts = {}
    for label, m in sel.items():
        if m.sum() < MIN_SAMPLES_PER_PARAMETER * len(lin):
            continue
        sub = InverseSignals(
            v=sig.v[m], a=sig.a[m], columns=sig.columns.subset(m) if sig.columns else None
        )
        cols = np.linalg.norm(_design(lin, sub.v, sub.a, p.get("vs", 1.0), sub.columns), axis=0)
        use = [nm for nm, c in zip(lin, cols, strict=True) if c > 0]
        est, *_ = _fit(use, sub, rhs[m], start, hints=hints, context=context, loss=loss,
                       quiet=True)  # fmt: skip
        parts[label] = est
    return parts


def _physical_problems(est: dict[str, Estimate], context: str) -> list[str]:
    """A mass or friction level negative beyond its interval makes the fit unusable."""
    out = []
    for n in NONNEGATIVE:
        e = est.get(n)
        if e is not None and e.value < 0 and e.high < 0:
            out.append(
                f"{context}: non-physical {n} = {e.value:.4g} {e.unit} (95 % interval "
                f"[{e.low:.4g}, {e.high:.4g}] below 0): the model does not fit the record "
                "(a wrong mass or force scale, an unmodelled force, or a bad segment)"
            )
    return out


def _assumed(axis, mass, data) -> dict[str, float]:
    out: dict[str, float] = {}
    if mass is not None:
        out["M"] = float(mass)
    if axis is not None:
        out["K"] = axis.K
        out["C"] = axis.C
    if data.force is None:
        a = axis or Axis()
        out.update(K_F=a.K_F, K_u=a.K_u)
    return out


def _axis_fields(p: dict[str, float], axis: Axis | None) -> dict[str, float]:
    """The mass fitted, and the ``C`` and ``K`` the fit assumed (0 without an axis: the
    viscous term is all in the friction, no spring was subtracted)."""
    out: dict[str, float] = {}
    if "M" in p and p["M"] > 0:
        out["M"] = p["M"]
    out.update(C=axis.C if axis is not None else 0.0, K=axis.K if axis is not None else 0.0)
    return out


def friction_fields(p: dict[str, float], model: str, C: float) -> dict[str, float | str]:
    """The friction section of a fit's parameters ``p`` (every fitted term).

    ``sigma2 = viscous - C`` (clipped at 0), ``Fs >= Fc``; the v < 0 levels as
    ``Fc_neg, Fs_neg, sigma2_neg`` and the offset as ``F0`` when fitted. Levels
    are floored at a tiny positive value (the models need ``Fc > 0``).
    """
    tiny = 1e-9

    def levels(suffix: str) -> dict[str, float]:
        Fc = max(p.get("Fc" + suffix, tiny), tiny)
        out = {"Fc": Fc}
        if model == "stribeck":
            out["Fs"] = max(p.get("Fs" + suffix, Fc), Fc)
        out["sigma2"] = max(p.get("viscous" + suffix, C) - C, 0.0)
        return out

    has_pos = "Fc" in p
    has_neg = "Fc_neg" in p
    main = levels("" if has_pos or not has_neg else "_neg")
    fields: dict[str, float | str] = {"model": model}
    fields["Fc"] = main["Fc"]
    if model == "stribeck":
        fields["Fs"] = main["Fs"]
        fields["vs"] = p.get("vs", 1e-3)
    fields["sigma2"] = main["sigma2"]
    if has_pos and has_neg:
        neg = levels("_neg")
        fields["Fc_neg"] = neg["Fc"]
        if model == "stribeck":
            fields["Fs_neg"] = neg["Fs"]
        fields["sigma2_neg"] = neg["sigma2"]
    if "F0" in p:
        fields["F0"] = p["F0"]
    return fields
