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
from servogantry.identification.fitting.checks import goodness_of_fit, noise_level, split_check
from servogantry.identification.fitting.inverse_model import (
    NONNEGATIVE,
    _assumed,
    _axis_fields,
    _design,
    _names,
    _physical_problems,
    _vs_grid_start,
    attenuation_bound,
    friction_fields,
    with_attenuation_bound,
)
from servogantry.identification.fitting.inverse_signals import (
    InverseSignals,
    _check_options,
    inverse_signals,
)
from servogantry.identification.fitting.least_squares import (
    _robust_scale,
    least_squares_fit,
    poorly_identifiable,
)
from servogantry.identification.fitting.report import (
    NOT_IDENTIFIED,
    Estimate,
    FitReport,
    IdentifiabilityWarning,
    UnusableFitError,
    _outcome,
    _warn,
)
from servogantry.identification.fitting.signals import _check_signals, _force
from servogantry.identification.fitting.start_values import UNITS, resolve_given
from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis

__all__ = ["InverseSignals", "fit_inverse_dynamics", "inverse_signals"]

#: Fewest samples in the fit per parameter.
MIN_SAMPLES_PER_PARAMETER = 10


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
    offset: bool = False,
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
        Off by default: with levels per direction the levels absorb any constant
        force (``Fc`` holds ``Fc + F0``, ``Fc_neg`` holds ``Fc_neg - F0``), and
        an offset fitted beside them is never determined. Wherever the offset is
        confounded with the levels (levels per direction, or one direction only),
        those levels and ``F0`` are NOT IDENTIFIED with their partners named, and
        the report holds the determined sums in the levels with ``F0 = 0``.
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
        viscous`` (+ ``Fc_neg, Fs_neg, viscous_neg`` when asymmetric), ``F0``
        (when fitted); ``details["offset"]`` says how the offset was treated.
        ``M``'s interval reaches ``|M| rho`` higher than its statistical one: the
        errors-in-variables bound of the measurement noise in the acceleration
        (``rho = var(noise in a) / var(a)``, ``details["acceleration_noise"]``;
        the noise dilutes the slope, so the bias is low), said in its note.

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
        if offset:
            hints = {"F0": one, "Fc": one, "Fc_neg": one, "Fs": one, "Fs_neg": one}
        confused = " the offset F0 and that direction's levels cannot be told apart, and"
        msg = (
            f"{context}: the record moves in one direction only ({'v > 0' if n_pos else 'v < 0'}):"
            f"{confused if offset else ''} the other direction's levels are not measured"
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
    given = resolve_given(start, f"{context}: start") if start != "inverse" else None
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
    group = offset_group(names, asymmetric, n_pos, n_neg)
    if group:
        est = _sums_in_levels(est, group, hints)
    # the identifiability messages quote the values reported (after the steps above)
    stale = set(warn_msgs)
    warn_msgs = [poorly_identifiable(e, context) for e in est.values() if not e.identified]
    for w in caught:
        if str(w.message) not in stale:
            warnings.warn(w.message, w.category, stacklevel=2)
    for m in warn_msgs:
        warnings.warn(m, IdentifiabilityWarning, stacklevel=2)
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
        "offset": _offset_note(offset, asymmetric, group),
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
    rho = attenuation_bound(sig)
    details["acceleration_noise"] = {
        "rms": math.sqrt(sig.a_noise_var),
        "attenuation_bound": rho,
    }
    if "M" in est:
        est["M"] = with_attenuation_bound(est["M"], rho)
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


#: The friction levels, which a constant force can shift.
LEVELS = ("Fc", "Fs", "Fc_neg", "Fs_neg")


def offset_group(names, asymmetric: bool, n_pos: int, n_neg: int) -> dict[str, int]:
    """The levels the offset is confounded with, each with its sign: ``{name: s}``.

    The record determines ``level + s F0`` only (``s = +1`` for a level of v > 0,
    ``-1`` for one of v < 0) when ``F0`` is fitted beside levels per direction, or
    on a record in one direction only; empty otherwise (and without ``F0``).
    """
    if "F0" not in names or not (asymmetric or min(n_pos, n_neg) == 0):
        return {}
    negative = not asymmetric and n_pos == 0
    return {n: -1 if n.endswith("_neg") or negative else 1 for n in names if n in LEVELS}


def _sums_in_levels(est: dict[str, Estimate], group: dict[str, int], hints) -> dict[str, Estimate]:
    """The determined sums in the levels and ``F0 = 0``, all NOT IDENTIFIED, no interval."""
    out = dict(est)
    F0 = est["F0"].value
    members = [*group, "F0"]
    for n in members:
        e = est[n]
        why = hints.get(n, "")
        others = ", ".join(m for m in members if m != n)
        if n == "F0":
            value = 0.0
            held = "written as 0, its share in the levels"
        else:
            value = e.value + group[n] * F0
            held = f"the value is {n} {'+' if group[n] > 0 else '-'} F0, the sum the data determine"
        note = f"confounded with {others}" + (f": {why}" if why else "") + f"; {held}"
        extra = [r for r in e.note.split("; ") if r and not r.startswith("confounded with")]
        out[n] = replace(
            e, value=value, note="; ".join([note, *extra]), identified=False,
            status=NOT_IDENTIFIED, low=-math.inf, high=math.inf, stderr=math.inf,
        )  # fmt: skip
    return out


def _offset_note(offset: bool, asymmetric: bool, group) -> str:
    if not offset:
        if asymmetric:
            return "not fitted: the levels per direction absorb any constant force"
        return "not fitted: no constant force assumed (F0 = 0)"
    if group:
        return (
            "confounded with the levels: they hold the sums the data determine ("
            + ", ".join(f"{n} {'+' if s > 0 else '-'} F0" for n, s in group.items())
            + ") and F0 is written as 0"
        )
    return "fitted"
