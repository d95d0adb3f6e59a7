"""Dynamic friction fit: LuGre beta0 (= sigma0) and beta1, eqs. (4)-(6)."""

from __future__ import annotations

import math

import numpy as np

from servogantry.identification.data import MAX_PRESLIDING_SPAN, ExperimentData
from servogantry.identification.experiments.virtual import simulate_open_loop
from servogantry.identification.fitting.least_squares import _best_fit, least_squares_fit
from servogantry.identification.fitting.report import (
    NOT_IDENTIFIED,
    Estimate,
    FitReport,
    UnusableFitError,
    _outcome,
    _warn,
)
from servogantry.identification.fitting.signals import _check_experiment, _check_signals
from servogantry.identification.fitting.static import steady_state_levels
from servogantry.models.friction import FrictionModel, LuGre
from servogantry.models.parameters import Axis
from servogantry.simulation.engine import Integrator

__all__ = ["fit_dynamic"]

#: The dynamic fit needs the presliding displacement to span this many
#: resolution steps (encoder step or residual RMS, the larger).
MIN_PRESLIDING_RESOLUTION = 10.0
#: ... and the LuGre model to explain this fraction of the position variance.
MIN_EXPLAINED = 0.9


#: A presliding record moves at most this many bristle lengths ``Fs / sigma0``.
PRESLIDING_SPAN_FACTOR = 20.0


def _refuse_beyond_presliding(F, y, friction, static, context) -> None:
    """Refuse a record that slides (:class:`UnusableFitError`), given a friction to judge by."""
    if friction is None:
        return
    Fs = max(static["Fs"], static["Fc"])
    peak = float(np.max(np.abs(F)))
    if peak > Fs:
        raise UnusableFitError(
            f"{context}: the force reaches {peak:.4g} N, beyond the break-away level Fs = "
            f"{Fs:.4g} N of the friction given: the stage slides, and presliding parameters "
            "fitted to it mean nothing; record force steps below Fs (docs/identification.md)"
        )
    if friction.is_dynamic:
        p = friction.to_array()
        span = PRESLIDING_SPAN_FACTOR * Fs / p[1]
        what = f"{PRESLIDING_SPAN_FACTOR:g} bristle lengths Fs / sigma0"
    else:
        span = MAX_PRESLIDING_SPAN
        what = "the presliding range of a record"
    travel = float(np.ptp(y))
    if travel > span:
        raise UnusableFitError(
            f"{context}: the position moves {travel:.4g} m, beyond {what} ({span:.4g} m): "
            "the record leaves presliding; fit it with the static or inverse fit"
        )


def fit_dynamic(
    data: ExperimentData,
    *,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    initial: LuGre | None = None,
    substeps: int = 2,
    max_nfev: int = 60,
) -> FitReport:
    """Fit the LuGre ``beta0`` and ``beta1`` to a presliding record.

    Simulation-error least squares: the recorded command drives the
    compiled simulator of eqs. (1), (4)-(6) (``servogantry.simulate``, zero-
    order hold, the known stage ``axis``), and the simulated position is
    compared with the measured one, a constant offset removed (the encoder
    zero is arbitrary). The static part (``Fc, Fs, vs, sigma2``) is that
    of ``friction`` (from the static fit). ``sigma0`` is tied to ``beta0``:
    with the split stiffness only ``beta0`` and the steady-state levels
    ``beta0/sigma0 Fc``, ``beta0/sigma0 Fs`` are observable (substituting
    ``z = (sigma0 / beta0) z~`` turns eqs. (4)-(5) into the same model with
    sigma0 = beta0), so the fit reports the equivalent LuGre with
    ``sigma0 = beta0`` and the steady-state levels of the static fit.

    If the friction is static (no presliding, e.g. Stribeck), the response
    does not depend on ``beta0`` or ``beta1`` in the LuGre sense and both
    are flagged as not identified; no LuGre model is then written.

    Parameters
    ----------
    data : ExperimentData
        A presliding experiment (force steps below the Coulomb level).
    axis : Axis, optional
        The stage, ``M, C, K, K_F, K_u`` (from the plant fit); default
        ``Axis()``.
    friction : FrictionModel, optional
        Source of the static levels ``Fc, Fs, vs, sigma2`` (from the static
        fit); default ``LuGre()``.
    initial : LuGre, optional
        Initial guess of ``beta0``, ``beta1`` (default: ``beta0`` from the
        largest step's displacement, ``beta1`` for damping ratio 0.5).
    substeps : int
        RK4 sub-steps per sample of the fitting simulation; >= 1.
    max_nfev : int
        Simulation budget of the search; >= 5.

    Returns
    -------
    FitReport
        Estimates ``beta0, beta1`` (and ``sigma0`` tied to beta0).

    Raises
    ------
    UnusableFitError
        With a ``friction`` given: a force beyond its break-away level ``Fs``
        (steady-state level; the stage slides, beta0 means nothing), or a motion
        beyond the presliding range (``PRESLIDING_SPAN_FACTOR Fs / sigma0`` of a
        dynamic model, else 1 mm); the message gives the numbers.
    """
    axis = axis or Axis()
    context = "dynamic fit"
    _check_signals(data, context)
    msgs = _check_experiment(data, "dynamic", context)
    static = steady_state_levels(friction or LuGre())
    Ts = data.Ts
    kfku = axis.K_F * axis.K_u
    command = data.force / kfku if data.force is not None else data.command
    y = data.position
    F = kfku * command
    _refuse_beyond_presliding(F, y, friction, static, context)
    # starting points: beta0 from the quasi-static compliance of the biggest step, beta1 for
    # damping ratios from 0.05 to 5 of the presliding mode sqrt(beta0 / M); the best of
    # those and the given guess start the search
    dy = float(np.ptp(y))
    dF = float(np.ptp(F))
    beta0_c = dF / dy - axis.K if dy > 0 and dF / dy > 2 * axis.K else 1e6
    beta0_c = min(max(beta0_c, 1e2), 1e10)
    grid = [
        {"beta0": beta0_c, "beta1": 2 * zeta * math.sqrt(beta0_c * axis.M)}
        for zeta in (0.05, 0.2, 0.5, 1.0, 2.0, 5.0)
    ]
    integrator = Integrator(substeps=substeps)
    cache: dict[tuple, np.ndarray] = {}

    def simulate_position(p: dict[str, float]) -> np.ndarray:
        key = (p["beta0"], p["beta1"])
        if key not in cache:
            model = LuGre(
                sigma0=p["beta0"],
                beta0=p["beta0"],
                beta1=p["beta1"],
                Fc=static["Fc"],
                Fs=max(static["Fs"], static["Fc"]),
                vs=static["vs"],
                sigma2=static["sigma2"],
            )
            r = simulate_open_loop(
                command,
                Ts,
                axis,
                model,
                integrator=integrator,
                initial_state=(float(y[0]), 0.0, 0.0),
            )
            if not r.success or len(r.time) != y.size:
                cache[key] = np.full(y.size, 1.0)  # diverged: a large residual
            else:
                cache[key] = r["position"]
        return cache[key]

    def residuals(p: dict[str, float]) -> np.ndarray:
        e = simulate_position(p) - y
        return e - e.mean()

    units = {"beta0": "N/m", "beta1": "N s/m"}
    costs = [float(np.sum(residuals(g) ** 2)) for g in grid]
    starts = [grid[int(np.argmin(costs))]]
    if initial is not None:
        starts.append({"beta0": initial.beta0, "beta1": max(initial.beta1, 1e-4)})
    levels = np.unique(y)
    step = float(np.min(np.diff(levels))) if levels.size > 1 else 0.0
    if np.ptp(y) < MIN_PRESLIDING_RESOLUTION * step:
        # no displacement worth the name: a short search only, to report what it finds
        max_nfev = min(max_nfev, 3)
    est, warn_msgs, res = _best_fit(
        starts,
        lambda start: least_squares_fit(
            residuals,
            start,
            units=units,
            positive=("beta0", "beta1"),
            bounds={"beta0": (1e1, 1e10), "beta1": (1e-4, 1e6)},
            diff_step=1e-3,
            max_nfev=max_nfev,
            correlated=True,
            x_scale=1.0,
            residual_scale=max(float(np.std(y)), 1e-12),
            context=context,
        ),
    )
    b0 = est["beta0"]
    est["sigma0"] = Estimate(
        "sigma0",
        b0.value,
        b0.stderr,
        b0.low,
        b0.high,
        "N/m",
        b0.identified,
        "tied to beta0 (only beta0 g / sigma0 is observable)",
        derived=True,
    )
    p = {k: e.value for k, e in est.items()}
    fitted = simulate_position({"beta0": p["beta0"], "beta1": p["beta1"]})
    offset = float(np.mean(fitted - y))
    resid = fitted - offset - y
    # presliding must be resolved and explained, or beta0 and beta1 mean nothing
    resolution = max(step, float(np.sqrt(np.mean(resid**2))))
    elastic = float(np.max(np.abs(F - F[0]))) / (p["beta0"] + axis.K)
    dev = y - y.mean()
    explained = 1.0 - float(resid @ resid) / float(dev @ dev) if np.any(dev) else 0.0
    problems = []
    if elastic < MIN_PRESLIDING_RESOLUTION * resolution:
        problems.append(
            f"the fitted presliding displacement F/beta0 = {elastic:.3g} m is below "
            f"{MIN_PRESLIDING_RESOLUTION:g} times the resolution {resolution:.3g} m (encoder step "
            "or residual): no presliding is resolved"
        )
    if explained < MIN_EXPLAINED:
        problems.append(
            f"the LuGre model explains only {explained:.1%} of the position variance "
            f"(< {MIN_EXPLAINED:.0%})"
        )
    for text in problems:
        msg = f"{context}: beta0, beta1 not identified: {text}"
        _warn(warn_msgs, msg)
    if problems:
        for n in ("beta0", "beta1", "sigma0"):
            est[n] = est[n].flagged(NOT_IDENTIFIED, "; ".join(problems))
    friction_fields = None
    if est["beta0"].identified:
        friction_fields = {
            "model": "lugre",
            "sigma0": p["beta0"],
            "beta0": p["beta0"],
            "beta1": p["beta1"],
            "Fc": static["Fc"],
            "Fs": max(static["Fs"], static["Fc"]),
            "vs": static["vs"],
            "sigma2": static["sigma2"],
        }
    else:
        msg = f"{context}: beta0 not identified: no LuGre model written (friction left as is)"
        _warn(warn_msgs, msg)
    assumed = {
        "M": axis.M,
        "C": axis.C,
        "K": axis.K,
        "K_F": axis.K_F,
        "K_u": axis.K_u,
        **{f"{k}_static": v for k, v in static.items()},
    }
    return FitReport(
        experiment="dynamic",
        estimates=est,
        assumed=assumed,
        warnings=msgs + warn_msgs,
        axis_fields={},
        friction_fields=friction_fields,
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        residual_unit="m",
        n_used=int(y.size),
        **_outcome(res, data),
        curves={
            "time": data.time,
            "measured": y,
            "model": fitted - offset,
            "residual": resid,
            "force": F,
        },
    )
