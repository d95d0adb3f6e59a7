"""Run every controller of a scenario under a comparison protocol.

Single-axis scenarios give one :class:`SimulationResult` per controller;
gantry scenarios (2-D trajectory) one :class:`GantryResult`, with metrics per
axis (``"x"``, ``"y"``) and the contour metrics (``"xy"``).
"""

from __future__ import annotations

import datetime
import hashlib
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

from servogantry.controllers import Controller
from servogantry.simulation.engine import simulate
from servogantry.simulation.gantry import GantryResult, simulate_gantry
from servogantry.simulation.metrics import METRIC_UNITS, tracking_metrics
from servogantry.simulation.results import SimulationResult, package_version
from servogantry.simulation.scenario import Scenario
from servogantry.tuning import tuned_gains

PROTOCOLS = ("bandwidth", "activity")
#: Where each protocol's gains come from (figure captions, metrics.json, the report).
GAINS_SOURCE = {
    "bandwidth": "protocol 1: equal design bandwidth, gains from each controller's bandwidth_hz",
    "activity": "protocol 2: tuned to equal control activity (servogantry tuning/tuned_gains.json)",
}
#: Version of the metrics.json layout (servogantry/comparison/metrics.schema.json).
SCHEMA_VERSION = 2
#: Units of the contour metrics of a gantry run.
CONTOUR_UNITS = {"contour_rms": "m", "contour_max": "m", "reversal_peak": "m"}


@dataclass
class Comparison:
    """Results of one scenario under one comparison protocol.

    Attributes
    ----------
    scenario : Scenario
    protocol : str
        ``"bandwidth"`` (equal design bandwidth, the paper's way) or
        ``"activity"`` (gains tuned to equal control-activity caps).
    results : dict of str to SimulationResult or GantryResult
        One run per controller name.
    metrics : dict
        Single axis: ``{name: tracking_metrics}``. Gantry:
        ``{name: {"x": ..., "y": ..., "xy": contour metrics}}``.
    """

    scenario: Scenario
    protocol: str
    results: dict[str, SimulationResult | GantryResult]
    metrics: dict[str, dict]
    warnings: list[str] = field(default_factory=list)

    @property
    def is_gantry(self) -> bool:
        return self.scenario.is_gantry

    def to_json(self, command: list[str] | None = None) -> dict:
        """The ``metrics.json`` document (layout: ``metrics.schema.json``; SI units, listed
        under ``units``). ``command``: the command line to record (default ``sys.argv``)."""
        text = self.scenario.to_yaml()
        runs, contour = [], []
        for name, result in self.results.items():
            axes = {"x": result.x, "y": result.y} if self.is_gantry else {"x": result}
            for axis, run in axes.items():
                p = run.params
                metrics = self.metrics[name][axis] if self.is_gantry else self.metrics[name]
                runs.append({
                    "controller": name, "axis": axis, "protocol": self.protocol,
                    "status": run.status.name, "message": run.status.message,
                    "Ts": p["Ts"], "duration": p["duration"],
                    "samples": int(run.time.size),
                    "steady_window": [self.scenario.steady_after, p["duration"]],
                    "controller_parameters": p["controller"],
                    "metrics": metrics,
                })  # fmt: skip
            if self.is_gantry:
                contour.append({"controller": name, "status": result.status.name,
                                "window": self.scenario.contour_window,
                                "metrics": self.metrics[name]["xy"]})  # fmt: skip
        doc = {
            "schema": "servogantry-metrics",
            "schema_version": SCHEMA_VERSION,
            "servogantry_version": package_version(),
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "command": list(sys.argv if command is None else command),
            "scenario": {
                "name": self.scenario.name,
                "sha256": hashlib.sha256(text.encode()).hexdigest(),
                "definition": text,
            },
            "protocol": self.protocol,
            "gains_source": GAINS_SOURCE[self.protocol],
            "units": {"time": "s", **METRIC_UNITS, **(CONTOUR_UNITS if self.is_gantry else {})},
            "runs": runs,
            "warnings": list(self.warnings),
        }
        if self.is_gantry:
            doc["contour"] = contour
        return doc


def protocol_controller(scenario: Scenario, name: str, protocol: str) -> Controller:
    """The controller ``name`` as configured for a comparison protocol."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol = {protocol!r}: must be one of {PROTOCOLS}")
    controller = scenario.controller(name)
    if protocol == "activity":
        gains = tuned_gains(scenario.name, name)
        controller = type(controller)(**{**controller.model_dump(), **gains})
    return controller


def gantry_metrics(scenario: Scenario, result: GantryResult) -> dict[str, dict]:
    """Per-axis tracking metrics and the contour metrics of a gantry run."""
    contour = result.contour_metrics(window=scenario.contour_window)
    return {
        "x": tracking_metrics(result.x, steady_after=scenario.steady_after),
        "y": tracking_metrics(result.y, steady_after=scenario.steady_after),
        "xy": {k: float(contour[k]) for k in ("contour_rms", "contour_max", "reversal_peak")},
    }


def run_comparison(
    scenario: Scenario,
    controllers: list[str] | None = None,
    protocol: str = "bandwidth",
    on_done: Callable[[str, SimulationResult | GantryResult], None] | None = None,
) -> Comparison:
    """Simulate each controller on ``scenario`` (default: ``scenario.controllers``)."""
    names = controllers or scenario.controllers
    results, metrics = {}, {}
    for name in names:
        if scenario.is_gantry:
            pair = tuple(protocol_controller(scenario, name, protocol) for _ in "xy")
            result = simulate_gantry(pair, **scenario.gantry_kwargs())
            metrics[name] = gantry_metrics(scenario, result)
        else:
            result = simulate(
                protocol_controller(scenario, name, protocol), **scenario.simulate_kwargs()
            )
            metrics[name] = tracking_metrics(result, steady_after=scenario.steady_after)
        results[name] = result
        if on_done is not None:
            on_done(name, result)
    warnings = [
        f"{name}: {r.status.message} (metrics cover the {r.time[-1]:.6g} s that ran)"
        for name, r in results.items()
        if not r.success
    ]
    return Comparison(scenario, protocol, results, metrics, warnings)
