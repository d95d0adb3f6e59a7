"""One documented tuner for every controller (comparison protocol 2).

Procedure, identical for each controller:

1. The plant is the scenario's *nominal* model (the controllers' model:
   tuning never sees the true plant of a mismatch scenario).
2. The activity budget is that of the reference design, the protocol-1 PID
   (triple pole at 40 Hz) on the same nominal scenario's rigid body (its
   ``dynamics`` removed: on a flexible stage that PID is not even stable):
   RMS u at most ``rms_u_factor`` (1.1) times its RMS u, total variation of
   u per second at most ``tv_factor`` (2.0) times its value.
3. Robustness: the sensitivity peak ``Ms`` of the loop, measured with the
   frequency-response experiment of :func:`servogantry.frequency.frf.measure_loop`
   (sliding regime, the scenario's sensor, filters and dynamics), at most
   ``max_sensitivity_db`` (6 dB: then the gain margin is at least 6 dB and the
   phase margin at least 29 degrees). A loop whose measurement fails (it does
   not settle, the velocity reverses) counts as ``Ms = inf``.
4. The controller's tunable gains (``TUNABLE``) are searched in log space by
   Nelder-Mead (``scipy.optimize.minimize``) from the controller's defaults,
   with the same evaluation budget, minimising ``rms_error * (1 + 20 *
   violation)``, the violation being the sum of the relative cap excesses and
   ``(Ms - limit) / limit`` [dB] beyond the limit; each discrete variant listed
   is tuned in turn with the same evaluation budget. A tuned law keeps its
   name: every built-in lists one variant, its own defaults (``asmc`` is the
   paper's law, first-order surface and measured compensation; its integral
   surface with desired compensation is ``asmc-integral``, tuned as itself). A
   start whose loop breaks the robustness limit is first backed off: its
   gains scaled as a lower bandwidth (``BACKOFF``; halving at most
   ``BACKOFF_STEPS`` times), so that the search starts from a working loop.
5. Every run is judged (:func:`servogantry.simulation.assessment.assess_result`:
   ``OK``, ``SATURATED``, ``UNSTABLE`` or the simulator's stop). The result is
   the run of lowest RMS error among those within the limits whose run is
   ``OK``: it is ``feasible``. When there is none, it is the run of lowest cost,
   not feasible, and its ``status`` and ``reasons`` say what is wrong with it.

Before any simulation, a gantry scenario is refused (the tuner tunes one axis), and
so is a tuning whose simulations would take too long (:mod:`.preflight`); the
activity budget refuses a stage on which the reference design itself is not ``OK``
(it cannot follow the reference: there is no activity to budget).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from servogantry.controllers import CONTROLLERS, PID
from servogantry.controllers.base import ControlContext
from servogantry.frequency.frf import measure_loop
from servogantry.lazy import lazy_module
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.simulation.assessment import Assessment, assess_result
from servogantry.simulation.engine import simulate
from servogantry.simulation.metrics import tracking_metrics
from servogantry.simulation.scenario import Scenario
from servogantry.tuning.preflight import check_tunable, check_tuning_work

#: SciPy's optimisers (about 0.4 s to import), loaded when a tuning starts.
optimize = lazy_module("scipy.optimize")

#: Gains searched per controller, and discrete variants tried in turn. A tuned law keeps
#: its name: each controller is tuned as itself, its own defaults the one variant
#: (``asmc``: the paper's law, first-order surface and measured compensation;
#: ``asmc-fixed``: its ablation with the adaptation off; ``asmc-integral``: integral
#: surface, desired compensation, ``theta3 = sigma0 theta2``).
TUNABLE: dict[str, dict[str, Any]] = {
    "pid": {"gains": ("kp", "ki", "kd"), "variants": [{}]},
    "pid-lugre": {"gains": ("kp", "ki", "kd"), "variants": [{}]},
    "pd": {"gains": ("bandwidth_hz",), "variants": [{}]},
    "smc": {"gains": ("lam", "k1", "phi"), "variants": [{}]},
    "asmc": {"gains": ("lam", "k1", "phi"), "variants": [{}]},
    "asmc-integral": {"gains": ("lam", "k1", "phi"), "variants": [{}]},
    "asmc-fixed": {"gains": ("lam", "k1", "phi"), "variants": [{}]},
    "cascade": {
        "gains": ("position_gain", "velocity_gain", "velocity_integral_time"),
        "variants": [{}],
    },
}

_PENALTY = 20.0
#: Robustness limit of step 3: the sensitivity peak Ms [dB].
MS_LIMIT_DB = 6.0
#: How each tunable gain scales with the loop's bandwidth (exponent per gain of
#: ``TUNABLE``): the PID's ``kp, ki, kd`` go as ``w^2, w^3, w``, the sliding
#: surface and reaching gain as ``w`` and the boundary layer as ``1 / w``; the cascade's
#: position and velocity gains as ``w``, its integral time as ``1 / w``.
BACKOFF: dict[str, tuple[float, ...]] = {
    "pid": (2.0, 3.0, 1.0),
    "pid-lugre": (2.0, 3.0, 1.0),
    "pd": (1.0,),
    "smc": (1.0, 1.0, -1.0),
    "asmc": (1.0, 1.0, -1.0),
    "asmc-integral": (1.0, 1.0, -1.0),
    "asmc-fixed": (1.0, 1.0, -1.0),
    "cascade": (1.0, 1.0, -1.0),
}
#: Most halvings of the bandwidth when backing off a start (step 4).
BACKOFF_STEPS = 6


@dataclass(frozen=True)
class ActivityBudget:
    """Caps on control activity: RMS u [V] and total variation of u [V/s]."""

    rms_u: float
    tv_u: float

    #: Ms limit [dB] (None: no robustness constraint).
    max_sensitivity_db: float | None = None

    def __post_init__(self) -> None:
        units = {"rms_u": "V", "tv_u": "V/s", "max_sensitivity_db": "dB"}
        for name, unit in units.items():
            value = getattr(self, name)
            if value is None and name == "max_sensitivity_db":
                continue
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if not (number and math.isfinite(value) and value > 0):
                raise ParameterError(
                    f"ActivityBudget: {name} = {value!r}: must be a finite number > 0 [{unit}]"
                )

    def violation(self, metrics: dict[str, float]) -> float:
        """Sum of relative excesses over the caps (0 when within budget), the Ms
        limit's included when it is set (``inf`` for a loop not measured)."""
        excess = max(0.0, metrics["rms_u"] / self.rms_u - 1.0) + max(
            0.0, metrics["u_total_variation_per_s"] / self.tv_u - 1.0
        )
        if self.max_sensitivity_db is not None:
            ms = metrics.get("sensitivity_peak_db", math.inf)
            limit = self.max_sensitivity_db
            excess += max(0.0, (ms - limit) / limit) if math.isfinite(ms) else math.inf
        return excess


@dataclass
class TuningResult:
    """Outcome of :func:`tune`: the best gains and their metrics."""

    scenario: str
    controller: str
    gains: dict[str, Any]
    metrics: dict[str, float]
    budget: ActivityBudget
    feasible: bool
    evaluations: int
    history: list[dict[str, Any]] = field(default_factory=list)
    #: The assessment of the tuned run (``OK``, ``SATURATED``, ``UNSTABLE`` or the
    #: simulator's stop) and its reasons, with the numbers.
    status: str = "OK"
    reasons: tuple[str, ...] = ()


def nominal_scenario(scenario: Scenario) -> Scenario:
    """The scenario with the true plant replaced by the controllers' nominal model. A
    flexible stage (``dynamics``) keeps its axis: the controllers' rigid model cannot
    carry the two masses, and the stage with its modes is the machine being tuned."""
    flexible = not scenario.dynamics.is_rigid
    return scenario.replace(
        axis=scenario.axis if flexible else (scenario.nominal_axis or scenario.axis),
        friction=scenario.nominal_friction or scenario.friction,
        nominal_axis=None,
        nominal_friction=None,
    )


def evaluate(
    scenario: Scenario, controller, robust: bool = False
) -> tuple[dict[str, float], Assessment]:
    """Tracking metrics of ``controller`` on ``scenario``, with ``sensitivity_peak_db``
    (Ms [dB], inf when the measurement fails) when ``robust``, and the run's
    assessment (step 5). A run the simulator stopped has ``{"rms_error": inf}`` and
    the simulator's status, its message first among the reasons."""
    result = simulate(controller, **scenario.simulate_kwargs())
    judged = assess_result(result, scenario.steady_after)
    if not result.success:
        return {"rms_error": math.inf}, dataclasses.replace(
            judged, reasons=(result.message, *judged.reasons)
        )
    metrics = tracking_metrics(result, steady_after=scenario.steady_after)
    if robust:
        metrics["sensitivity_peak_db"] = sensitivity_peak_db(scenario, controller)
    return metrics, judged


def sensitivity_peak_db(scenario: Scenario, controller) -> float:
    """Ms [dB] of ``controller``'s loop on ``scenario``, measured (step 3); inf when the
    measurement fails (a loop that does not hold the sliding traverse)."""
    try:
        ms = measure_loop(scenario, controller).sensitivity_peak_db
    except (ParameterError, FloatingPointError, ValueError):
        return math.inf
    return float(ms) if math.isfinite(ms) else math.inf


def activity_budget(
    scenario: Scenario,
    rms_u_factor: float = 1.1,
    tv_factor: float = 2.0,
    max_sensitivity_db: float | None = MS_LIMIT_DB,
) -> ActivityBudget:
    """The budget of step 2: the protocol-1 PID's activity on the rigid nominal stage
    times the factors, and the Ms limit of step 3 (None: none). A
    :class:`ParameterError` when that reference run is not ``OK`` or its command does
    not move (there is no activity to budget), or for a gantry scenario."""
    for name, value in (("rms_u_factor", rms_u_factor), ("tv_factor", tv_factor)):
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not (number and math.isfinite(value) and value > 0):
            raise ParameterError(f"activity_budget: {name} = {value!r}: must be a finite "
                                 "number > 0")  # fmt: skip
    check_tunable(scenario)
    rigid = nominal_scenario(scenario).replace(dynamics=Dynamics())
    m, judged = evaluate(rigid, PID())
    what = (f"activity budget of {scenario.name!r}: the reference design (the protocol-1 "
            "PID, triple pole at 40 Hz, on the rigid nominal stage)")  # fmt: skip
    if not judged.ok:
        raise ParameterError(f"{what} is {judged.status}: {judged.message}. {_reach(rigid)}")
    rms_u, tv_u = m["rms_u"], m["u_total_variation_per_s"]
    if not (rms_u > 0 and tv_u > 0):
        raise ParameterError(
            f"{what} has RMS u = {rms_u:.3g} V and TV u = {tv_u:.3g} V/s: its command does "
            "not move, so there is no activity to budget; give the scenario a moving "
            "reference (trajectory) or a disturbance"
        )
    return ActivityBudget(rms_u_factor * rms_u, tv_factor * tv_u, max_sensitivity_db)


def _reach(sc: Scenario) -> str:
    """What the actuator of ``sc`` can give against what its reference asks (for the
    message of a reference design that is not OK)."""
    axis = sc.axis
    times = np.linspace(0.0, sc.duration, min(round(sc.duration / sc.Ts) + 1, 100_001))
    accel = float(np.max(np.abs(sc.trajectory.sample(times)[:, 2])))
    breakaway = float(np.abs(sc.friction.steady_state_force(np.array([1e-12]))[0]))
    return (
        f"The budget would be that run's activity: there is nothing to tune to. The "
        f"actuator gives at most K_F K_u u_max = {axis.K_F * axis.K_u * axis.u_max:.3g} N "
        f"(axis.u_max = {axis.u_max:.3g} V); the reference asks for M max|yd''| = "
        f"{axis.M * accel:.3g} N (axis.M = {axis.M:.3g} kg) plus the friction (breakaway "
        f"{breakaway:.3g} N): check axis.M, K_F, K_u and u_max, and the reference"
    )


def _backed_off(nominal, base, names, x0, exponents, budget) -> np.ndarray:
    """The start ``x0`` (log gains), its bandwidth halved until the loop keeps the Ms limit
    (at most :data:`BACKOFF_STEPS` times); ``x0`` itself if it does or if no limit. When no
    halving reaches the limit: the one with the lowest measured Ms (the search's penalty
    then leads on from a loop it can measure), or the last one if none could be measured."""
    if budget.max_sensitivity_db is None:
        return x0
    x = np.array(x0, dtype=float)
    best, best_ms = x, math.inf
    for _ in range(BACKOFF_STEPS + 1):
        gains = {g: float(np.exp(v)) for g, v in zip(names, x, strict=True)}
        ms = sensitivity_peak_db(nominal, type(base)(**{**base.model_dump(), **gains}))
        if ms <= budget.max_sensitivity_db:
            return x
        if ms < best_ms or not math.isfinite(best_ms):
            best, best_ms = x, ms if math.isfinite(ms) else best_ms
        x = x - math.log(2.0) * np.asarray(exponents)
    return best


def _start_gains(controller, ctx=None) -> dict[str, float]:
    """Explicit starting values of the tunable gains (resolving bandwidth rules; the
    cascade's rule needs the nominal ``ctx``, a ``ControlContext``)."""
    values = controller.model_dump()
    if hasattr(controller, "cascade_gains") and ctx is not None:  # drive cascade
        values.update(controller.cascade_gains(ctx))
    if hasattr(controller, "gains"):  # PID family
        values.update(dict(zip(("kp", "ki", "kd"), controller.gains(), strict=True)))
    if hasattr(controller, "surface_gains"):  # sliding-mode family
        values.update(dict(zip(("lam", "k1"), controller.surface_gains(), strict=True)))
    return values


def check_tuning(
    scenario: Scenario, controllers, max_evaluations: int = 60, budget: bool = True
) -> None:
    """Everything :func:`tune` of each of ``controllers`` (and :func:`activity_budget`
    when ``budget``) refuses before any simulation: an unknown controller, a bad
    ``max_evaluations``, a gantry scenario, a tuning whose simulations would take too
    long (:func:`~servogantry.tuning.preflight.check_tuning_work`)."""
    for name in controllers:
        if name not in TUNABLE:
            raise ParameterError(f"controller {name!r}: tunable ones are {', '.join(TUNABLE)}")
    number = isinstance(max_evaluations, int) and not isinstance(max_evaluations, bool)
    if not (number and max_evaluations >= 1):
        raise ParameterError(f"max_evaluations = {max_evaluations!r}: must be a whole number >= 1")
    check_tunable(scenario)
    runs = sum(total_evaluations(n, max_evaluations) - 1 for n in controllers) + int(budget)
    check_tuning_work(nominal_scenario(scenario), runs)


def tune(
    scenario: Scenario,
    controller: str,
    budget: ActivityBudget | None = None,
    max_evaluations: int = 60,
    progress: Callable[[int, float], None] | None = None,
) -> TuningResult:
    """Tune ``controller`` on ``scenario`` by the procedure of the module docstring.

    A :class:`ParameterError` before any simulation for what :func:`check_tuning`
    refuses, and from :func:`activity_budget` (when ``budget`` is None)."""
    check_tuning(scenario, [controller], max_evaluations, budget is None)
    nominal = nominal_scenario(scenario)
    budget = budget or activity_budget(scenario)
    spec = TUNABLE[controller]
    history: list[dict[str, Any]] = []
    for variant in spec["variants"]:
        base = CONTROLLERS[controller](**{**scenario.gains.get(controller, {}), **variant})
        start = _start_gains(base, ControlContext(Ts=nominal.Ts, axis=nominal.axis,
                                                  friction=nominal.friction))  # fmt: skip
        x0 = np.log([start[g] for g in spec["gains"]])
        x0 = _backed_off(nominal, base, spec["gains"], x0, BACKOFF[controller], budget)

        def objective(x, base=base, variant=variant):
            gains = {g: float(np.exp(v)) for g, v in zip(spec["gains"], x, strict=True)}
            try:
                candidate = type(base)(**{**base.model_dump(), **gains})
            except ValueError:
                return 1.0
            m, judged = evaluate(nominal, candidate, budget.max_sensitivity_db is not None)
            violation = budget.violation(m) if math.isfinite(m["rms_error"]) else math.inf
            cost = (
                m["rms_error"] * (1.0 + _PENALTY * violation) if math.isfinite(violation) else 1.0
            )
            history.append({"gains": {**variant, **gains}, "metrics": m, "cost": cost,
                            "status": judged.status, "reasons": judged.reasons})  # fmt: skip
            if progress is not None:
                progress(len(history), cost)
            return cost

        optimize.minimize(
            objective,
            x0,
            method="Nelder-Mead",
            options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-12},
        )
    if not history:
        raise ParameterError(
            f"tune {controller}: no candidate gains could be built from the start "
            f"{scenario.gains.get(controller, {})!r} (the scenario's gains of {controller})"
        )
    feasible = [
        h
        for h in history
        if math.isfinite(h["metrics"]["rms_error"])
        and budget.violation(h["metrics"]) == 0.0
        and h["status"] == "OK"
    ]
    pool = feasible or history
    best = min(pool, key=lambda h: h["metrics"]["rms_error"] if feasible else h["cost"])
    return TuningResult(
        scenario=scenario.name, controller=controller, gains=best["gains"],
        metrics=best["metrics"], budget=budget, feasible=bool(feasible),
        evaluations=len(history), history=history, status=best["status"],
        reasons=tuple(best["reasons"]),
    )  # fmt: skip


def total_evaluations(controller: str, max_evaluations: int = 60) -> int:
    """Simulations :func:`tune` spends on ``controller`` at most: ``max_evaluations`` per
    discrete variant (one for every built-in controller), plus one for the activity
    budget."""
    return len(TUNABLE[controller]["variants"]) * max_evaluations + 1
