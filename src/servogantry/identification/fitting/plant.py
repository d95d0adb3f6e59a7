"""Plant fit: M, C, K (and b, a1, a2) of eqs. (1)-(2)."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

from servogantry.identification.data import ExperimentData
from servogantry.identification.fitting.checks import goodness_of_fit, noise_level, split_check
from servogantry.identification.fitting.least_squares import _robust_scale, least_squares_fit
from servogantry.identification.fitting.report import (
    CONFIDENCE,
    Estimate,
    FitReport,
    UnusableFitError,
    _outcome,
    _warn,
)
from servogantry.identification.fitting.signals import (
    _check_experiment,
    _check_signals,
    _filter,
    _force,
    _gaussian_kernels,
)
from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis

__all__ = ["fit_plant"]


def fit_plant(
    data: ExperimentData,
    *,
    axis: Axis | None = None,
    initial: Axis | None = None,
    smoothing: float = 2e-3,
    presliding_distance: float = 5e-5,
    low_speed: float = 5e-3,
    loss: str = "soft_l1",
) -> FitReport:
    """Fit M, C, K (and b, a1, a2) of eqs. (1)-(2) to plant data.

    The regression ``M y'' + C y' + K y + Fc sign(y') + F0 = F`` with
    ``F = K_F K_u u`` (eq. (1), friction reduced to a Coulomb nuisance term,
    ``F0`` an offset) is solved on signals passed through a Gaussian kernel
    of width ``smoothing`` and its exact derivatives, so the equation holds
    for the filtered signals without differentiating the quantised position.
    The command is re-centred by half a sample (zero-order hold). Samples
    whose kernel window touches a velocity reversal zone (``|y'| <
    low_speed`` or within ``presliding_distance`` after a reversal, where
    the LuGre friction is not ``Fc sign(y')``) are left out.

    With a command-only record, ``b = K_F K_u / M``, ``a1 = C/M`` and ``a2 =
    K/M`` are what the data determine; ``M, C, K`` follow from the force
    constant ``K_F K_u`` of ``axis`` (a datasheet value: an error of x % in
    it is an error of x % in M, C and K). With a ``force`` column, ``F`` is
    measured and ``K_F K_u`` is estimated too. ``C`` is the total viscous
    coefficient: eq. (1)'s C plus any viscous friction sigma2 (they enter
    the dynamics only as their sum).

    Parameters
    ----------
    data : ExperimentData
        A plant experiment (multisine or chirp, whole periods).
    axis : Axis, optional
        Supplies ``K_F``, ``K_u`` (and ``u_max``) taken as known; default
        ``Axis()``.
    initial : Axis, optional
        Initial guess of ``M, C, K`` (default: the ordinary least-squares
        solution; the problem is convex, any guess converges).
    smoothing : float
        Kernel width ``sigma`` [s]; > 0. Larger rejects more noise but
        drops more samples around reversals (``+- 4 sigma``).
    presliding_distance : float
        Travel after a reversal excluded [m]; >= 0 (a few ``Fs / sigma0``).
    low_speed : float
        Speeds below this are excluded [m/s]; >= 0 (a few ``vs``).
    loss : str
        Robust loss of ``least_squares`` (default ``"soft_l1"``).

    Returns
    -------
    FitReport
        Estimates ``M, C, K, b, a1, a2`` (+ nuisance ``Fc, F0``; ``K_FKu``
        with a force column).
    """
    axis = axis or Axis()
    context = "plant fit"
    if not smoothing > 0:
        raise ParameterError(f"{context}: smoothing = {smoothing!r}: must be > 0 s")
    _check_signals(data, context)
    msgs = _check_experiment(data, "plant", context)
    Ts = data.Ts
    y = data.position
    h0, h1, h2, m = _gaussian_kernels(smoothing, Ts)
    hu, _, _, _ = _gaussian_kernels(smoothing, Ts, shift=0.5)
    if y.size <= 4 * m + 10:
        raise ParameterError(
            f"{context}: {y.size} samples are too few for smoothing = {smoothing} s "
            f"(need more than {4 * m + 10})"
        )
    force = _force(data, axis)
    # the force column is a measured sample, the command is held: centre only the command
    hf = h0 if data.force is not None else hu
    v_full = _filter(y, h1, "same")
    sgn = np.sign(v_full)
    y0, y1, y2 = _filter(y, h0), _filter(y, h1), _filter(y, h2)
    ff = _filter(force, hf)
    sg = _filter(sgn, h0)

    # reversal zones: low speed, and the presliding travel after each sign change
    bad = np.abs(v_full) < low_speed
    flips = np.flatnonzero(np.diff(sgn) != 0) + 1
    ends = np.r_[flips[1:], y.size]
    for start, end in zip(flips, ends, strict=True):
        travelled = np.abs(y[start:end] - y[start])
        inside = np.flatnonzero(travelled >= presliding_distance)
        stop = start + (inside[0] if inside.size else end - start)
        bad[start:stop] = True
    md = int(math.ceil(4.0 * smoothing / Ts))
    bad_f = _filter(bad.astype(float), np.ones(2 * md + 1), "same")[m:-m] > 0.5
    ok = ~bad_f
    if ok.sum() < 20:
        raise ParameterError(
            f"{context}: fewer than 20 samples away from velocity reversals; use a larger "
            "excitation, or smaller smoothing / presliding_distance / low_speed"
        )
    X = np.column_stack([y2, y1, y0, sg, np.ones_like(y0)])[ok]
    rhs = ff[ok]
    names = ["M", "C", "K", "Fc", "F0"]
    theta_ols, *_ = np.linalg.lstsq(X, rhs, rcond=None)
    scale = _robust_scale(rhs - X @ theta_ols)
    x0 = dict(zip(names, map(float, theta_ols), strict=True))
    if initial is not None:
        x0.update(M=initial.M, C=initial.C, K=initial.K)
    units = {"M": "kg", "C": "N s/m", "K": "N/m", "Fc": "N", "F0": "N"}

    def residuals(p: dict[str, float]) -> np.ndarray:
        return X @ np.array([p[n] for n in names]) - rhs

    options = dict(
        units=units,
        nuisance=("Fc", "F0"),
        nonnegative=("M",),
        loss=loss,
        f_scale=3.0 * scale,
        correlated=True,
        residual_scale=scale,
        context=context,
    )
    est, warn_msgs, res = least_squares_fit(residuals, x0, **options)
    # the split check: the same regression on each half of the record
    half = X.shape[0] // 2
    parts = {}
    for label, rows in (("first half", slice(0, half)), ("second half", slice(half, None))):
        Xh, rh = X[rows], rhs[rows]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            parts[label] = least_squares_fit(
                lambda p, Xh=Xh, rh=rh: Xh @ np.array([p[n] for n in names]) - rh, x0, **options
            )[0]
    est, split_msgs, split_values = split_check(est, parts, ("M", "C", "K"), context)
    # goodness of fit: the residual against the force's noise in the kernel's band
    cutoff = 1.0 / (2.0 * math.pi * smoothing)
    noise = noise_level(force, cutoff, Ts)
    rms = float(np.sqrt(np.mean((X @ np.array([est[n].value for n in names]) - rhs) ** 2)))
    ratio, gof = goodness_of_fit(rms, noise, min(2 * cutoff * Ts, 0.999), "N", context)
    if gof:
        split_msgs.append(gof)
    for msg in split_msgs:
        _warn(warn_msgs, msg)
    assumed: dict[str, float] = {}
    kfku = axis.K_F * axis.K_u
    if data.force is not None and data.command is None:
        assumed.update(K_F=axis.K_F, K_u=axis.K_u)  # force measured, no command logged
    elif data.force is not None:
        # K_F K_u = F / u by least squares where the command is not ~0
        u = data.command
        kfku = float(force @ u / (u @ u)) if np.any(u) else kfku
        r = force - kfku * u
        se = math.sqrt(float(r @ r) / max(u.size - 1, 1) / float(u @ u)) if np.any(u) else math.inf
        est["K_FKu"] = Estimate(
            "K_FKu", kfku, se, kfku - 1.96 * se, kfku + 1.96 * se, "N/V", note="force / command"
        )
    else:
        assumed.update(K_F=axis.K_F, K_u=axis.K_u)
    # derived: b = K_F K_u / M, a1 = C/M, a2 = K/M by the delta method on the covariance
    est.update(_derived_plant(est, res.covariance[:3, :3], kfku))
    Mv, Cv, Kv = est["M"].value, est["C"].value, est["K"].value
    if Mv <= 0:
        raise UnusableFitError(
            f"{context}: fitted M = {Mv:.4g} kg <= 0: the data do not fit eq. (1)"
        )
    axis_fields = {
        "M": Mv,
        "C": max(Cv, 0.0),
        "K": max(Kv, 0.0),
        "K_F": axis.K_F if data.force is None or data.command is None else kfku / axis.K_u,
        "K_u": axis.K_u,
    }
    for name, v in (("C", Cv), ("K", Kv)):
        if v < 0:
            msg = f"{context}: fitted {name} = {v:.4g} < 0 written as 0"
            _warn(warn_msgs, msg)
    fitted = X @ np.array([est[n].value for n in names])
    t_f = data.time[m:-m]
    return FitReport(
        experiment="plant",
        estimates=est,
        assumed=assumed,
        warnings=msgs + warn_msgs,
        axis_fields=axis_fields,
        # the Coulomb term and offset of eq. (1)'s regression: C already holds the viscous
        # term, so the friction's sigma2 is 0
        friction_fields={
            "model": "coulomb_viscous",
            "Fc": max(est["Fc"].value, 1e-9),
            "sigma2": 0.0,
            "F0": est["F0"].value,
        },
        residual_rms=float(np.sqrt(np.mean((fitted - rhs) ** 2))),
        residual_unit="N",
        n_used=int(ok.sum()),
        **_outcome(res, data),
        details={"smoothing_s": smoothing, "split": split_values, "residual_to_noise": ratio},
        curves={
            "time": t_f[ok],
            "measured": rhs,
            "model": fitted,
            "residual": fitted - rhs,
            "position": y0[ok],
        },
    )


def _derived_plant(est: dict[str, Estimate], cov: np.ndarray, kfku: float) -> dict[str, Estimate]:
    """``b = K_F K_u / M``, ``a1 = C/M``, ``a2 = K/M`` (eq. (2)), first-order error propagation.

    ``cov`` is the covariance of ``(M, C, K)``.
    """
    M, C, K = (est[n].value for n in ("M", "C", "K"))
    tq = float(stats.norm.ppf(0.5 + CONFIDENCE / 2))
    rows = (
        (
            "b",
            kfku / M,
            np.array([-kfku / M**2, 0.0, 0.0]),
            "m/(s^2 V)",
            ("M",),
            "K_F K_u / M, eq. (2)",
        ),
        ("a1", C / M, np.array([-C / M**2, 1.0 / M, 0.0]), "1/s", ("M", "C"), "C / M, eq. (2)"),
        ("a2", K / M, np.array([-K / M**2, 0.0, 1.0 / M]), "1/s^2", ("M", "K"), "K / M, eq. (2)"),
    )
    out = {}
    for name, val, grad, unit, deps, note in rows:
        sd = math.sqrt(max(float(grad @ cov @ grad), 0.0))
        ok = all(est[d].identified for d in deps) and 2 * tq * sd <= abs(val)
        out[name] = Estimate(
            name, val, sd, val - tq * sd, val + tq * sd, unit, ok, note, derived=True
        )
    return out
