"""Batch Monte Carlo against N single runs: parallel scaling across the cores.

Run from anywhere::

    python benchmarks/batch.py [--runs 1000] [--duration 10] [--controller asmc|pid]
        [--integrator rk4|dp5] [--anchor-dir DIR]

Draws ``--runs`` perturbed versions of the anchor loop (``anchors.py``):
encoder noise seed, stage mass +-10 %, Stribeck force Fs +-20 %, uniform
from a fixed seed; times one ``simulate`` of the unperturbed loop (best of
3, after warm-up) and then one ``simulate_batch`` call over all runs with
every core, and prints one JSON line with

- ``single_run_s``: best single run,
- ``batch_s``: the batch call,
- ``ideal_s``: ``runs x single_run_s / cores``,
- ``ratio_to_ideal``: ``batch_s / ideal_s`` (target <= 1.2),
- ``statuses``: run count per status, ``peak_rss_mb``: the process's peak
  resident memory;
- ``c_seconds_per_run``: the C loop's unperturbed run (the shipped
  ``benchmarks/reference/closed_loop.c``, or that of ``--anchor-dir`` /
  ``$SERVOGANTRY_ANCHOR_DIR``; best of 3, same invocation; with ``--integrator
  dp5`` the shipped C loop's Dormand-Prince scheme, one step per sample) and
  ``batch_per_run_ratio_to_c``: the batch's wall time per run times the
  cores, over it.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import resource
import time

import numpy as np
from anchors import (
    REFERENCE_DIR,
    add_anchor_dir_option,
    anchor_dir,
    anchor_simulation,
    run_c_anchor,
)

import servogantry as sg
from servogantry.simulation.batch import simulate_batch

#: ``--integrator``: the anchor's RK4 x 10, or Dormand-Prince 5 with one step per sample.
SCHEMES = {
    "rk4": sg.Integrator(method="rk4", substeps=10, max_rate_step=0.0),
    "dp5": sg.Integrator(method="dp5", substeps=1, max_rate_step=0.0),
}


def perturbed_runs(controller: str, runs: int, duration: float, scheme: str = "rk4") -> list[dict]:
    rng = np.random.default_rng(2026)
    base = anchor_simulation(controller, duration=duration, integrator=SCHEMES[scheme])
    out = []
    for i in range(runs):
        out.append({
            **base,
            "axis": sg.Axis(M=float(rng.uniform(0.9, 1.1))),
            "friction": sg.LuGre(Fs=float(rng.uniform(1.2, 1.8))),
            "sensor": sg.Sensor(noise_rms=1e-8, seed=i),
            "nominal_axis": sg.Axis(),
            "nominal_friction": sg.LuGre(),
        })  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--controller", choices=("asmc", "pid"), default="asmc")
    parser.add_argument("--integrator", choices=tuple(SCHEMES), default="rk4")
    add_anchor_dir_option(parser)
    args = parser.parse_args(argv)
    if args.integrator == "dp5":
        c = run_c_anchor(REFERENCE_DIR, args.controller, 3, f"T={args.duration:g}",
                         "integrator=dp5", "nsub=1")  # fmt: skip
    else:
        c = run_c_anchor(anchor_dir(args.anchor_dir), args.controller, 3, f"T={args.duration:g}")

    runs = perturbed_runs(args.controller, args.runs, args.duration, args.integrator)
    simulate_batch(runs[:2], threads=None)  # compile or load the cache
    sg.simulate(**runs[0])
    single = []
    for _ in range(3):
        start = time.perf_counter()
        sg.simulate(**runs[0])
        single.append(time.perf_counter() - start)
    cores = len(os.sched_getaffinity(0))
    start = time.perf_counter()
    rows = simulate_batch(runs)
    batch = time.perf_counter() - start
    ideal = args.runs * min(single) / cores
    print(json.dumps({
        "benchmark": "batch",
        "controller": args.controller,
        "integrator": args.integrator,
        "runs": args.runs,
        "duration_s": args.duration,
        "cores": cores,
        "single_run_s": min(single),
        "batch_s": batch,
        "ideal_s": ideal,
        "ratio_to_ideal": batch / ideal,
        "c_seconds_per_run": c["wall_s"],
        "batch_per_run_ratio_to_c": batch * cores / args.runs / c["wall_s"],
        "statuses": dict(collections.Counter(r["status"] for r in rows)),
        "median_rms_error_m": float(np.median([r["rms_error"] for r in rows])),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "servogantry": sg.__version__,
    }), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
