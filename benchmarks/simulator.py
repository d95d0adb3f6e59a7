"""On-demand benchmark of the simulator: accuracy, speed, cold start, ratio to the C anchor.

Run from anywhere::

    python benchmarks/simulator.py [--repeats 5] [--anchor-dir DIR] [--exact-sine] [--cold-only]

Prints one JSON object per line:

1. ``accuracy``: open loop, 10 s of F(t) = 2 sin(2 pi 0.5 t) N, default
   integrator, against solve_ivp(Radau, rtol=1e-10); max |dx| absolute and
   relative to the position range. The reference force is, by default, the
   piecewise-linear interpolant of the samples at t_k = k Ts (exactly what
   the engine sees), so the number is integration error only;
   ``--exact-sine`` uses the exact sine instead (adds the chord error of
   sampling F at Ts, about 1e-8 relative).
2. ``closed_loop``: wall time of a 10-s PD run at 10 kHz after compilation,
   best of ``--repeats``, end to end and inside the compiled loop.
3. ``cold_start``: a fresh ``python -c "import servogantry;
   servogantry.simulate(servogantry.PD())"`` timed end to end, twice with
   one fresh, empty numba cache directory (first: compiles and fills the
   cache; second: loads it), wall and CPU seconds.
4. ``cold_start_cli``: the same for the default command-line run
   ``servogantry run sine --no-figures --traces none`` (its controllers and
   integrator); ``compile_cpu_s`` (first run's CPU less the second's) is what
   compiling costs, ``compile_wall_s`` (first run's wall time less the
   second's) what the user waits for it (the first run compiles in two
   processes where it can: :mod:`servogantry.simulation.engine.warmup`).
5. ``anchor``: builds the shipped C loop ``benchmarks/reference/closed_loop.c``
   (or the ``closed_loop.c`` of ``--anchor-dir`` / ``$SERVOGANTRY_ANCHOR_DIR``)
   with ``anchors.C_FLAGS`` (gcc -O2 -march=native), runs ``closed_loop pid 3`` and reports the
   ratio of our PD wall time to its PID wall time (different controllers,
   same plant, sensor and RK4 10 sub-steps per sample).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from anchors import C_FLAGS, add_anchor_dir_option, anchor_dir, describe, run_c_anchor
from scipy.integrate import solve_ivp

import servogantry as sg

TS = 1e-4
DURATION = 10.0


def emit(record: dict) -> None:
    print(json.dumps(record), flush=True)


def lugre_open_loop_rhs(force, lugre: sg.LuGre, axis: sg.Axis):
    """Eqs. (1), (4)-(6) written out independently of the package kernels."""
    M, C, K = axis.M, axis.C, axis.K
    s0, b0, b1 = lugre.sigma0, lugre.beta0, lugre.beta1
    Fc, Fs, vs = lugre.Fc, lugre.Fs, lugre.vs

    def rhs(t, x):
        y, v, z = x
        g = Fc + (Fs - Fc) * math.exp(-((v / vs) ** 2))
        zdot = v - s0 * abs(v) / g * z
        return [v, (force(t) - C * v - K * y - (b0 * z + b1 * zdot)) / M, zdot]

    return rhs


OPEN_LOOP_AXIS = sg.Axis()
OPEN_LOOP_LUGRE = sg.LuGre(beta1=math.sqrt(1e5))


def open_loop_force_samples() -> tuple[np.ndarray, np.ndarray]:
    """The open-loop test force F = 2 sin(2 pi 0.5 t) N sampled at t_k = k Ts (k = 0..N)."""
    t_samples = np.arange(round(DURATION / TS) + 1) * TS
    return t_samples, 2.0 * np.sin(np.pi * t_samples)


#: solve_ivp settings of the references: implicit Radau (the default) and, as a
#: second opinion of a different family, explicit DOP853 at a tighter tolerance.
REFERENCES = {
    "radau": {"method": "Radau", "rtol": 1e-10, "atol": [1e-14, 1e-12, 1e-16]},
    "dop853": {"method": "DOP853", "rtol": 1e-13, "atol": [1e-17, 1e-15, 1e-19]},
}


def open_loop_reference(exact_sine: bool, reference: str = "radau") -> tuple[np.ndarray, dict]:
    """Position at t_k from solve_ivp (``REFERENCES[reference]``), and a description."""
    t_samples, f_samples = open_loop_force_samples()
    n = t_samples.size - 1

    def piecewise_linear(t):
        k = min(int(t / TS), n - 1)
        return f_samples[k] + (f_samples[k + 1] - f_samples[k]) * (t / TS - k)

    def sine(t):
        return 2.0 * math.sin(math.pi * t)

    start = time.perf_counter()
    sol = solve_ivp(
        lugre_open_loop_rhs(sine if exact_sine else piecewise_linear, OPEN_LOOP_LUGRE,
                            OPEN_LOOP_AXIS),
        (0.0, DURATION),
        [0.0, 0.0, 0.0],
        t_eval=t_samples[:-1],
        **REFERENCES[reference],
    )  # fmt: skip
    settings = REFERENCES[reference]
    return sol.y[0], {
        "reference": f"solve_ivp {settings['method']} rtol={settings['rtol']:g}",
        "reference_force": "exact sine" if exact_sine else "piecewise-linear samples at k Ts",
        "reference_seconds": time.perf_counter() - start,
        "reference_nfev": int(sol.nfev),
    }


def open_loop_error(reference: np.ndarray, integrator: sg.Integrator) -> dict:
    """Max position error of ``integrator`` on the open-loop test against ``reference``."""
    result = sg.simulate(
        open_loop_force=open_loop_force_samples(),
        duration=DURATION,
        Ts=TS,
        axis=OPEN_LOOP_AXIS,
        friction=OPEN_LOOP_LUGRE,
        disturbance=sg.Disturbance.none(),
        integrator=integrator,
    )
    dx = float(np.max(np.abs(result["position"] - reference)))
    span = float(np.ptp(reference))
    return {
        "integrator": integrator.model_dump(),
        "rhs_evaluations": result.stats["rhs_evaluations"],
        "max_abs_dx_m": dx,
        "position_range_m": span,
        "max_dx_relative": dx / span,
    }


def accuracy(exact_sine: bool) -> dict:
    reference, about = open_loop_reference(exact_sine)
    return {
        "benchmark": "accuracy",
        "case": "open loop, F = 2 sin(2 pi 0.5 t) N, 10 s, Ts = 1e-4 s, default integrator",
        **about,
        **open_loop_error(reference, sg.Integrator()),
    }


def closed_loop(repeats: int) -> dict:
    sg.simulate(sg.PD(), duration=0.01)  # compile (or load the cache) outside the timing
    total, loop = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        result = sg.simulate(sg.PD(), duration=DURATION, Ts=TS)
        total.append(time.perf_counter() - start)
        loop.append(result.stats["wall_seconds"])
    return {
        "benchmark": "closed_loop",
        "case": "PD 40 Hz, scenario sine, 10 s at 10 kHz",
        "repeats": repeats,
        "best_wall_s": min(total),
        "best_loop_wall_s": min(loop),
        "rms_error_m": sg.tracking_metrics(result)["rms_error"],
        "rhs_evaluations": result.stats["rhs_evaluations"],
    }


def _timed_twice(argv: list[str]) -> list[dict]:
    """Run ``argv`` twice with one fresh, empty ``NUMBA_CACHE_DIR`` (first: compiles
    and fills it; second: loads it); wall and CPU seconds (user + system) of each."""
    runs = []
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - start
            cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = cpu1.ru_utime - cpu0.ru_utime + cpu1.ru_stime - cpu0.ru_stime
            runs.append({"wall_s": wall, "cpu_s": cpu})
    return runs


def cold_start() -> dict:
    code = "import servogantry; servogantry.simulate(servogantry.PD())"
    first, second = _timed_twice([sys.executable, "-c", code])
    return {
        "benchmark": "cold_start",
        "command": f'python -c "{code}"',
        "first_s": first["wall_s"],
        "second_s": second["wall_s"],
        "first_cpu_s": first["cpu_s"],
        "second_cpu_s": second["cpu_s"],
        "compile_cpu_s": first["cpu_s"] - second["cpu_s"],
        "note": "one fresh NUMBA_CACHE_DIR: the first run compiles and fills it, "
        "the second loads it; compile_cpu_s = first_cpu_s - second_cpu_s",
    }


#: The default command-line run, as a user's first ``servogantry run`` after install.
CLI_ARGS = ["run", "sine", "--no-figures", "--traces", "none"]


def cold_start_cli() -> dict:
    """``servogantry run sine`` (its default controllers and integrator) on an empty
    numba cache, then again on the cache it filled: what the first run compiles."""
    code = "import sys; from servogantry.cli.main import app; sys.argv[0] = 'servogantry'; app()"
    with tempfile.TemporaryDirectory(prefix="servogantry-run-") as out:
        first, second = _timed_twice([sys.executable, "-c", code, *CLI_ARGS, "--out", out])
    return {
        "benchmark": "cold_start_cli",
        "command": "servogantry " + " ".join(CLI_ARGS) + " --out TMP",
        "first_s": first["wall_s"],
        "second_s": second["wall_s"],
        "first_cpu_s": first["cpu_s"],
        "second_cpu_s": second["cpu_s"],
        "compile_cpu_s": first["cpu_s"] - second["cpu_s"],
        "compile_wall_s": first["wall_s"] - second["wall_s"],
        "note": "one fresh NUMBA_CACHE_DIR; compile_cpu_s = first_cpu_s - second_cpu_s "
        "(the CPU the first run spends compiling, less noisy than wall time on a shared "
        "machine; on 2 cores the first run compiles in two processes, so its wait, "
        "compile_wall_s = first_s - second_s, is shorter than its CPU)",
    }


def anchor(folder: Path, our_wall_s: float) -> dict:
    c = run_c_anchor(folder, "pid", 3)
    return {
        "benchmark": "anchor",
        "anchor": f"{describe(folder)}/closed_loop.c (gcc {' '.join(C_FLAGS)}), "
        "'closed_loop pid 3'",
        "c_pid_wall_s": c["wall_s"],
        "c_pid_rms_error_m": c["rms_e"],
        "servogantry_pd_wall_s": our_wall_s,
        "ratio_to_c": our_wall_s / c["wall_s"],
        "note": "different controllers (our PD vs the anchor's PID); same plant, sensor, "
        "RK4 with 10 sub-steps per sample; benchmarks/closed_loop.py runs the same controllers",
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="closed-loop repeats (best of)")
    add_anchor_dir_option(parser)
    parser.add_argument(
        "--exact-sine", action="store_true", help="reference with the exact sine force"
    )
    parser.add_argument(
        "--cold-only", action="store_true", help="only the cold-start benchmarks (3 and 4)"
    )
    args = parser.parse_args(argv)
    if args.cold_only:
        emit(cold_start())
        emit(cold_start_cli())
        return

    emit({"benchmark": "environment", "servogantry": sg.__version__, "python": sys.version})
    emit(accuracy(args.exact_sine))
    loop = closed_loop(args.repeats)
    emit(loop)
    emit(cold_start())
    emit(cold_start_cli())
    emit(anchor(anchor_dir(args.anchor_dir), loop["best_wall_s"]))


if __name__ == "__main__":
    main()
