"""Regenerate src/servogantry/tuning/tuned_gains.json (comparison protocol 2).

Runs the documented tuner (servogantry.tuning) for every tunable controller on
every built-in scenario with its own nominal plant (``mismatch`` shares
``sine``'s) and stores the best gains with their metrics and budget.

    python tools/retune.py [--max-evaluations 60] [--scenarios sine,slow-sine]
    python tools/retune.py --refresh-metrics

``--refresh-metrics`` keeps the stored gains and re-measures their metrics
(after a change of the simulator's or a controller's floating-point
arithmetic: the closed loop with the encoder quantiser is chaotic at the
1e-3 level, so the last digits move) and re-checks their feasibility.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from servogantry.comparison import run_comparison
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
from servogantry.tuning import TUNABLE, ActivityBudget, activity_budget, tune
from servogantry.tuning.tuner import TUNED_ON

TARGET = Path(__file__).resolve().parents[1] / "src/servogantry/tuning/tuned_gains.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-evaluations", type=int, default=60)
    parser.add_argument(
        "--scenarios", default=",".join(s for s in BUILTIN_SCENARIOS if s not in TUNED_ON)
    )
    parser.add_argument("--controllers", default=",".join(TUNABLE))
    parser.add_argument("--refresh-metrics", action="store_true", help="re-measure stored gains")
    args = parser.parse_args()
    doc = json.loads(TARGET.read_text()) if TARGET.exists() else {}
    if args.refresh_metrics:
        refresh_metrics(doc)
        return
    doc.setdefault("gains", {})
    doc.setdefault("details", {})
    doc["procedure"] = "servogantry.tuning.tuner (module docstring)"
    doc["max_evaluations"] = args.max_evaluations
    for name in args.scenarios.split(","):
        scenario = BUILTIN_SCENARIOS[name]
        budget = activity_budget(scenario)
        for controller in args.controllers.split(","):
            start = time.perf_counter()
            result = tune(scenario, controller, budget, max_evaluations=args.max_evaluations)
            doc["gains"].setdefault(name, {})[controller] = result.gains
            doc["details"].setdefault(name, {})[controller] = {
                "metrics": result.metrics,
                "feasible": result.feasible,
                "budget": {"rms_u": budget.rms_u, "tv_u": budget.tv_u},
                "evaluations": result.evaluations,
            }
            print(
                f"{name:15s} {controller:11s} rms {result.metrics['rms_error'] * 1e6:.4f} µm "
                f"feasible {result.feasible} {time.perf_counter() - start:.0f} s {result.gains}",
                flush=True,
            )
            TARGET.write_text(json.dumps(doc, indent=2) + "\n")


def refresh_metrics(doc: dict) -> None:
    """Re-measure the metrics of every stored gain set; the gains stay as they are."""
    for name, per_controller in doc["details"].items():
        for controller, details in per_controller.items():
            run = run_comparison(BUILTIN_SCENARIOS[name], [controller], "activity")
            metrics = run.metrics[controller]
            budget = ActivityBudget(details["budget"]["rms_u"], details["budget"]["tv_u"])
            old = details["metrics"]["rms_error"]
            details["metrics"] = metrics
            details["feasible"] = budget.violation(metrics) == 0.0
            print(
                f"{name:15s} {controller:11s} rms {old * 1e6:.5f} -> "
                f"{metrics['rms_error'] * 1e6:.5f} µm feasible {details['feasible']}",
                flush=True,
            )
    TARGET.write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
