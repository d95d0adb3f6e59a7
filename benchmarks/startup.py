"""Interactive speed: start-up, a warm default run and its split, the first run after install.

Run from anywhere, on an installed servogantry::

    python benchmarks/startup.py [--repeats 5] [--first-runs 1] [--skip-first]

Prints one JSON line per measurement (wall times in seconds, best and median of
``--repeats``, with the load average at the time):

- ``help``, ``scenarios``: ``servogantry --help`` and ``servogantry scenarios``
  (targets 0.3 s), beside the baseline ``python -c "import typer, rich"``
  measured in the same run: the command line's own cost above the libraries it
  stands on;
- ``warm_run``: the default ``servogantry run`` with all its outputs (target
  1.5 s), and its ratio to the simulations' own time measured in the split;
- ``split``: the same work step by step in one process, each phase on its own
  (import of the command line, the libraries a run uses, loading the compiled
  kernels from numba's cache, the four simulations, the traces, the figures in
  one process, metrics and report). The real run overlaps the figures, the
  traces and matplotlib's import with other work, so its wall time is below
  the split's sum;
- ``first_run``: ``servogantry run`` on an empty numba cache (a fresh
  ``NUMBA_CACHE_DIR``; target 6 s), compilation included.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The installed command, beside this interpreter.
SERVOGANTRY = [str(Path(sys.executable).with_name("servogantry"))]

#: The split, as a script run in a fresh process; prints one JSON object.
SPLIT = r"""
import json, sys, tempfile, time
from pathlib import Path
t = time.perf_counter()
phases = {}
def lap(name):
    global t
    now = time.perf_counter(); phases[name] = now - t; t = now
import servogantry.cli.main
lap("import")
from servogantry.comparison import run_comparison
from servogantry.comparison.output import write_metrics, write_traces
from servogantry.controllers import controller_class
from servogantry.simulation import simulate
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
sc = BUILTIN_SCENARIOS["sine"]
lap("libraries")
kw = {**sc.simulate_kwargs(), "duration": 2 * sc.Ts}
for name in sc.controllers:  # a two-sample run loads each kernel from the cache
    simulate(controller_class(name)(), **kw)
lap("kernels")
comparison = run_comparison(sc, list(sc.controllers), "bandwidth")
lap("simulate")
out = Path(tempfile.mkdtemp())
write_traces(comparison, out / "traces")
lap("traces")
from servogantry.comparison.figures import write_figures
lap("figure_libraries")
pngs = write_figures(comparison, out)
lap("figures")
from servogantry.comparison.report import write_run_report
write_metrics(comparison, out / "metrics.json", None, pngs)
write_run_report(out)
lap("report")
phases["simulations_own"] = sum(r.stats["wall_seconds"] for r in comparison.results.values())
print(json.dumps(phases))
"""


def _load() -> float:
    return os.getloadavg()[0]


def _wall(cmd: list[str], repeats: int, env: dict | None = None) -> dict:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, env=env)
        times.append(time.perf_counter() - start)
        if done.returncode not in (0, 3):
            raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr.decode()[-2000:]}")
    return {"best": min(times), "median": statistics.median(times), "runs": len(times)}


def _emit(record: dict) -> None:
    record["load"] = round(_load(), 2)
    print(json.dumps(record), flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--first-runs", type=int, default=1)
    parser.add_argument("--skip-first", action="store_true", help="no empty-cache run")
    args = parser.parse_args(argv)

    baseline = _wall([sys.executable, "-c", "import typer, rich.console, rich.table"],
                     args.repeats)  # fmt: skip
    for name, extra in (("help", ["--help"]), ("scenarios", ["scenarios"])):
        wall = _wall([*SERVOGANTRY, *extra], args.repeats)
        _emit({"measure": name, **wall, "target": 0.3, "baseline_typer_rich": baseline["best"],
               "above_baseline": wall["best"] - baseline["best"]})  # fmt: skip

    with tempfile.TemporaryDirectory() as tmp:
        run = [*SERVOGANTRY, "run", "--out", str(Path(tmp) / "run")]
        subprocess.run(run, capture_output=True)  # warm: the kernels in the cache
        split = json.loads(subprocess.run([sys.executable, "-c", SPLIT], capture_output=True,
                                          text=True, check=True).stdout)  # fmt: skip
        total = sum(v for k, v in split.items() if k != "simulations_own")
        _emit({"measure": "split", **{k: round(v, 4) for k, v in split.items()},
               "sum": round(total, 4)})  # fmt: skip
        wall = _wall(run, args.repeats)
        _emit({"measure": "warm_run", **wall, "target": 1.5,
               "simulations_own": split["simulations_own"],
               "above_simulations": wall["best"] - split["simulations_own"]})  # fmt: skip
        if not args.skip_first:
            firsts = []
            for i in range(args.first_runs):
                env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / f"cache{i}")}
                firsts.append(_wall([*run[:-1], str(Path(tmp) / f"first{i}")], 1, env)["best"])
            _emit({"measure": "first_run", "best": min(firsts), "runs": firsts, "target": 6.0})


if __name__ == "__main__":
    main()
