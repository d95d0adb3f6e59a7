"""The least-squares core of every fit: estimates, intervals, identifiability.

:func:`least_squares_fit` runs :func:`scipy.optimize.least_squares` and
turns the Jacobian at the solution into standard errors and 95 % intervals;
the covariance and the identifiability checks are those of
:mod:`servogantry.identification.fitting`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence

import numpy as np
from scipy import optimize, stats

from servogantry.identification.fitting.report import (
    CONFIDENCE,
    Estimate,
    IdentifiabilityWarning,
)
from servogantry.models.base import ParameterError

__all__ = ["confounded", "least_squares_fit", "poorly_identifiable"]

#: A Jacobian column (in units of one relative parameter change) below this
#: fraction of the largest one counts as "near zero".
JACOBIAN_TOLERANCE = 1e-6
#: A singular value of the column-normalised Jacobian below this fraction of the
#: largest is a direction the data do not determine.
SINGULAR_TOLERANCE = 1e-6
#: Parameters whose estimates correlate beyond this are confounded.
MAX_CORRELATION = 0.99
#: A parameter takes part in a flat direction when its share of the unit singular
#: vector exceeds this.
NULL_SHARE = 0.1


def confounded(
    J: np.ndarray, names: Sequence[str]
) -> tuple[dict[str, set[str]], set[str], np.ndarray]:
    """The parameters the data do not tell apart, from a Jacobian ``J`` (n x p).

    The columns are normalised to unit length (the result does not depend on the
    parameters' units); a singular value below :data:`SINGULAR_TOLERANCE` of the
    largest is a direction the data do not determine, and every parameter with a
    share above :data:`NULL_SHARE` of it is confounded with the others in it; a pair
    whose estimates correlate beyond :data:`MAX_CORRELATION` is confounded too.

    Returns
    -------
    partners : dict of str to set of str
        Each confounded parameter's partners (empty set: alone in a flat direction).
    flat : set of str
        The parameters in a flat direction (their interval is unbounded).
    correlation : array (p, p)
        Correlation of the estimates (NaN where undetermined).
    """
    J = np.asarray(J, dtype=np.float64)
    p = J.shape[1]
    col = np.linalg.norm(J, axis=0)
    live = np.flatnonzero(col > 0)
    partners: dict[str, set[str]] = {}
    flat: set[str] = {names[i] for i in range(p) if col[i] == 0}
    for n in flat:
        partners[n] = set()
    corr = np.full((p, p), np.nan)
    if live.size == 0:
        return partners, flat, corr
    Jn = J[:, live] / col[live]
    _, sv, Vt = np.linalg.svd(Jn, full_matrices=False)
    for k in np.flatnonzero(sv < SINGULAR_TOLERANCE * sv[0]):
        members = {names[live[i]] for i in np.flatnonzero(np.abs(Vt[k]) > NULL_SHARE)}
        flat |= members
        for n in members:
            partners.setdefault(n, set()).update(members - {n})
    keep = sv >= SINGULAR_TOLERANCE * sv[0]
    if np.any(keep):
        # covariance up to scale of the determined part, and the correlation of all
        # pairs (a flat direction's parameters get a huge variance and no correlation)
        inv = (Vt[keep].T / sv[keep] ** 2) @ Vt[keep]
        d = np.sqrt(np.maximum(np.diag(inv), 1e-300))
        c = inv / np.outer(d, d)
        corr[np.ix_(live, live)] = c
        for a, b in zip(*np.nonzero(np.triu(np.abs(c) > MAX_CORRELATION, 1)), strict=True):
            na, nb = names[live[a]], names[live[b]]
            if na in flat or nb in flat:
                continue
            partners.setdefault(na, set()).add(nb)
            partners.setdefault(nb, set()).add(na)
    return partners, flat, corr


def _integrated_autocorrelation(r: np.ndarray) -> float:
    """``1 + 2 sum_k rho_k`` up to the first non-positive lag (>= 1)."""
    r = r - r.mean()
    n = r.size
    if n < 20 or not np.any(r):
        return 1.0
    spec = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[:n]
    acf /= acf[0]
    tau = 1.0
    for k in range(1, min(n // 2, 100_000)):
        if acf[k] <= 0.0:
            break
        tau += 2.0 * acf[k]
    return float(tau)


def least_squares_fit(
    residuals: Callable[[dict[str, float]], np.ndarray],
    initial: dict[str, float],
    *,
    units: dict[str, str],
    positive: Sequence[str] = (),
    bounds: dict[str, tuple[float, float]] | None = None,
    nuisance: Sequence[str] = (),
    loss: str = "linear",
    f_scale: float = 1.0,
    correlated: bool = False,
    diff_step: float | None = None,
    max_nfev: int | None = None,
    x_scale: str | float = "jac",
    residual_scale: float = 1.0,
    nonnegative: Sequence[str] = (),
    hints: dict[str, str] | None = None,
    signed: Sequence[str] = (),
    context: str = "",
) -> tuple[dict[str, Estimate], list[str], optimize.OptimizeResult]:
    """Least squares with intervals and identifiability checks.

    Parameters
    ----------
    residuals : callable
        ``residuals(params) -> r``, ``params`` a dict name -> value, ``r`` a
        1-D array (model minus data).
    initial : dict of str to float
        Initial guess; its order is the parameter order.
    units : dict of str to str
        SI unit of each parameter.
    positive : sequence of str
        Parameters searched in ``log`` (strictly positive, scale-free);
        their interval is ``exp(log(value) +- t s)``.
    bounds : dict of str to (float, float), optional
        Search bounds (in the parameter's own unit).
    nuisance : sequence of str
        Parameters not checked for identifiability.
    loss : str
        ``least_squares`` loss (``"linear"``, ``"soft_l1"``, ``"huber"``, ...).
    f_scale : float
        Residual scale of the robust loss (unit of ``r``).
    correlated : bool
        Residuals are correlated in sample order: inflate the covariance by
        their integrated autocorrelation.
    diff_step : float, optional
        Relative finite-difference step of the Jacobian.
    max_nfev : int, optional
        Evaluation budget.
    x_scale : "jac" or float
        Variable scaling of the search (``least_squares``); 1.0 suits
        parameters that are all searched in log.
    residual_scale : float
        Typical size of the residuals (their unit); the search works on
        ``r / residual_scale`` so that its tolerances are relative (estimates
        and intervals do not depend on it).
    nonnegative : sequence of str
        Parameters that are physical only when >= 0 (mass, friction levels,
        viscous coefficients): a negative estimate is NOT IDENTIFIED, never
        reported as identified (bound them at 0 to enforce the sign).
    hints : dict of str to str, optional
        Why a partner confounds (``{"F0": "one direction only"}``), appended to
        the note of a parameter confounded with it.
    signed : sequence of str
        Parameters whose true value may well be 0 (an offset): not flagged for an
        interval wider than the estimate, only for the other reasons.
    context : str
        Prefix of the warning messages (e.g. ``"dynamic fit"``).

    Returns
    -------
    estimates : dict of str to Estimate
    messages : list of str
        Identifiability messages (also issued as :class:`IdentifiabilityWarning`).
    result : scipy.optimize.OptimizeResult
        The raw ``least_squares`` result.

    Notes
    -----
    A parameter in a direction the data do not determine (:func:`confounded`)
    is NOT IDENTIFIED with its partners named, and its interval is
    ``(-inf, inf)``: the pseudo-inverse would otherwise give it a tight one.
    """
    names = list(initial)
    bounds = bounds or {}
    logs = np.array([n in positive for n in names])
    for n in names:
        if n in positive and not initial[n] > 0:
            raise ParameterError(f"{context}: initial {n} = {initial[n]!r}: must be > 0")

    def to_x(p: dict[str, float]) -> np.ndarray:
        return np.array([math.log(p[n]) if lg else p[n] for n, lg in zip(names, logs, strict=True)])

    def to_p(x: np.ndarray) -> dict[str, float]:
        return {
            n: (math.exp(v) if lg else float(v)) for n, v, lg in zip(names, x, logs, strict=True)
        }

    lo = np.array([-np.inf] * len(names))
    hi = np.array([np.inf] * len(names))
    for i, n in enumerate(names):
        if n in bounds:
            b0, b1 = bounds[n]
            lo[i] = math.log(b0) if logs[i] and b0 > 0 else (-np.inf if logs[i] else b0)
            hi[i] = math.log(b1) if logs[i] else b1
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    margin = 1e-9 * np.maximum(span, 1e-300)
    x0 = np.clip(to_x(initial), lo + margin, hi - margin)
    if not residual_scale > 0:
        raise ParameterError(f"{context}: residual_scale = {residual_scale!r}: must be > 0")
    f_scale = f_scale / residual_scale
    size = []  # the residuals' length, from the first evaluation (at the finite x0)

    def scaled_residuals(x: np.ndarray) -> np.ndarray:
        try:
            p = to_p(x)
        except OverflowError:
            # a trial step took a log-parameter beyond the float range: non-finite
            # residuals make the trust-region search reject the step and shrink
            return np.full(size[0], np.inf)
        r = residuals(p) / residual_scale
        if not size:
            size.append(np.size(r))
        return r

    res = optimize.least_squares(
        scaled_residuals,
        x0,
        bounds=(lo, hi),
        loss=loss,
        f_scale=f_scale,
        x_scale=x_scale,
        diff_step=diff_step,
        max_nfev=max_nfev,
    )
    p = to_p(res.x)
    r = res.fun
    # IRLS weights of the robust loss: rho'(z), z = (r / f_scale)^2
    z = (r / f_scale) ** 2
    rho = np.ones_like(r) if loss == "linear" else _rho_prime(loss, z)
    # the raw Jacobian: res.jac is rescaled by the robust loss
    J = _raw_jacobian(res, loss, f_scale)
    n_res, n_par = J.shape
    dof = max(n_res - n_par, 1)
    s2 = float(np.sum(rho * r * r) / dof)
    JW = J * np.sqrt(rho)[:, None]
    col = np.linalg.norm(JW, axis=0)
    # a column in units of a relative change of the parameter
    rel_col = col * np.array(
        [1.0 if lg else max(abs(v), 1e-300) for lg, v in zip(logs, res.x, strict=True)]
    )
    A = JW.T @ JW
    cov = s2 * np.linalg.pinv(A, rcond=1e-13, hermitian=True)
    if correlated:
        cov *= _integrated_autocorrelation(r)
    tq = float(stats.t.ppf(0.5 + CONFIDENCE / 2, dof))
    estimates: dict[str, Estimate] = {}
    messages: list[str] = []
    biggest = float(np.max(rel_col)) if rel_col.size else 0.0
    partners, flat, corr = confounded(JW, names)
    res.correlation = corr
    hints = hints or {}
    for i, n in enumerate(names):
        sd = math.sqrt(cov[i, i]) if cov[i, i] > 0 else math.inf
        if logs[i]:
            value = p[n]
            low = math.exp(res.x[i] - tq * sd) if math.isfinite(sd) else 0.0
            high = math.exp(min(res.x[i] + tq * sd, 700.0)) if math.isfinite(sd) else math.inf
            stderr = value * sd
        else:
            value = p[n]
            low, high, stderr = value - tq * sd, value + tq * sd, sd
        reasons = []
        if rel_col[i] <= JACOBIAN_TOLERANCE * biggest or col[i] == 0.0:
            reasons.append("its Jacobian column is near zero (the data do not depend on it)")
        elif n in partners:
            with_ = sorted(partners[n])
            if with_:
                why = "; ".join(sorted({hints[w] for w in with_ if w in hints}))
                reasons.append(
                    f"confounded with {', '.join(with_)}"
                    + (f": {why}" if why else "")
                    + ("" if n in flat else f" (|correlation| > {MAX_CORRELATION:g})")
                )
            else:
                reasons.append("the data do not determine it (a flat direction)")
        if n in flat:
            low, high, stderr = -math.inf, math.inf, math.inf
        if n in nonnegative and value < 0:
            reasons.append(f"non-physical: {value:.4g} {units[n]} < 0")
        if res.active_mask[i] != 0:
            reasons.append("it ended at a bound of the search")
        if (high - low) > abs(value) and n not in flat and n not in signed:
            reasons.append(
                f"its {CONFIDENCE:.0%} interval [{low:.4g}, {high:.4g}] {units[n]} is wider "
                "than the estimate"
            )
        identified = n in nuisance or not reasons
        note = "; ".join(reasons) if reasons and n not in nuisance else ""
        estimates[n] = Estimate(
            n, value, stderr, low, high, units[n], identified, note, n in nuisance
        )
        if not identified:
            msg = poorly_identifiable(estimates[n], context)
            messages.append(msg)
            warnings.warn(msg, IdentifiabilityWarning, stacklevel=3)
    res.covariance = cov  # in the search coordinates (log for ``positive``)
    return estimates, messages, res


def poorly_identifiable(e: Estimate, context: str = "") -> str:
    """The message of a parameter not identified: its note and its estimate."""
    where = f"{context}: " if context else ""
    return f"{where}{e.name} is poorly identifiable: {e.note} (estimate {e.value:.4g} {e.unit})"


def _best_fit(starts: Sequence[dict[str, float]], run: Callable[[dict[str, float]], tuple]):
    """Run ``least_squares_fit`` (via ``run``) from each start; keep the lowest cost.

    Only the kept run's warnings are re-issued.
    """
    best = None
    for start in starts:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fit = run(start)
        if best is None or fit[2].cost < best[0][2].cost:
            best = (fit, caught)
    fit, caught = best
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=3)
    return fit


def _rho_prime(loss: str, z: np.ndarray) -> np.ndarray:
    if loss == "soft_l1":
        return 1.0 / np.sqrt(1.0 + z)
    if loss == "huber":
        return np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1e-300)))
    if loss == "cauchy":
        return 1.0 / (1.0 + z)
    if loss == "arctan":
        return 1.0 / (1.0 + z * z)
    raise ParameterError(f"loss = {loss!r}: one of linear, soft_l1, huber, cauchy, arctan")


def _raw_jacobian(res: optimize.OptimizeResult, loss: str, f_scale: float) -> np.ndarray:
    """Undo least_squares' robust rescaling of the Jacobian (``J_s = sqrt(rho' + 2 z rho'') J``)."""
    J = np.asarray(res.jac, dtype=np.float64)
    if loss == "linear":
        return J
    z = (res.fun / f_scale) ** 2
    rho1 = _rho_prime(loss, z)
    eps = 1e-6 * np.maximum(z, 1e-12)
    rho2 = (_rho_prime(loss, z + eps) - rho1) / eps
    scale = rho1 + 2.0 * z * rho2
    scale = np.where(scale > 1e-12, scale, 1e-12)
    return J / np.sqrt(scale)[:, None]


def _robust_scale(r: np.ndarray) -> float:
    """``1.4826 MAD``, floored for exact data."""
    mad = float(np.median(np.abs(r - np.median(r))))
    return max(1.4826 * mad, 1e-12 * (float(np.max(np.abs(r))) + 1e-300))
