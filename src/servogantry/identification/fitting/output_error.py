"""Output-error refinement: simulate the record, fit the simulated to the measured motion.

No measured signal is differentiated: the measured force (or ``K_F K_u u``)
drives

``M y'' = F - f(y') - F0 - K y``

(the static friction map of :mod:`.inverse_dynamics`, levels per direction,
sticking at rest while ``|F - F0 - K y|`` stays below the break-away level of
its direction) over segments of ``segment`` seconds, each started from the
measured state (multiple shooting: a free mass does not drift over a long
record), and the simulated position (the velocity, when the record has only a
velocity) is compared with the measured one. The simulation is a compiled,
allocation-free kernel (semi-implicit Euler, ``substeps`` per sample).
"""

from __future__ import annotations

import math
import warnings

import numba as nb
import numpy as np

from servogantry.compiled import LOOP
from servogantry.identification.data import ExperimentData
from servogantry.identification.fitting.checks import goodness_of_fit, noise_level
from servogantry.identification.fitting.inverse_model import (
    NONNEGATIVE,
    _axis_fields,
    _physical_problems,
    friction_fields,
)
from servogantry.identification.fitting.inverse_signals import _use_velocity, inverse_signals
from servogantry.identification.fitting.least_squares import least_squares_fit
from servogantry.identification.fitting.report import FitReport, UnusableFitError, _outcome
from servogantry.identification.fitting.signals import _check_signals, _force
from servogantry.identification.fitting.start_values import UNITS
from servogantry.identification.fitting.starts import resolve_start
from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis

__all__ = ["refine_output_error", "simulate_segments"]

#: The packed parameters of the kernel.
_M, _K, _F0, _FC, _FS, _VS, _C, _FCN, _FSN, _CN = range(10)
FITTED = ("M", "Fc", "Fs", "vs", "viscous", "Fc_neg", "Fs_neg", "viscous_neg", "F0")


@nb.njit(**LOOP)
def _friction(v, th):
    """Static friction map [N] at ``v != 0`` (levels per direction)."""
    w = v / th[_VS]
    e = math.exp(-(w * w))
    if v > 0.0:
        return th[_FC] + (th[_FS] - th[_FC]) * e + th[_C] * v
    return -(th[_FCN] + (th[_FSN] - th[_FCN]) * e) + th[_CN] * v


@nb.njit(**LOOP)
def _segments_kernel(F, starts, stops, y0, v0, th, Ts, substeps, hold, out_y, out_v):
    h = Ts / substeps
    for s in range(starts.shape[0]):
        y = y0[s]
        v = v0[s]
        i0 = starts[s]
        i1 = stops[s]
        out_y[i0] = y
        out_v[i0] = v
        for i in range(i0, i1 - 1):
            for j in range(substeps):
                f = F[i] if hold else F[i] + (F[i + 1] - F[i]) * ((j + 0.5) / substeps)
                fa = f - th[_F0] - th[_K] * y
                if v == 0.0:
                    # at rest: break away once the force exceeds its direction's level
                    if fa > th[_FS]:
                        a = (fa - th[_FS]) / th[_M]
                    elif fa < -th[_FSN]:
                        a = (fa + th[_FSN]) / th[_M]
                    else:
                        a = 0.0
                    vn = v + h * a
                else:
                    vn = v + h * (fa - _friction(v, th)) / th[_M]
                    if vn * v < 0.0:
                        vn = 0.0  # friction stops the stage, it does not reverse it
                y += h * vn
                v = vn
            out_y[i + 1] = y
            out_v[i + 1] = v


def simulate_segments(
    force: np.ndarray,
    Ts: float,
    params: dict[str, float],
    starts: np.ndarray,
    stops: np.ndarray,
    y0: np.ndarray,
    v0: np.ndarray,
    *,
    K: float = 0.0,
    substeps: int = 4,
    hold: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Simulate each segment ``[starts[k], stops[k])`` from ``(y0[k], v0[k])``.

    ``params`` holds ``M, Fc, viscous`` and optionally ``Fs, vs, Fc_neg, Fs_neg,
    viscous_neg, F0`` (missing: symmetric levels, no Stribeck hump, no offset);
    ``hold``: the force is held over each sample (a command), else linear between
    samples (a measured force). Returns the position [m] and velocity [m/s] at
    every sample of the segments (others 0).
    """
    th = np.empty(10)
    th[_M] = params["M"]
    th[_K] = K
    th[_F0] = params.get("F0", 0.0)
    th[_FC] = params["Fc"]
    th[_FS] = params.get("Fs", params["Fc"])
    th[_VS] = params.get("vs", 1.0)
    th[_C] = params["viscous"]
    th[_FCN] = params.get("Fc_neg", th[_FC])
    th[_FSN] = params.get("Fs_neg", th[_FCN] if "Fc_neg" in params else th[_FS])
    th[_CN] = params.get("viscous_neg", th[_C])
    if not (th[_M] > 0 and th[_VS] > 0 and np.all(np.isfinite(th))):
        n = force.size
        return np.full(n, np.inf), np.full(n, np.inf)
    out_y = np.zeros(force.size)
    out_v = np.zeros(force.size)
    _segments_kernel(
        np.ascontiguousarray(force, dtype=np.float64), np.asarray(starts, dtype=np.int64),
        np.asarray(stops, dtype=np.int64), np.asarray(y0, dtype=np.float64),
        np.asarray(v0, dtype=np.float64), th, float(Ts), int(substeps), bool(hold), out_y, out_v,
    )  # fmt: skip
    return out_y, out_v


def refine_output_error(
    data: ExperimentData,
    start: object = "inverse",
    *,
    axis: Axis | None = None,
    mass: float | None = None,
    segment: float = 0.1,
    substeps: int = 4,
    window: tuple[float | None, float | None] | None = None,
    max_nfev: int = 200,
) -> FitReport:
    """Refine a friction fit by output error (simulation).

    Parameters
    ----------
    data : ExperimentData
        The record (force column, else command with ``K_F K_u`` of ``axis``).
    start : "inverse", FitReport, mapping, parameter file or ``NAME=VALUE,...``
        Starting values (:func:`.resolve_start`); default the inverse-dynamics
        fit of the record. The parameters it names (of ``M, Fc, Fs, vs, viscous,
        Fc_neg, Fs_neg, viscous_neg, F0``) are fitted; ``M`` is fitted only when
        the start has it and ``mass`` is None.
    axis : Axis, optional
        ``K_F K_u`` (command-only record), ``K`` (spring), ``C`` (split of the
        viscous term in the friction written); default: gains of ``Axis()``,
        ``K = 0``, ``C = 0``.
    mass : float, optional
        Moving mass [kg] taken as known; > 0.
    segment : float
        Length of each simulated segment [s]; > 0 and at least 10 samples. Below
        the Stribeck velocity friction falls with speed and the replayed stage is
        unstable with the time constant ``M / |d f / d v|`` (tens of ms on a
        ball screw): a segment of a few of those at most.
    substeps : int
        Euler sub-steps per sample; 1 to 64.
    window : (float or None, float or None), optional
        Fit only ``start <= t < stop`` [s].
    max_nfev : int
        Simulation budget of the search; >= 5.

    Returns
    -------
    FitReport
        Experiment ``"output_error"``; residual on position [m] (velocity [m/s]
        for a velocity-only record).
    """
    context = "output-error fit"
    _check_signals(data, context)
    if not (isinstance(segment, int | float) and segment > 0 and segment >= 10 * data.Ts):
        raise ParameterError(
            f"{context}: segment = {segment!r}: a length > 0 s of at least 10 samples "
            f"({10 * data.Ts:g} s)"
        )
    if not (isinstance(substeps, int) and 1 <= substeps <= 64):
        raise ParameterError(f"{context}: substeps = {substeps!r}: an integer from 1 to 64")
    if mass is not None and not (isinstance(mass, int | float) and mass > 0):
        raise ParameterError(f"{context}: mass = {mass!r}: a number > 0 kg, or None")
    if not (isinstance(max_nfev, int) and max_nfev >= 5):
        raise ParameterError(f"{context}: max_nfev = {max_nfev!r}: an integer >= 5")
    if window is not None:
        data = data.window(*window)
        _check_signals(data, context)
    if isinstance(start, str) and start == "inverse":
        from servogantry.identification.fitting.inverse_dynamics import fit_inverse_dynamics

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = fit_inverse_dynamics(data, axis=axis, mass=mass, split=False)
    guess = resolve_start(start, data, axis, f"{context}: start") or {}
    if mass is not None:
        guess["M"] = float(mass)
    elif "M" not in guess and axis is not None:
        guess["M"] = axis.M
    missing = [n for n in ("M", "Fc", "viscous") if n not in guess]
    if missing:
        raise ParameterError(
            f"{context}: the start has no {', '.join(missing)}: give them (e.g. "
            "'M=24.7,Fc=20,viscous=100'), a mass, or start from the inverse fit"
        )
    names = [n for n in FITTED if n in guess and not (n == "M" and mass is not None)]
    x0 = {n: guess[n] for n in names}
    fixed = {n: guess[n] for n in guess if n not in names}
    for n in ("Fc", "Fs", "Fc_neg", "Fs_neg", "vs"):
        if n in x0 and not x0[n] > 0:
            x0[n] = 1e-3 if n == "vs" else max(abs(x0[n]), 1e-3)
    Ts = data.Ts
    K = axis.K if axis is not None else 0.0
    sig = inverse_signals(data, axis, context=context)
    by_velocity = _use_velocity(data)
    measured = data.velocity if by_velocity else data.position
    n = measured.size
    edge = int(math.ceil(1.0 / (sig.cutoff_hz * Ts)))
    L = max(int(round(segment / Ts)), 10)
    bounds = np.arange(edge, n - edge, L)
    if bounds.size < 2:
        raise UnusableFitError(
            f"{context}: the record ({n} samples) holds no whole segment of {segment:g} s "
            "after the filter's edges: a longer record or a shorter segment"
        )
    starts = bounds[:-1]
    stops = bounds[1:] + 1  # each segment ends on the next one's start sample
    y0 = sig.y_full[starts]
    v0 = sig.v_full[starts]
    force = _force(data, axis or Axis())
    hold = data.force is None
    sel = np.concatenate([np.arange(a, b) for a, b in zip(starts, stops, strict=True)])

    def residuals(p):
        y, v = simulate_segments(force, Ts, {**fixed, **p}, starts, stops, y0, v0, K=K,
                                 substeps=substeps, hold=hold)  # fmt: skip
        r = (v if by_velocity else y)[sel] - measured[sel]
        return np.where(np.isfinite(r), r, 1e3)

    scale = max(float(np.std(measured[sel] - np.mean(measured[sel]))) * 1e-3, 1e-12)
    est, warn_msgs, res = least_squares_fit(
        residuals,
        x0,
        units={k: UNITS[k] for k in names},
        positive=tuple(k for k in ("vs",) if k in names),
        diff_step=1e-4,
        max_nfev=max_nfev,
        correlated=True,
        residual_scale=scale,
        nonnegative=NONNEGATIVE,
        signed=("F0",),
        hints={"F0": "the record does not separate the offset from the levels"},
        context=context,
    )
    p = {**fixed, **{k: e.value for k, e in est.items()}}
    r = residuals({k: e.value for k, e in est.items()})
    rms = float(np.sqrt(np.mean(r**2)))
    unit = "m/s" if by_velocity else "m"
    noise = noise_level(measured, sig.cutoff_hz, Ts)
    # the replayed force's noise, integrated twice, dominates the residual: the ratio to
    # the encoder noise is stated, not judged
    ratio, _ = goodness_of_fit(rms, noise, sig.cutoff_hz * 2 * Ts, unit, context)
    problems = _physical_problems(est, context)
    if not res.success:
        problems.append(f"{context}: the search did not converge: {res.message}")
    model = "stribeck" if "Fs" in p else "coulomb_viscous"
    y, v = simulate_segments(force, Ts, p, starts, stops, y0, v0, K=K, substeps=substeps,
                             hold=hold)  # fmt: skip
    sim = (v if by_velocity else y)[sel]
    return FitReport(
        experiment="output_error",
        estimates=est,
        assumed={**fixed, **({"K": K} if axis is not None else {})},
        warnings=warn_msgs,
        axis_fields=_axis_fields(p if "M" in names else {}, axis),
        friction_fields=friction_fields(p, model, axis.C if axis is not None else 0.0),
        residual_rms=rms,
        residual_unit=unit,
        n_used=int(sel.size),
        **_outcome(res, data),
        curves={
            "time": data.time[sel],
            "measured": measured[sel],
            "model": sim,
            "residual": sim - measured[sel],
            "force": force[sel],
        },
        problems=problems,
        details={
            "segment_s": float(segment),
            "segments": int(starts.size),
            "substeps": int(substeps),
            "residual_on": "velocity" if by_velocity else "position",
            "noise_rms": noise,
            "residual_to_noise": ratio,
        },
    )
