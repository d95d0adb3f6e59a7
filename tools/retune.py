"""Regenerate the built-in scenarios' stored protocol-2 gains, src/servogantry/tuning/gains/.

Runs the documented tuner (servogantry.tuning) for the tunable controllers of
each built-in scenario that has its own nominal stage (``mismatch`` has
``sine``'s, ``circle`` uses ``sine``'s gains) and writes one gains file per
scenario (the format of ``servogantry tune --out``). Controllers not retuned
keep their stored entries (their gains); an entry without a status (written
before statuses were recorded) is re-measured to get one.

    python tools/retune.py [--max-evaluations 60] [--scenarios sine,slow-sine]
                           [--controllers asmc-integral]
    python tools/retune.py --refresh-metrics

``--refresh-metrics`` keeps the stored gains and re-measures their metrics
(after a change of the simulator's or a controller's floating-point
arithmetic: the closed loop with the encoder quantiser is chaotic at the
1e-3 level, so the last digits move) and re-checks their feasibility and
their run's status (servogantry.simulation.assessment); it also updates the
stage hash (after a change of a scenario's defaults).

Every entry's status is printed; the script exits with 3 when one is not OK.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from servogantry.controllers import CONTROLLERS
from servogantry.simulation.assessment import EXIT_NOT_OK
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
from servogantry.tuning import TUNABLE, ActivityBudget, activity_budget, tune
from servogantry.tuning.gains_files import (
    TUNED_ON,
    ControllerGains,
    GainsFile,
    gains_file,
    read_gains_file,
    stage_hash,
    write_gains_file,
)
from servogantry.tuning.tuner import evaluate, nominal_scenario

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
    not_ok = []
    for name in args.scenarios.split(","):
        scenario = BUILTIN_SCENARIOS[name]
        path = FOLDER / f"{name}.yaml"
        stored = read_gains_file(path) if path.exists() else None
        if args.refresh_metrics:
            not_ok += refresh_metrics(name, stored, path)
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
                f"feasible {r.feasible} {r.status} {time.perf_counter() - start:.0f} s "
                f"{r.gains}" + "".join(f"\n    {reason}" for reason in r.reasons),
                flush=True,
            )
            if r.status != "OK":
                not_ok.append(f"{name} {controller}: {r.status}")
        fresh = gains_file(scenario, results)
        if stored is not None:  # keep the entries not retuned, in their order
            for controller, entry in stored.controllers.items():
                if controller not in fresh.controllers and entry.status is None:
                    stored.controllers[controller] = entry = measured(
                        scenario, controller, entry, stored_budget(stored)
                    )
                    not_ok += report(name, controller, entry, entry.metrics.get("rms_error"))
            fresh.controllers = {**stored.controllers, **fresh.controllers}
        write_gains_file(path, fresh)
    if not_ok:
        print("not OK:\n  " + "\n  ".join(not_ok), flush=True)
        sys.exit(EXIT_NOT_OK)


def stored_budget(stored: GainsFile) -> ActivityBudget:
    return ActivityBudget(stored.budget["rms_u"], stored.budget["tv_u"],
                          stored.budget.get("max_sensitivity_db"))  # fmt: skip


def measured(scenario, controller: str, entry: ControllerGains, budget) -> ControllerGains:
    """``entry``'s gains re-measured on the nominal stage as the tuner measures them (the
    tuner's :func:`~servogantry.tuning.tuner.evaluate`): metrics, Ms, status."""
    nominal = nominal_scenario(scenario)
    law = scenario.controller(controller)
    law = CONTROLLERS[controller](**{**law.model_dump(), **entry.gains})
    metrics, judged = evaluate(nominal, law, budget.max_sensitivity_db is not None)
    feasible = judged.ok and metrics["rms_error"] < float("inf") and budget.violation(metrics) == 0
    return ControllerGains(entry.gains, metrics, feasible, entry.evaluations, judged.status,
                           tuple(judged.reasons))  # fmt: skip


def report(name: str, controller: str, entry: ControllerGains, old) -> list[str]:
    """Print one re-measured entry; ``[what is not OK]`` or ``[]``."""
    old = float("nan") if old is None else old
    print(
        f"{name:15s} {controller:14s} rms {old * 1e6:.5f} -> "
        f"{entry.metrics['rms_error'] * 1e6:.5f} µm feasible {entry.feasible} {entry.status}"
        + "".join(f"\n    {reason}" for reason in entry.reasons),
        flush=True,
    )
    return [] if entry.status == "OK" else [f"{name} {controller}: {entry.status}"]


def refresh_metrics(name: str, stored: GainsFile, path: Path) -> list[str]:
    """Re-measure the metrics and status of every stored gain set of ``name``; the gains
    stay. Returns what is not OK."""
    scenario = BUILTIN_SCENARIOS[name]
    stored.scenario_sha256 = stage_hash(scenario)
    budget = stored_budget(stored)
    not_ok = []
    for controller, entry in stored.controllers.items():
        old = entry.metrics.get("rms_error")
        stored.controllers[controller] = fresh = measured(scenario, controller, entry, budget)
        not_ok += report(name, controller, fresh, old)
    write_gains_file(path, stored)
    return not_ok


if __name__ == "__main__":
    main()
