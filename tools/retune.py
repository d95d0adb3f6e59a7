"""Regenerate the built-in scenarios' stored protocol-2 gains, src/servogantry/tuning/gains/.

Runs the documented tuner (servogantry.tuning) for the tunable controllers of
each built-in scenario that has its own nominal stage (``mismatch`` has
``sine``'s, ``circle`` uses ``sine``'s gains) and writes one gains file per
scenario (the format of ``servogantry tune --out``). Controllers not retuned
keep their stored entries.

    python tools/retune.py [--max-evaluations 60] [--scenarios sine,slow-sine]
                           [--controllers asmc-integral]
    python tools/retune.py --refresh-metrics

``--refresh-metrics`` keeps the stored gains and re-measures their metrics
(after a change of the simulator's or a controller's floating-point
arithmetic: the closed loop with the encoder quantiser is chaotic at the
1e-3 level, so the last digits move) and re-checks their feasibility; it also
updates the stage hash (after a change of a scenario's defaults).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from servogantry.comparison import run_comparison
from servogantry.comparison.run import protocol_controller
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
from servogantry.tuning import TUNABLE, ActivityBudget, activity_budget, tune
from servogantry.tuning.gains_file import (
    TUNED_ON,
    ControllerGains,
    GainsFile,
    gains_file,
    read_gains_file,
    stage_hash,
    write_gains_file,
)
from servogantry.tuning.tuner import nominal_scenario, sensitivity_peak_db

FOLDER = Path(__file__).resolve().parents[1] / "src/servogantry/tuning/gains"
#: Scenarios with stored gains of their own.
OWN = [s for s in BUILTIN_SCENARIOS if s not in TUNED_ON and s != "mismatch"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-evaluations", type=int, default=60)
    parser.add_argument("--scenarios", default=",".join(OWN))
    parser.add_argument("--controllers", default=None, help="default: each scenario's tunable")
    parser.add_argument("--refresh-metrics", action="store_true", help="re-measure stored gains")
    args = parser.parse_args()
    FOLDER.mkdir(parents=True, exist_ok=True)
    for name in args.scenarios.split(","):
        scenario = BUILTIN_SCENARIOS[name]
        path = FOLDER / f"{name}.yaml"
        stored = read_gains_file(path) if path.exists() else None
        if args.refresh_metrics:
            refresh_metrics(name, stored, path)
            continue
        names = (args.controllers.split(",") if args.controllers
                 else [c for c in scenario.controllers if c in TUNABLE])  # fmt: skip
        budget = activity_budget(scenario)
        results = {}
        for controller in names:
            start = time.perf_counter()
            results[controller] = r = tune(scenario, controller, budget, args.max_evaluations)
            print(
                f"{name:15s} {controller:14s} rms {r.metrics['rms_error'] * 1e6:.4f} µm "
                f"feasible {r.feasible} {time.perf_counter() - start:.0f} s {r.gains}",
                flush=True,
            )
        fresh = gains_file(scenario, results)
        if stored is not None:  # keep the entries not retuned, in their order
            fresh.controllers = {**stored.controllers, **fresh.controllers}
        write_gains_file(path, fresh)


def refresh_metrics(name: str, stored: GainsFile, path: Path) -> None:
    """Re-measure the metrics of every stored gain set of ``name``; the gains stay."""
    scenario = BUILTIN_SCENARIOS[name]
    stored.scenario_sha256 = stage_hash(scenario)
    budget = ActivityBudget(stored.budget["rms_u"], stored.budget["tv_u"],
                            stored.budget.get("max_sensitivity_db"))  # fmt: skip
    for controller, entry in stored.controllers.items():
        run = run_comparison(scenario, [controller], "activity", gains=stored)
        metrics = dict(run.metrics[controller])
        if budget.max_sensitivity_db is not None:
            controller_obj = protocol_controller(scenario, controller, "activity", stored)
            metrics["sensitivity_peak_db"] = sensitivity_peak_db(
                nominal_scenario(scenario), controller_obj
            )
        old = entry.metrics.get("rms_error", float("nan"))
        stored.controllers[controller] = ControllerGains(
            entry.gains, metrics, budget.violation(metrics) == 0.0, entry.evaluations
        )
        print(
            f"{name:15s} {controller:14s} rms {old * 1e6:.5f} -> "
            f"{metrics['rms_error'] * 1e6:.5f} µm feasible "
            f"{stored.controllers[controller].feasible}",
            flush=True,
        )
    write_gains_file(path, stored)


if __name__ == "__main__":
    main()
