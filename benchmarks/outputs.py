"""What ``servogantry run`` writes, and how fast: simulation and writing timed apart.

Run from anywhere::

    python benchmarks/outputs.py [--scenario sine] [--repeat 5] [--traces full]

Each repetition is a fresh process, as ``servogantry run`` is: it imports the
package (not timed), warms the kernels up with a short run (so compilation is
not counted), then times ``run_comparison`` of the scenario with its
controllers and ``write_comparison`` into a fresh folder (metrics.json, Parquet
traces, PNG figures, report.html, the folder swapped in place). Prints one JSON
line with

- ``simulate_s``: the simulations (best of ``--repeat``),
- ``write_s``: writing every output (best of ``--repeat``; target <= 2 s for the
  default run on the 2-core machine), ``write_s_all``: every repetition,
- ``write_cpu_s``: the CPU time of that writing, all threads (best of ``--repeat``:
  above ``write_s`` when the trace thread ran beside the figures, below it when
  other work on the machine held the cores),
- ``load_before``, ``load_after``: the 1-minute load average around the
  measurement (the machine is shared: a write time means little without it),
- ``bytes``: the folder's total size, ``trace_bytes``: the traces' (target <= 8.5 MB
  = 8.5e6 bytes times the number of controllers, at full resolution),
  ``trace_budget_used``: ``trace_bytes`` over that budget, ``files``: each file's size.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def once(scenario_name: str, traces: str) -> dict:
    """One repetition in this process: simulate, then write, each timed."""
    from servogantry.comparison import run_comparison, write_comparison
    from servogantry.comparison.output import commit_folder, staging_folder
    from servogantry.simulation.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    run_comparison(scenario.model_copy(update={"duration": 0.05}))  # compile or load kernels
    t0 = time.perf_counter()
    comparison = run_comparison(scenario)
    simulate_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "run"
        t0, c0 = time.perf_counter(), time.process_time()
        staging = staging_folder(target)
        write_comparison(comparison, staging, traces=traces)
        commit_folder(staging, target)
        write_s, write_cpu_s = time.perf_counter() - t0, time.process_time() - c0
        files = {str(p.relative_to(target)): p.stat().st_size
                 for p in sorted(target.rglob("*")) if p.is_file()}  # fmt: skip
    return {"scenario": scenario.name, "controllers": list(comparison.results),
            "simulate_s": simulate_s, "write_s": write_s, "write_cpu_s": write_cpu_s,
            "files": files}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="sine")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--traces", default="full", choices=("full", "decimated", "none"))
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.once:
        print(json.dumps(once(args.scenario, args.traces)))
        return
    load_before = os.getloadavg()[0]
    runs = []
    for _ in range(args.repeat):
        done = subprocess.run(
            [sys.executable, __file__, "--once", "--scenario", args.scenario,
             "--traces", args.traces],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    files = runs[-1]["files"]
    traces = sum(size for name, size in files.items() if name.startswith("traces/"))
    print(json.dumps({
        "scenario": runs[-1]["scenario"], "controllers": runs[-1]["controllers"],
        "traces": args.traces, "repeat": args.repeat,
        "simulate_s": round(min(r["simulate_s"] for r in runs), 3),
        "write_s": round(min(r["write_s"] for r in runs), 3),
        "write_s_all": [round(r["write_s"], 3) for r in runs],
        "write_cpu_s": round(min(r["write_cpu_s"] for r in runs), 3),
        "load_before": round(load_before, 2), "load_after": round(os.getloadavg()[0], 2),
        "bytes": sum(files.values()), "trace_bytes": traces,
        "trace_budget_used": round(traces / (8.5e6 * len(runs[-1]["controllers"])), 4),
        "files": files,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
