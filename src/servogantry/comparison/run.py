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

from servogantry.about import package_version
from servogantry.comparison.verdict import verdict
from servogantry.controllers import Controller
from servogantry.simulation.assessment import ASSESSED, Assessment, assess_result
from servogantry.simulation.engine import simulate
from servogantry.simulation.gantry import GantryResult, simulate_gantry
from servogantry.simulation.metrics import METRIC_UNITS, tracking_metrics
from servogantry.simulation.motion_metrics import (
    MOTION_METRIC_UNITS,
    default_settle_floor,
    motion_metrics,
)
from servogantry.simulation.results import SimulationResult
from servogantry.simulation.scenario import Scenario
from servogantry.tuning import GainsFile, GainsFileError, check_gains_apply, stored_gains

PROTOCOLS = ("bandwidth", "activity")
#: Where each protocol's gains come from (figure captions, metrics.json, the report); the
#: activity protocol names its gains file after this.
GAINS_SOURCE = {
    "bandwidth": "protocol 1: equal design bandwidth, gains from each controller's bandwidth_hz",
    "activity": "protocol 2: tuned to equal control activity",
}


class NoGainsError(GainsFileError):
    """Protocol 2 on a scenario with no stored gains and no gains file given."""

    def __init__(self, scenario: Scenario, controllers: list[str]):
        self.scenario, self.controllers = scenario, list(controllers)
        super().__init__(
            f"no protocol-2 gains for scenario {scenario.name!r} (stored gains belong to the "
            "built-in scenarios, unchanged): tune it with `servogantry tune FILE.yaml "
            f"--controllers {','.join(controllers)} --out tuned.yaml`, then run "
            f"`servogantry run FILE.yaml --controllers {','.join(controllers)} --protocol "
            "activity --gains tuned.yaml`"
        )


#: Version of the metrics.json layout (servogantry/comparison/metrics.schema.json).
SCHEMA_VERSION = 3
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
    assessments : dict
        ``{name: {axis: Assessment}}``: each run's status (``OK``, ``SATURATED``,
        ``UNSTABLE`` or the simulator's stop, :mod:`servogantry.simulation.assessment`);
        :meth:`status` gives a controller's worst, :attr:`verdict` who won.
    """

    scenario: Scenario
    protocol: str
    results: dict[str, SimulationResult | GantryResult]
    metrics: dict[str, dict]
    warnings: list[str] = field(default_factory=list)
    gains: GainsFile | None = None
    #: Each controller's :class:`Assessment` per axis (``"x"``; a gantry's ``"x"``, ``"y"``).
    assessments: dict[str, dict[str, Assessment]] = field(default_factory=dict)

    def status(self, name: str) -> Assessment:
        """Controller ``name``'s verdict: the worse of its axes' (a stop is the worst)."""
        return max(self.assessments[name].values(), key=_severity)

    @property
    def verdict(self) -> dict:
        """Who won, by how much, at what activity (:func:`~.verdict.verdict`)."""
        if self.is_gantry:
            errors = {n: m["xy"]["contour_rms"] for n, m in self.metrics.items()}
            activity = {n: m["x"] for n, m in self.metrics.items()}
            resolution = max(self.scenario.sensor.resolution, self.scenario.sensor_y.resolution)
            metric = "contour_rms"
        else:
            errors = {n: m["rms_error_steady"] for n, m in self.metrics.items()}
            activity = self.metrics
            resolution, metric = self.scenario.sensor.resolution, "rms_error_steady"
        statuses = {n: self.status(n) for n in self.metrics}
        return verdict(self.protocol, errors, activity, statuses, resolution, metric)

    @property
    def gains_source(self) -> str:
        """Where the gains came from: the protocol, and for protocol 2 the gains file (or
        the stored gains) and the scenario it was tuned on; explicit ``gains:`` of the
        scenario are named under protocol 1."""
        text = GAINS_SOURCE[self.protocol]
        if self.gains is not None:
            return f"{text}, {self.gains.source} (tuned on {self.gains.scenario_name!r})"
        explicit = sorted(n for n in self.results if self.scenario.gains.get(n))
        if explicit:
            text += f"; the scenario's gains: for {', '.join(explicit)}"
        return text

    @property
    def is_gantry(self) -> bool:
        return self.scenario.is_gantry

    def to_json(self, command: list[str] | None = None) -> dict:
        """The ``metrics.json`` document (layout: ``metrics.schema.json``; SI units, listed
        under ``units``). ``command``: the command line to record (default ``sys.argv``)."""
        text = self.scenario.to_yaml()
        runs, contour = [], []
        steady = self.scenario.steady_after
        trajectory = None if self.is_gantry else self.scenario.trajectory
        for name, result in self.results.items():
            axes = {"x": result.x, "y": result.y} if self.is_gantry else {"x": result}
            for axis, run in axes.items():
                p = run.params
                metrics = self.metrics[name][axis] if self.is_gantry else self.metrics[name]
                settings = self.scenario.motion
                floor = (default_settle_floor(run) if settings.settle_floor is None
                         else settings.settle_floor)  # fmt: skip
                motion, moves = motion_metrics(run, trajectory, steady, settings.moving_window,
                                               settings.settle_fraction, floor)  # fmt: skip
                judged = self.assessments[name][axis]
                runs.append({
                    "controller": name, "axis": axis, "protocol": self.protocol,
                    "status": judged.status, "message": _message(run, judged),
                    "assessment": judged.to_dict(),
                    "Ts": p["Ts"], "duration": p["duration"],
                    "samples": int(run.time.size),
                    "steady_window": [self.scenario.steady_after, p["duration"]],
                    "controller_parameters": p["controller"],
                    "metrics": {**metrics, **motion},
                    "motion_parameters": {
                        "moving_window": settings.moving_window,
                        "settle_fraction": settings.settle_fraction, "settle_floor": floor},
                    "moves": moves,
                })  # fmt: skip
            if self.is_gantry:
                contour.append({"controller": name, "status": self.status(name).status,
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
            "gains_source": self.gains_source,
            "gains_file": None
            if self.gains is None
            else {
                "source": self.gains.source,
                "tuned_on": self.gains.scenario_name,
                "sha256": self.gains.scenario_sha256,
                "servogantry_version": self.gains.servogantry_version,
            },
            "units": {
                "time": "s",
                **METRIC_UNITS,
                **MOTION_METRIC_UNITS,
                **(CONTOUR_UNITS if self.is_gantry else {}),
            },
            "runs": runs,
            "verdict": self.verdict,
            "warnings": list(self.warnings),
        }
        if self.is_gantry:
            doc["contour"] = contour
        return doc


def _severity(judged: Assessment) -> int:
    """Rank of a status: OK < SATURATED < UNSTABLE < a stop of the simulator."""
    return ASSESSED.index(judged.status) if judged.status in ASSESSED else len(ASSESSED)


def _message(run: SimulationResult, judged: Assessment) -> str:
    """A run's message: the simulator's outcome, then the assessment's reasons."""
    return "; ".join([run.status.message, *judged.reasons])


def protocol_controller(
    scenario: Scenario, name: str, protocol: str, gains: GainsFile | None = None
) -> Controller:
    """The controller ``name`` as configured for a comparison protocol: protocol 2 takes
    the gains of ``gains`` (default: the scenario's stored gains, see
    :func:`~servogantry.tuning.stored_gains`) over the scenario's."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol = {protocol!r}: must be one of {PROTOCOLS}")
    controller = scenario.controller(name)
    if protocol == "activity":
        gains = gains or stored_gains(scenario)
        if gains is None:
            raise NoGainsError(scenario, [name])
        controller = type(controller)(**{**controller.model_dump(), **gains.gains(name)})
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
    gains: GainsFile | None = None,
    force_gains: bool = False,
) -> Comparison:
    """Simulate each controller on ``scenario`` (default: ``scenario.controllers``).

    Protocol 2 (``"activity"``) takes its gains from ``gains`` (a gains file, which must
    have been tuned on this scenario unless ``force_gains``: a warning then) or else the
    scenario's stored gains; :class:`NoGainsError` when there are none, before any
    simulation. ``gains`` is for protocol 2 only.
    """
    names = list(controllers or scenario.controllers)
    warnings: list[str] = []
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol = {protocol!r}: must be one of {PROTOCOLS}")
    if gains is not None and protocol != "activity":
        raise ValueError("gains: a gains file holds protocol-2 gains: use protocol='activity'")
    if protocol == "activity":
        if gains is not None:
            warnings += check_gains_apply(gains, scenario, force_gains)
        else:
            gains = stored_gains(scenario)
        if gains is None:
            raise NoGainsError(scenario, names)
        missing = [n for n in names if n not in gains.controllers]
        if missing:
            raise GainsFileError(
                f"{gains.source}: no gains for {', '.join(missing)} (it has "
                f"{', '.join(gains.controllers)}): tune them, or leave them out of the "
                "controllers"
            )
    results, metrics, assessments = {}, {}, {}
    steady = scenario.steady_after
    for name in names:
        if scenario.is_gantry:
            pair = tuple(protocol_controller(scenario, name, protocol, gains) for _ in "xy")
            result = simulate_gantry(pair, **scenario.gantry_kwargs())
            metrics[name] = gantry_metrics(scenario, result)
            assessments[name] = {
                a: assess_result(r, steady) for a, r in (("x", result.x), ("y", result.y))
            }
        else:
            result = simulate(
                protocol_controller(scenario, name, protocol, gains), **scenario.simulate_kwargs()
            )
            metrics[name] = tracking_metrics(result, steady_after=scenario.steady_after)
            assessments[name] = {"x": assess_result(result, steady)}
        results[name] = result
        if on_done is not None:
            on_done(name, result)
    warnings += [
        f"{name}: {r.status.message} (metrics cover the {r.time[-1]:.6g} s that ran)"
        for name, r in results.items()
        if not r.success
    ]
    comparison = Comparison(scenario, protocol, results, metrics, warnings, gains, assessments)
    for name in names:
        for axis, judged in assessments[name].items():
            if judged.status in ASSESSED[1:]:
                where = f"{name} ({axis} axis)" if scenario.is_gantry else name
                warnings.append(f"{where}: {judged.status}: {judged.message}")
    return comparison
