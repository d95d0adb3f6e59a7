"""The inverse-dynamics model: its parameters, regression columns and written fields.

``F - K y = M a + f(v) + F0`` is linear in every parameter but ``vs``
(:func:`.fit_inverse_dynamics`); the columns here are shared with the split
check and the output-error fit, and :func:`friction_fields` turns fitted
values into a parameter file's friction section.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from servogantry.identification.fitting.filtered_columns import filtered_design
from servogantry.identification.fitting.inverse_signals import InverseSignals
from servogantry.identification.fitting.report import Estimate
from servogantry.models.parameters import Axis

__all__ = ["friction_fields"]

#: Parameters physical only when >= 0.
NONNEGATIVE = ("M", "Fc", "Fs", "viscous", "Fc_neg", "Fs_neg", "viscous_neg")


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


#: Multiple of the attenuation ``rho`` added to the mass's interval (upward).
ATTENUATION_MARGIN = 1.0


def attenuation_bound(sig: InverseSignals) -> float:
    """Errors-in-variables attenuation bound of the mass: ``rho = var(noise in a) / var(a)``.

    The measurement noise in the acceleration column (:func:`inverse_signals`'s
    ``a_noise_var``: the motion's noise propagated through the fit's filter and
    differences) dilutes the regression's slope: ``M`` comes out low by about
    ``M rho``; over the fitted samples.
    """
    var_a = float(np.var(sig.a)) if sig.a.size > 1 else 0.0
    if not var_a > 0 or not math.isfinite(sig.a_noise_var):
        return 0.0
    return float(min(sig.a_noise_var / var_a, 1.0))


def with_attenuation_bound(e: Estimate, rho: float) -> Estimate:
    """``e`` (the mass) with its interval extended upward by ``|M| rho`` (the bias is low)."""
    if not (rho > 0 and math.isfinite(e.high) and math.isfinite(e.value)):
        return e
    bound = ATTENUATION_MARGIN * abs(e.value) * rho
    note = (
        "interval includes the errors-in-variables bound of the encoder noise in the "
        f"acceleration: {100.0 * ATTENUATION_MARGIN * rho:.2g} % (upward: the bias is low)"
    )
    return replace(e, high=e.high + bound, note="; ".join(n for n in (e.note, note) if n))
