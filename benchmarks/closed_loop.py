"""servogantry against the C reference on the reference's own closed loop.

Run from anywhere::

    python benchmarks/closed_loop.py --controller asmc|pid [--repeats 5]
        [--integrator rk4|dp5] [--anchor-dir DIR] [--cold-start]

Builds the shipped C loop ``benchmarks/reference/closed_loop.c`` (gcc -O2
-march=native, ISO C99 without FMA contraction: ``anchors.C_FLAGS``; into a
temporary directory) and runs it in the same
invocation, then runs servogantry with exactly its configuration
(``anchors.anchor_simulation``) and prints one JSON line::

    {"controller", "seconds_per_run", "rms_error", "c_seconds_per_run", "ratio_to_c", ...}

``seconds_per_run`` is the best of ``--repeats`` calls of ``simulate`` after
one warm-up call (compilation or cache load excluded), measured end to end;
``loop_seconds_per_run`` the best time inside the compiled sample loop (the
run's ``stats["wall_seconds"]``: without the Python set-up, the sampling of
the reference and the allocation of the log, which the C program's timing of
its loop does not include either; ``loop_ratio_to_c``, ``loop_ratio_to_c_dp5``);
``c_seconds_per_run`` is the C loop's best of the same number of runs (RK4
with 10 sub-steps, timed inside the program). The runs are interleaved
(C, servogantry, C, ...), so load from other jobs on a shared machine hits
both sides alike. ``rms_error`` must agree with the C loop's ``rms_e`` to
1e-3 relative (the encoder quantiser's floor for a different program; the
shipped loop performs servogantry's operations and agrees to the last
digits); ``rms_agrees`` says whether it does; ``relative_differences``
compares the other metrics too.

``--integrator dp5`` runs the plant with Dormand-Prince 5 and located
velocity reversals (one step per sample) instead of RK4, and runs the C
loop both ways in the same invocation: ``ratio_to_c`` is then the ratio to
the C RK4 loop, ``ratio_to_c_dp5`` the ratio to the C Dormand-Prince loop
(always the shipped one: ``closed_loop integrator=dp5``), whose metrics
servogantry's must match (``dp5_relative_differences``, ``dp5_rms_agrees``).
``--anchor-dir DIR`` (or ``$SERVOGANTRY_ANCHOR_DIR``) takes the RK4 program
``closed_loop.c`` from DIR instead of the shipped one.
``--cold-start`` also times ``python -c "...one anchor run..."`` in a new
process with the numba cache warm (the first call of the day's users).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from anchors import (
    REFERENCE_DIR,
    add_anchor_dir_option,
    anchor_dir,
    anchor_simulation,
    describe,
    run_c_anchor,
)

import servogantry as sg


def anchor_integrator(method: str) -> sg.Integrator:
    """RK4 with the anchor's 10 sub-steps, or one Dormand-Prince 5 step per period."""
    return sg.Integrator(method=method, substeps=10 if method == "rk4" else 1, max_rate_step=0.0)


def best_of(kwargs: dict, repeats: int) -> tuple[float, sg.SimulationResult]:
    """Best wall time of ``repeats`` calls of ``simulate(**kwargs)`` after a short
    warm-up call (compilation or cache load), and the last result."""
    sg.simulate(**{**kwargs, "duration": 0.01})
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = sg.simulate(**kwargs)
        best = min(best, time.perf_counter() - start)
    return best, result


def interleaved_best(
    kwargs: dict, controller: str, repeats: int, c_runs: dict[str, tuple]
) -> tuple[float, float, sg.SimulationResult, dict[str, dict]]:
    """Best wall times over ``repeats`` interleaved rounds, each one run of every
    C program of ``c_runs`` (name -> (folder, extra arguments)) and one call of
    ``simulate(**kwargs)``, after a warm-up call: a change of the machine's load
    during the measurement then hits both sides alike. Returns servogantry's
    best end to end and inside its compiled loop (``stats["wall_seconds"]``),
    its last result and, per C program, its output with ``wall_s`` the best of
    the rounds."""
    sg.simulate(**{**kwargs, "duration": 0.01})
    best, best_loop, result, c_best = float("inf"), float("inf"), None, {}
    for _ in range(repeats):
        for name, (folder, extra) in c_runs.items():
            out = run_c_anchor(folder, controller, 1, *extra)
            if name not in c_best or out["wall_s"] < c_best[name]["wall_s"]:
                c_best[name] = out
        start = time.perf_counter()
        result = sg.simulate(**kwargs)
        best = min(best, time.perf_counter() - start)
        best_loop = min(best_loop, result.stats["wall_seconds"])
    return best, best_loop, result, c_best


def cold_start(controller: str, integrator: str) -> float:
    """Seconds for a new process to import, run one anchor loop and exit."""
    bench = Path(__file__).resolve().parent
    code = (
        f"import sys; sys.path.insert(0, {str(bench)!r}); import servogantry as sg; "
        f"from anchors import anchor_simulation; "
        f"from closed_loop import anchor_integrator; "
        f"sg.simulate(**anchor_simulation({controller!r}, integrator=anchor_integrator("
        f"{integrator!r})))"
    )
    subprocess.run([sys.executable, "-c", code], check=True)  # warm the cache
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - start


#: servogantry's metric names -> the C loop's.
METRIC_KEYS = {
    "rms_error": "rms_e",
    "max_error": "max_e",
    "rms_error_steady": "rms_e_1s",
    "rms_u": "rms_u",
    "u_total_variation_per_s": "tv_u_per_s",
}


def relative_differences(ours: dict, c: dict) -> dict[str, float]:
    """|ours - C| / |C| for each metric of :data:`METRIC_KEYS` (C names)."""
    return {ck: abs(ours[ok] - c[ck]) / abs(c[ck]) for ok, ck in METRIC_KEYS.items() if ck in c}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=("asmc", "pid"), default="asmc")
    parser.add_argument("--repeats", type=int, default=5, help="best of this many runs")
    parser.add_argument("--integrator", choices=("rk4", "dp5"), default="rk4")
    add_anchor_dir_option(parser)
    parser.add_argument("--cold-start", action="store_true", help="also time a new process")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")

    folder = anchor_dir(args.anchor_dir)
    c_runs = {"rk4": (folder, ())}
    if args.integrator == "dp5":
        c_runs["dp5"] = (REFERENCE_DIR, ("integrator=dp5",))
    kwargs = anchor_simulation(args.controller, integrator=anchor_integrator(args.integrator))
    ours, loop, result, c_best = interleaved_best(kwargs, args.controller, args.repeats, c_runs)
    c, c_dp5 = c_best["rk4"], c_best.get("dp5")
    metrics = sg.tracking_metrics(result)
    rms = metrics["rms_error"]
    record = {
        "controller": args.controller,
        "integrator": args.integrator,
        "seconds_per_run": ours,
        "loop_seconds_per_run": loop,
        "rms_error": rms,
        "c_program": describe(folder) + "/closed_loop.c (rk4 x 10)",
        "c_seconds_per_run": c["wall_s"],
        "ratio_to_c": ours / c["wall_s"],
        "loop_ratio_to_c": loop / c["wall_s"],
        "c_rms_error": c["rms_e"],
        "rms_relative_difference": abs(rms - c["rms_e"]) / c["rms_e"],
        "rms_agrees": abs(rms - c["rms_e"]) <= 1e-3 * c["rms_e"],
        "relative_differences": relative_differences(metrics, c),
    }
    if c_dp5 is not None:
        record |= {
            "c_dp5_program": describe(REFERENCE_DIR) + "/closed_loop.c integrator=dp5",
            "c_dp5_seconds_per_run": c_dp5["wall_s"],
            "ratio_to_c_dp5": ours / c_dp5["wall_s"],
            "loop_ratio_to_c_dp5": loop / c_dp5["wall_s"],
            "c_dp5_over_c_rk4": c_dp5["wall_s"] / c["wall_s"],
            "c_dp5_rms_error": c_dp5["rms_e"],
            "dp5_rms_agrees": abs(rms - c_dp5["rms_e"]) <= 1e-3 * c_dp5["rms_e"],
            "dp5_relative_differences": relative_differences(metrics, c_dp5),
            "c_dp5_rhs_evaluations": int(c_dp5["rhs_evals"]),
        }
    record |= {
        "rhs_evaluations": result.stats["rhs_evaluations"],
        "repeats": args.repeats,
        "servogantry": sg.__version__,
    }
    if args.cold_start:
        record["new_process_warm_cache_s"] = cold_start(args.controller, args.integrator)
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
