"""Static friction fit: Stribeck curve Fc, Fs, vs and viscous coefficient."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
from scipy import ndimage

from servogantry.identification.data import ExperimentData
from servogantry.identification.fitting.checks import MAX_NOISE_RATIO, split_check
from servogantry.identification.fitting.inverse_model import _physical_problems
from servogantry.identification.fitting.least_squares import (
    _best_fit,
    _integrated_autocorrelation,
    least_squares_fit,
)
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
from servogantry.identification.fitting.starts import resolve_start
from servogantry.models.friction import FrictionModel
from servogantry.models.parameters import Axis

__all__ = ["fit_static", "steady_state_levels"]


def steady_state_levels(friction: FrictionModel) -> dict[str, float]:
    """Steady-state levels Fc, Fs, vs, sigma2 of a friction model.

    For LuGre with the split stiffness the steady-state levels are
    ``beta0 / sigma0`` times ``Fc`` and ``Fs`` (docs/theory.md section 2).

    Parameters
    ----------
    friction : FrictionModel
        Any model of :mod:`servogantry.friction`.

    Returns
    -------
    dict
        ``{"Fc": N, "Fs": N, "vs": m/s, "sigma2": N s/m}``.
    """
    p = friction.to_array()
    scale = p[2] / p[1] if friction.is_dynamic else 1.0
    return {"Fc": scale * p[4], "Fs": scale * p[5], "vs": float(p[6]), "sigma2": float(p[7])}


def _plateaus(
    data: ExperimentData,
    smoothing: float,
    settle_distance: float,
    settle_time: float,
    tolerance: float,
    min_samples: int,
) -> list[np.ndarray]:
    """Index arrays of the usable part of every constant-velocity phase.

    The record is cut at each velocity reversal; within a traverse, every run of
    samples whose velocity level (its moving mean over a window of ``min_samples / 4``
    samples, so that the encoder's noise at slow speeds does not cut it) stays within
    ``tolerance`` of itself over such a window is a phase (several speeds per
    traverse are several phases). Of each phase, half a window at each end,
    ``settle_time`` after its start and the travel up to ``settle_distance`` after
    the traverse's reversal are left out, and so are the last samples the
    smoothing of the next transition reaches.
    """
    Ts = data.Ts
    y = data.position
    _, h1, _, _ = _gaussian_kernels(smoothing, Ts)
    v = data.velocity if data.velocity is not None else _filter(y, h1, "same")
    sgn = np.sign(v)
    flips = np.flatnonzero(np.diff(sgn) != 0) + 1
    bounds = np.r_[0, flips, y.size]
    n_settle = int(math.ceil(settle_time / Ts))
    n_tail = int(4 * smoothing / Ts)
    width = max(min_samples // 4, 3)
    out = []
    for a, b in itertools.pairwise(bounds):
        if b - a < min_samples:
            continue
        # the level is the moving mean over the window: at slow speeds the encoder's
        # quantisation makes the sample-to-sample velocity scatter by more than the tolerance
        level = ndimage.uniform_filter1d(v[a:b], width, mode="nearest")
        spread = ndimage.maximum_filter1d(level, width) - ndimage.minimum_filter1d(level, width)
        near = (spread <= tolerance * np.abs(level)) & (level != 0.0)
        edges = np.flatnonzero(np.diff(np.r_[0, near.astype(int), 0]))
        travelled = np.abs(y[a:b] - y[a])
        for i0, i1 in edges.reshape(-1, 2):
            run = np.arange(a + i0, a + i1)
            if run.size < min_samples:
                continue
            # the phase's level: within tolerance of the median of its middle half
            mid = run[run.size // 4 : max(run.size // 4 + 1, 3 * run.size // 4)]
            vm = float(np.median(v[mid]))
            inside = np.abs(level[run - a] - vm) <= tolerance * abs(vm)
            sub = np.flatnonzero(np.diff(np.r_[0, inside.astype(int), 0]))
            j0, j1 = max(sub.reshape(-1, 2), key=lambda r: r[1] - r[0])
            # less half a window at each end: the mean there reaches into the transition
            run = run[j0 + width // 2 : j1 - width // 2]
            if run.size == 0:
                continue
            keep = run[(travelled[run - a] >= settle_distance) & (run >= run[0] + n_settle)]
            # stop before the smoothing of the next transition reaches in
            keep = keep[keep < run[-1] - n_tail] if keep.size else keep
            if keep.size >= min_samples:
                out.append(keep)
    return out


def _stribeck_grid_start(v: np.ndarray, F: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Best ``vs`` on a log grid with ``Fc, Fs - Fc, c, F0`` solved linearly (weighted)."""
    speed = np.abs(v)
    best = (math.inf, None, None)
    for vs in np.geomspace(speed.min() / 10, speed.max(), 300):
        X = (
            np.column_stack([np.sign(v), np.sign(v) * np.exp(-((v / vs) ** 2)), v, np.ones_like(v)])
            * w[:, None]
        )
        a, *_ = np.linalg.lstsq(X, F * w, rcond=None)
        cost = float(np.sum((X @ a - F * w) ** 2))
        if cost < best[0]:
            best = (cost, vs, a)
    _, vs, a = best
    Fc = max(float(a[0]), 1e-6)
    return {
        "Fc": Fc,
        "Fs": max(float(a[0] + a[1]), 1e-6),
        "vs": float(vs),
        "viscous": float(a[2]),
        "F0": float(a[3]),
    }


def fit_static(
    data: ExperimentData,
    *,
    axis: Axis | None = None,
    initial: FrictionModel | None = None,
    smoothing: float = 2e-3,
    settle_distance: float = 1.5e-4,
    settle_time: float = 0.05,
    tolerance: float = 0.1,
    min_samples: int = 200,
    loss: str = "soft_l1",
    start: object = "inverse",
) -> FitReport:
    """Fit the Stribeck curve (Fc, Fs, vs) and viscous coefficient.

    Every constant-velocity phase of the record (several per traverse, both
    directions: the record is cut at reversals and at every change of the
    velocity level) is trimmed to its part of near-constant velocity (within
    ``tolerance`` of its median), after
    ``settle_distance`` of travel (the bristles reach the steady state
    ``z_ss`` of docs/theory.md section 2 over a few ``Fs / sigma0``) and
    ``settle_time``. On those samples ``F - M y'' = F_j + K y`` is fitted,
    one level ``F_j`` per plateau and one spring constant ``K`` for all (the
    spring force changes along a traverse); the plateau velocity ``v_j`` is
    the slope of the position. Then ``F_j = sign(v_j) (Fc + (Fs - Fc)
    exp(-(v_j/vs)^2)) + c v_j + F0`` (eq. (6) plus viscous) is fitted with
    a robust loss.

    ``c`` is the total viscous coefficient ``C + sigma2``: eq. (1)'s C and
    the friction's sigma2 act identically at every speed and no experiment
    separates them. The friction's ``sigma2`` is reported as ``c - C`` with
    C of ``axis`` (clipped at 0 when written).

    Parameters
    ----------
    data : ExperimentData
        A static experiment: constant-velocity traverses, alternating
        direction.
    axis : Axis, optional
        ``K_F K_u`` (command to force), ``M`` (inertial correction) and
        ``C`` (split of the viscous term); default ``Axis()``.
    initial : FrictionModel, optional
        Initial guess of the Stribeck curve (its steady-state levels are
        used); default from the data (slowest and fastest plateaus).
    smoothing : float
        Width of the Gaussian kernel for velocity and acceleration [s]; > 0.
    settle_distance : float
        Travel after a reversal left out [m]; >= 0. Ten bristle lengths
        ``Fs / sigma0`` leave ``2 exp(-10) Fs`` of the reversal transient.
    settle_time : float
        Time after the velocity settles left out [s]; >= 0 (the loop's
        transient after the acceleration ramp).
    tolerance : float
        Relative velocity band defining a plateau; > 0.
    min_samples : int
        Fewest samples for a usable plateau; >= 2.
    loss : str
        Robust loss for the curve fit (default ``"soft_l1"``).
    start : "inverse", parameter file, mapping, FitReport or None
        A further start of the curve fit (:func:`.resolve_start`); default the
        inverse-dynamics fit of the same record (the mass of ``axis``). The curve
        fit runs from the grid start, this start and ``initial``; the lowest cost
        wins.

    Raises
    ------
    UnusableFitError
        Fewer than 5 usable constant-velocity phases (the message gives the
        count and the settle rules).

    Returns
    -------
    FitReport
        Estimates ``Fc, Fs, vs, viscous, sigma2`` (+ nuisance ``F0``,
        ``K``), the plateau points in ``curves``.
    """
    axis = axis or Axis()
    context = "static fit"
    _check_signals(data, context)
    msgs = _check_experiment(data, "static", context)
    plateaus = _plateaus(
        data, smoothing, settle_distance, settle_time, tolerance, max(int(min_samples), 2)
    )
    if len(plateaus) < 5:
        raise UnusableFitError(
            f"{context}: {len(plateaus)} usable constant-velocity plateaus found (5 or more "
            "needed: the curve has 5 parameters); record longer plateaus at more speeds, or "
            "lower settle_distance / min_samples"
        )
    Ts = data.Ts
    y = data.position
    _, h1, h2, _ = _gaussian_kernels(smoothing, Ts)
    # the command u_k acts over [t_k, t_k + Ts): smoothed and re-centred by half a sample, it
    # is the force at t_k, where position, velocity and acceleration are (unaligned, the
    # spring force K y_k lags the applied force by K v Ts / 2: a viscous error of K Ts / 2)
    hu, _, _, _ = _gaussian_kernels(smoothing, Ts, shift=0.5)
    acc = _filter(y, h2, "same")
    vel = _filter(y, h1, "same")
    force = _filter(_force(data, axis), hu, "same") - axis.M * acc
    # joint fit: F = F_j + K y on each plateau (within-plateau demeaning gives K)
    num = den = 0.0
    for idx in plateaus:
        dy = y[idx] - y[idx].mean()
        num += float(dy @ (force[idx] - force[idx].mean()))
        den += float(dy @ dy)
    K_fit = num / den if den > 0 else 0.0
    ss = sum(
        float(np.sum((force[i] - force[i].mean() - K_fit * (y[i] - y[i].mean())) ** 2))
        for i in plateaus
    )
    n_all = sum(i.size for i in plateaus)
    K_se = math.sqrt(ss / max(n_all - len(plateaus) - 1, 1) / den) if den > 0 else math.inf
    v_j, F_j, se_j, y_j = [], [], [], []
    for idx in plateaus:
        # the plateau velocity as the plain mean of the velocity, like the force level (a
        # least-squares slope weights the middle of the plateau more than its ends)
        f = force[idx] - K_fit * y[idx]
        v_j.append(float(vel[idx].mean()))
        F_j.append(float(f.mean()))
        tau = _integrated_autocorrelation(f)
        se_j.append(float(f.std(ddof=1) * math.sqrt(tau / f.size)))
        y_j.append(float(y[idx].mean()))
    v_j, F_j, se_j = np.array(v_j), np.array(F_j), np.array(se_j)
    n_pos, n_neg = int(np.sum(v_j > 0)), int(np.sum(v_j < 0))
    if min(n_pos, n_neg) == 0:
        msg = (
            f"{context}: plateaus in one direction only: the offset F0 and the friction "
            "cannot be told apart"
        )
        _warn(msgs, msg)
    speed = np.abs(v_j)
    x0 = None
    if initial is not None:
        lv = steady_state_levels(initial)
        x0 = {"Fc": lv["Fc"], "Fs": lv["Fs"], "vs": lv["vs"], "viscous": lv["sigma2"] + axis.C,
              "F0": float(np.mean(F_j)) if min(n_pos, n_neg) else 0.0}  # fmt: skip
    units = {"Fc": "N", "Fs": "N", "vs": "m/s", "viscous": "N s/m", "F0": "N"}
    weights = 1.0 / np.maximum(se_j, np.median(se_j))

    def model(p: dict[str, float], v: np.ndarray) -> np.ndarray:
        g = p["Fc"] + (p["Fs"] - p["Fc"]) * np.exp(-((v / p["vs"]) ** 2))
        return np.sign(v) * g + p["viscous"] * v + p["F0"]

    def residuals(p: dict[str, float]) -> np.ndarray:
        return (model(p, v_j) - F_j) * weights

    # Fc, Fs - Fc, c and F0 enter linearly: a grid over vs (variable projection) gives a
    # global starting point; the search also runs from the given guess, the better one wins
    starts = [_stribeck_grid_start(v_j, F_j, weights)]
    if x0 is not None:
        starts.append(x0)
    guess = resolve_start(start, data, axis, "static fit: start")
    if guess:
        s0 = dict(starts[0])
        s0.update({k: guess[k] for k in ("Fc", "Fs", "vs", "viscous", "F0") if k in guess})
        for k in ("Fc", "Fs", "vs"):
            if not s0[k] > 0:
                s0[k] = starts[0][k]
        starts.append(s0)
    est, warn_msgs, res = _best_fit(
        starts,
        lambda start: least_squares_fit(
            residuals,
            start,
            units=units,
            positive=("Fc", "Fs", "vs"),
            nuisance=("F0",),
            nonnegative=("viscous",),
            hints={"F0": "one direction only"} if min(n_pos, n_neg) == 0 else None,
            bounds={"vs": (1e-3 * speed.min(), 1e3 * speed.max())},
            loss=loss,
            f_scale=3.0,
            context=context,
        ),
    )
    p = {k: e.value for k, e in est.items()}
    details = {"phases": len(plateaus), "phases_v>0": n_pos, "phases_v<0": n_neg}
    # goodness of fit: the levels' scatter about the curve against their standard errors
    chi = float(np.sqrt(np.mean(((model(p, v_j) - F_j) / np.maximum(se_j, 1e-300)) ** 2)))
    details["residual_to_noise"] = chi
    if chi > MAX_NOISE_RATIO:
        msg = (
            f"{context}: the plateau levels scatter {chi:.3g} times their standard errors "
            "about the fitted curve: the model misses part of the record (a friction shape "
            "other than Stribeck, a level that drifts, or phases not at steady state)"
        )
        _warn(warn_msgs, msg)
    order = np.arange(v_j.size) // 2 % 2  # alternate pairs of phases: every other speed
    if min(n_pos, n_neg) >= 5 and v_j.size >= 10:
        # the split check: the curve on every other pair of phases (both halves span the
        # speeds and directions), the offset fixed at the whole fit's; a parameter the
        # halves disagree on beyond their intervals is UNRELIABLE
        parts = {}
        for label, sel in (("even phase pairs", order == 0), ("odd phase pairs", order == 1)):

            def part(q, sel=sel):
                return (model({**q, "F0": p["F0"]}, v_j[sel]) - F_j[sel]) * weights[sel]

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                parts[label] = least_squares_fit(
                    part, {k: p[k] for k in ("Fc", "Fs", "vs", "viscous")},
                    units=units, positive=("Fc", "Fs", "vs"), loss=loss, f_scale=3.0,
                    bounds={"vs": (1e-3 * speed.min(), 1e3 * speed.max())}, context=context,
                )[0]  # fmt: skip
        est, split_msgs, details["split"] = split_check(
            est, parts, ("Fc", "Fs", "vs", "viscous"), context
        )
        for m in split_msgs:
            _warn(warn_msgs, m)
    # K of the plateaus as a nuisance estimate
    # the samples of a plateau are correlated: the interval of K is indicative only
    est["K"] = Estimate(
        "K",
        K_fit,
        K_se,
        K_fit - 1.96 * K_se,
        K_fit + 1.96 * K_se,
        "N/m",
        note="spring force along the plateaus",
        nuisance=True,
    )
    visc = est["viscous"]
    s2 = visc.value - axis.C
    lo2, hi2 = visc.low - axis.C, visc.high - axis.C
    est["sigma2"] = Estimate(
        "sigma2",
        s2,
        visc.stderr,
        lo2,
        hi2,
        "N s/m",
        visc.identified and (hi2 - lo2) <= abs(s2),
        f"derived: viscous - C with C = {axis.C:.4g} N s/m of the axis (C and sigma2 act "
        "alike: only their sum is identifiable)",
        derived=True,
    )
    if not est["sigma2"].identified:
        msg = (
            f"{context}: sigma2 is poorly identifiable: its {CONFIDENCE:.0%} interval "
            f"[{lo2:.4g}, {hi2:.4g}] N s/m is wider than the estimate {s2:.4g} N s/m (sigma2 = "
            f"viscous - C with C = {axis.C:.4g} N s/m of the axis: only their sum is measured)"
        )
        _warn(warn_msgs, msg)
    assumed = {"K_F": axis.K_F, "K_u": axis.K_u, "M": axis.M, "C": axis.C}
    if p["Fs"] < p["Fc"]:
        msg = (
            f"{context}: fitted Fs = {p['Fs']:.4g} N < Fc = {p['Fc']:.4g} N (no Stribeck "
            "effect): Fs written equal to Fc"
        )
        _warn(warn_msgs, msg)
    if hi2 < 0:
        msg = (
            f"{context}: viscous coefficient {visc.value:.4g} N s/m is below the axis C = "
            f"{axis.C:g} N s/m: friction sigma2 written as 0 (C already holds the viscous drag)"
        )
        _warn(warn_msgs, msg)
    friction_fields = {
        "model": "stribeck",
        "Fc": p["Fc"],
        "Fs": max(p["Fs"], p["Fc"]),
        "vs": p["vs"],
        "sigma2": max(s2, 0.0),
        "F0": p["F0"],
    }
    problems = _physical_problems(est, context)
    if not res.success:
        problems.append(f"{context}: the curve fit did not converge: {res.message}")
    vv = np.geomspace(speed.min() / 3, speed.max() * 1.5, 200)
    vv = np.r_[-vv[::-1], vv]
    return FitReport(
        experiment="static",
        estimates=est,
        assumed=assumed,
        warnings=msgs + warn_msgs,
        axis_fields={},
        friction_fields=friction_fields,
        residual_rms=float(np.sqrt(np.mean((model(p, v_j) - F_j) ** 2))),
        residual_unit="N",
        n_used=len(plateaus),
        **_outcome(res, data),
        curves={
            "v": v_j,
            "force": F_j,
            "stderr": se_j,
            "model": model(p, v_j),
            "residual": model(p, v_j) - F_j,
            "curve_v": vv,
            "curve_force": model(p, vv),
            "plateau_position": np.array(y_j),
            "offset": np.array(p["F0"]),
        },
        problems=problems,
        details=details,
    )
