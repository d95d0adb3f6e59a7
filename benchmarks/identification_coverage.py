"""Coverage of the static fit's 95 % intervals on data of an independent simulator.

    python benchmarks/identification_coverage.py [SEEDS] [--substeps N]

The data do not come from servogantry's compiled loop: this script integrates
the LuGre stage (docs/theory.md eqs. (1), (4)-(6)) in a loop of its own
(compiled with numba), fixed-step RK4 with ``--substeps`` per control period
(default 20: 5 us; with 40 the records move by at most 2 encoder counts,
the quantised loop's sensitivity to one count, not an integration error),
under its own sampled-data PID (triple pole at 40 Hz, backward-difference
velocity with a 1 kHz low-pass, acceleration feed-forward), zero-order-held
command, encoder with 0.1 µm quantisation and 0.02 µm rms noise, one noise
seed per run. The reference is the default static experiment's velocity
sweep (``StaticExperiment().reference()``), the stage ``Axis()`` with
``LuGre(sigma2=0.4)``.

Each seed's record goes through ``fit_static`` (with the true axis); printed
as JSON lines: per parameter, the mean and largest relative error, the mean
error in units of the reported standard error, and in how many seeds the 95 %
interval holds the truth.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings

import numba as nb
import numpy as np

from servogantry import Axis, LuGre
from servogantry.identification import ExperimentData, fit_static
from servogantry.identification.experiments import StaticExperiment

AXIS = Axis()
TRUE = LuGre(sigma2=0.4)
RESOLUTION, NOISE_RMS = 1e-7, 2e-8


@nb.njit(cache=False)
def _rhs(x, v, z, force, p):
    """The plant, eqs. (1), (4)-(6): (dx/dt, dv/dt, dz/dt)."""
    M, C, K, sigma0, beta0, beta1, Fc, Fs, vs, sigma2 = p
    g = Fc + (Fs - Fc) * math.exp(-((v / vs) ** 2))
    dz = v - sigma0 * abs(v) / g * z
    friction = beta0 * z + beta1 * dz + sigma2 * v
    return v, (force - C * v - K * x - friction) / M, dz


@nb.njit(cache=False)
def _loop(ref, noise, p, gains, Ts, substeps, resolution, u_max, Y, U):
    """The sampled-data PID loop, one seed per column of ``noise``; RK4 between samples."""
    M, C = p[0], p[1]
    kp, kd, ki, alpha, gain = gains
    h = Ts / substeps
    for s in range(noise.shape[1]):
        x = v = z = y_prev = v_est = integral = 0.0
        for k in range(ref.shape[0]):
            y = resolution * np.round((x + noise[k, s]) / resolution)
            if k:
                v_est += alpha * ((y - y_prev) / Ts - v_est)
            y_prev = y
            e = ref[k, 0] - y
            integral += e * Ts
            force = M * ref[k, 2] + C * ref[k, 1] + kp * e + kd * (ref[k, 1] - v_est)
            u = min(max((force + ki * integral) / gain, -u_max), u_max)
            Y[s, k] = y
            U[s, k] = u
            f = gain * u
            for _ in range(substeps):
                a1, b1, c1 = _rhs(x, v, z, f, p)
                a2, b2, c2 = _rhs(x + 0.5 * h * a1, v + 0.5 * h * b1, z + 0.5 * h * c1, f, p)
                a3, b3, c3 = _rhs(x + 0.5 * h * a2, v + 0.5 * h * b2, z + 0.5 * h * c2, f, p)
                a4, b4, c4 = _rhs(x + h * a3, v + h * b3, z + h * c3, f, p)
                x += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
                v += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
                z += h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)


def simulate_static(seeds: int, substeps: int, seed0: int = 1000):
    """Time, measured positions (seeds, n) and commands (seeds, n) of the sweep."""
    design = StaticExperiment()
    Ts = design.Ts
    n = int(round(design.duration / Ts))
    t = np.arange(n) * Ts
    ref = np.ascontiguousarray(design.reference().sample(t))
    noise = np.random.default_rng(seed0).normal(0.0, NOISE_RMS, (n, seeds))
    wn = 2 * np.pi * design.bandwidth_hz
    gains = np.array([
        3 * AXIS.M * wn**2 + AXIS.K, 3 * AXIS.M * wn, AXIS.M * wn**3,
        1.0 - math.exp(-2 * np.pi * 1000.0 * Ts), AXIS.K_F * AXIS.K_u,
    ])  # fmt: skip
    p = np.array([AXIS.M, AXIS.C, AXIS.K, TRUE.sigma0, TRUE.beta0, TRUE.beta1, TRUE.Fc,
                  TRUE.Fs, TRUE.vs, TRUE.sigma2])  # fmt: skip
    Y = np.empty((seeds, n))
    U = np.empty((seeds, n))
    _loop(ref, noise, p, gains, Ts, substeps, RESOLUTION, AXIS.u_max, Y, U)
    return t, Y, U


def coverage(seeds: int, substeps: int) -> list[dict]:
    start = time.perf_counter()
    t, Y, U = simulate_static(seeds, substeps)
    sim_seconds = time.perf_counter() - start
    truth = {"Fc": TRUE.Fc, "Fs": TRUE.Fs, "vs": TRUE.vs, "viscous": AXIS.C + TRUE.sigma2}
    errors = {k: [] for k in truth}
    zscores = {k: [] for k in truth}
    inside = {k: 0 for k in truth}
    for s in range(seeds):
        data = ExperimentData(time=t, position=Y[s], command=U[s], source=f"seed {s}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = fit_static(data, axis=AXIS)
        for name, true in truth.items():
            e = report[name]
            errors[name].append(e.value / true - 1.0)
            zscores[name].append((e.value - true) / e.stderr)
            inside[name] += int(e.low <= true <= e.high)
    rows = []
    for name in truth:
        err = np.array(errors[name])
        rows.append({
            "parameter": name, "seeds": seeds, "substeps": substeps,
            "mean_error_pct": float(100 * err.mean()),
            "max_abs_error_pct": float(100 * np.abs(err).max()),
            "mean_error_in_stderr": float(np.mean(zscores[name])),
            "rms_error_in_stderr": float(np.sqrt(np.mean(np.square(zscores[name])))),
            "coverage_95": f"{inside[name]}/{seeds}",
            "simulation_seconds": round(sim_seconds, 1),
        })  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seeds", nargs="?", type=int, default=50)
    parser.add_argument("--substeps", type=int, default=20)
    args = parser.parse_args()
    for row in coverage(args.seeds, args.substeps):
        print(json.dumps(row))


if __name__ == "__main__":
    main()
