"""Sampled-data loop, trajectories, results and metrics."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.simulation.assessment import Assessment, assess_result
    from servogantry.simulation.batch import simulate_batch
    from servogantry.simulation.contour import contour_metrics
    from servogantry.simulation.engine import Integrator, rebuild_simulation, simulate, work_limits
    from servogantry.simulation.gantry import Coupling, GantryResult, simulate_gantry
    from servogantry.simulation.metrics import tracking_metrics
    from servogantry.simulation.paths import (
        Circle,
        CsvPath,
        Lissajous,
        SegmentPath,
        Trajectory2D,
        square,
        star,
    )
    from servogantry.simulation.results import CORE_SIGNALS, SimulationResult, Status
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
    from servogantry.simulation.trajectories import (
        Chirp,
        CsvTrajectory,
        Hold,
        MultiSine,
        PointToPoint,
        Sine,
        Trajectory,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "BUILTIN_SCENARIOS",
    "CORE_SIGNALS",
    "Assessment",
    "Chirp",
    "Circle",
    "Coupling",
    "CsvPath",
    "CsvTrajectory",
    "GantryResult",
    "Hold",
    "Integrator",
    "Lissajous",
    "MultiSine",
    "PointToPoint",
    "Scenario",
    "SegmentPath",
    "SimulationResult",
    "Sine",
    "Status",
    "Trajectory",
    "Trajectory2D",
    "assess_result",
    "contour_metrics",
    "load_scenario",
    "rebuild_simulation",
    "simulate",
    "simulate_batch",
    "simulate_gantry",
    "square",
    "star",
    "tracking_metrics",
    "work_limits",
]
