"""Synthetic records with the traits of real logs, from an independent simple model.

The truth is integrated by :func:`scipy.integrate.solve_ivp` from its own
friction function (smoothed sign), not by the code under test:

- :func:`accelerating_sweep`: one accelerating move in one direction, force
  from a load cell (noisy), velocity from the drive quantised to 1-rpm steps
  (0.33 mm/s), position integrated from that velocity; a rack and pinion.
- :func:`closed_loop_traverses`: a PD loop tracks traverses at several
  constant speeds each, in both directions; 1 kHz, encoder position and
  measured force.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from servogantry.identification import validate_frame

#: An asymmetric truth with an offset (the SI units of the fits).
TRUTH = {
    "M": 24.7,
    "Fc": 20.0,
    "Fs": 30.0,
    "vs": 0.01,
    "viscous": 100.0,
    "Fc_neg": 16.0,
    "Fs_neg": 24.0,
    "viscous_neg": 80.0,
    "F0": 3.0,
}
SYMMETRIC = {**TRUTH, "Fc_neg": 20.0, "Fs_neg": 30.0, "viscous_neg": 100.0, "F0": 0.0}
#: Width of the smoothed sign of the truth [m/s].
V_EPS = 1e-4


def friction(v, p):
    """The truth's steady-state friction plus offset [N] (smoothed sign)."""
    v = np.asarray(v, dtype=np.float64)
    e = np.exp(-((v / p["vs"]) ** 2))
    up = p["Fc"] + (p["Fs"] - p["Fc"]) * e + p["viscous"] * v
    down = -(p["Fc_neg"] + (p["Fs_neg"] - p["Fc_neg"]) * e) + p["viscous_neg"] * v
    w = 0.5 * (1.0 + np.tanh(v / V_EPS))
    return w * up + (1.0 - w) * down + p["F0"]


def _frame(t, y, F, v=None):
    cols = {"time": t, "position": y, "force": F}
    if v is not None:
        cols["velocity"] = v
    return pd.DataFrame(cols)


def accelerating_sweep(p=TRUTH, *, seed=0, Ts=1e-3, duration=4.0, noise=0.3, rpm_step=3.3e-4):
    """One accelerating move (v > 0): force ramps up, the stage accelerates from rest.

    Returns an ExperimentData with force [N] (load-cell noise ``noise`` N rms), the
    drive's velocity quantised to ``rpm_step`` m/s, and no position column (the
    reading layer integrates it).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, Ts)

    def force(tt):
        # break-away, then a force rising and wavering: acceleration varies on its own
        return p["Fs"] + 2.0 + 25.0 * tt / duration + 8.0 * np.sin(2 * np.pi * 0.7 * tt)

    def rhs(tt, s):
        v = s[1]
        fr = friction(v, p) if v > 0 else min(force(tt), p["Fs"] + p["F0"])
        return [v, (force(tt) - fr) / p["M"]]

    sol = solve_ivp(rhs, (t[0], t[-1]), [0.0, 1e-9], t_eval=t, max_step=Ts, rtol=1e-9,
                    atol=1e-12)  # fmt: skip
    v = np.round(sol.y[1] / rpm_step) * rpm_step
    F = force(t) + noise * rng.standard_normal(t.size)
    with _quiet():
        return validate_frame(_frame(t, None, F, v).drop(columns="position"), source="sweep")


def closed_loop_traverses(
    p=TRUTH, *, seed=0, Ts=1e-3, speeds=(0.005, 0.02, 0.08), phase=0.6, noise=0.2,
    encoder=1e-7, one_speed_per_traverse=False,
):  # fmt: skip
    """PD-controlled traverses: each traverse holds each of ``speeds`` for ``phase`` s,
    out (v > 0) then back (v < 0), twice; encoder quantised to ``encoder`` m. With
    ``one_speed_per_traverse``, each traverse pair runs one speed (out and back)."""
    rng = np.random.default_rng(seed)
    plan = []
    if one_speed_per_traverse:
        for s in speeds:
            plan += [s, -s]
    else:
        for _ in range(2):
            for sgn in (1.0, -1.0):
                plan += [sgn * s for s in speeds]
    T = phase * len(plan)
    t = np.arange(0.0, T, Ts)
    knots = np.arange(len(plan) + 1) * phase

    # reference velocity: smooth steps between the levels (0.05 s ramps)
    def vref(tt):
        k = np.clip(np.searchsorted(knots, tt, side="right") - 1, 0, len(plan) - 1)
        prev = np.where(k > 0, np.take(plan, np.maximum(k - 1, 0)), 0.0)
        frac = np.clip((tt - np.take(knots, k)) / 0.05, 0.0, 1.0)
        return prev + (np.take(plan, k) - prev) * frac

    tf = np.arange(0.0, T + Ts, Ts / 4)
    xref = np.concatenate(([0.0], np.cumsum(vref(tf[1:]) * (Ts / 4))))
    kp, kd = 4e5, 4e3

    def ctrl(tt, y, v):
        return kp * (np.interp(tt, tf, xref) - y) + kd * (vref(tt) - v)

    def rhs(tt, s):
        return [s[1], (ctrl(tt, s[0], s[1]) - friction(s[1], p)) / p["M"]]

    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, method="LSODA", rtol=1e-8,
                    atol=1e-11)  # fmt: skip
    y, v = sol.y
    F = ctrl(t, y, v) + noise * rng.standard_normal(t.size)
    ym = np.round((y + 2e-8 * rng.standard_normal(t.size)) / encoder) * encoder
    with _quiet():
        return validate_frame(_frame(t, ym, F), source="traverses")


class _quiet:
    def __enter__(self):
        import warnings

        self._c = warnings.catch_warnings()
        self._c.__enter__()
        warnings.simplefilter("ignore")

    def __exit__(self, *a):
        self._c.__exit__(*a)
