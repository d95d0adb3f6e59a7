"""servogantry against the C anchor on the anchor's own closed loop.

Run from anywhere::

    python benchmarks/closed_loop.py --controller asmc|pid [--repeats 5]
        [--integrator rk4|dp5] [--anchor-dir DIR] [--cold-start]

Builds ``closed_loop.c`` (gcc -O2 -march=native) from ``--anchor-dir``
(default ``../shared/bench`` next to the repository) and runs it in the same
invocation, then runs servogantry with exactly the anchor's configuration
(``anchors.anchor_simulation``) and prints one JSON line::

    {"controller", "seconds_per_run", "rms_error", "c_seconds_per_run", "ratio_to_c", ...}

``seconds_per_run`` is the best of ``--repeats`` calls of ``simulate`` after
one warm-up call (compilation or cache load excluded), measured end to end;
``c_seconds_per_run`` is the anchor's best of the same number of runs.
``rms_error`` must agree with the anchor's ``rms_e`` to 1e-3 relative (the
encoder quantiser's floor); ``rms_agrees`` says whether it does.

``--integrator dp5`` runs the plant with Dormand-Prince 5 and located
velocity reversals instead of the anchor's RK4 (same loop otherwise).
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

from anchors import DEFAULT_ANCHOR_DIR, anchor_simulation, run_c_anchor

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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=("asmc", "pid"), default="asmc")
    parser.add_argument("--repeats", type=int, default=5, help="best of this many runs")
    parser.add_argument("--integrator", choices=("rk4", "dp5"), default="rk4")
    parser.add_argument("--anchor-dir", type=Path, default=DEFAULT_ANCHOR_DIR)
    parser.add_argument("--cold-start", action="store_true", help="also time a new process")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")

    c = run_c_anchor(args.anchor_dir.resolve(), args.controller, args.repeats)
    kwargs = anchor_simulation(args.controller, integrator=anchor_integrator(args.integrator))
    ours, result = best_of(kwargs, args.repeats)
    rms = sg.tracking_metrics(result)["rms_error"]
    record = {
        "controller": args.controller,
        "seconds_per_run": ours,
        "rms_error": rms,
        "c_seconds_per_run": c["wall_s"],
        "ratio_to_c": ours / c["wall_s"],
        "c_rms_error": c["rms_e"],
        "rms_relative_difference": abs(rms - c["rms_e"]) / c["rms_e"],
        "rms_agrees": abs(rms - c["rms_e"]) <= 1e-3 * c["rms_e"],
        "integrator": args.integrator,
        "rhs_evaluations": result.stats["rhs_evaluations"],
        "repeats": args.repeats,
        "servogantry": sg.__version__,
    }
    if args.cold_start:
        record["new_process_warm_cache_s"] = cold_start(args.controller, args.integrator)
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
