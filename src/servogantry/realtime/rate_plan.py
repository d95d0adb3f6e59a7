"""The loop rate of a deployed controller: its design rate, or another one checked first.

A scenario's controller is designed for the scenario's sample time ``Ts``:
its gains, observer and finite-time law are discretised for it. The C runner
(``codegen --runner``) and ``servogantry realtime`` therefore run at the
*design rate* ``1 / Ts`` unless told otherwise. Every built-in law is packed
from a :class:`~servogantry.controllers.base.ControlContext` holding the
period, so another rate re-discretises it (the PID's and PD's integrator and
filters, the ASMC's observer, adaptive laws and sliding law all take the new
period). Whether the law still does its job at that period is not a property
of its equations alone: :func:`plan_rate` simulates the scenario with the
re-discretised controller (the compiled simulator, the scenario's stage,
sensor and disturbance) and allows the rate only when that run is ``OK``
(:mod:`servogantry.simulation.assessment`) and its largest error stays
within the supervisor's following-error limit. Otherwise it refuses, naming
what the simulation showed, unless the caller forces it (then the plan says
so). The plan's :meth:`RatePlan.record` goes into ``runner.json`` and the
real-time summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from servogantry.errors import ParameterError

__all__ = ["RatePlan", "design_rate", "plan_rate"]

#: Relative difference of two rates below which they count as the same.
SAME_RATE = 1e-9


def design_rate(scenario) -> float:
    """``1 / Ts`` of the scenario [Hz]: the rate its controllers are designed for."""
    return 1.0 / float(scenario.Ts)


@dataclass(frozen=True)
class RatePlan:
    """The rate a loop runs at and why.

    Parameters
    ----------
    rate : float
        The loop rate [Hz].
    design_rate : float
        ``1 / Ts`` of the scenario [Hz].
    statement : str
        One sentence: the design rate, or how the controller was re-discretised and
        what its simulation at the rate showed.
    simulated : dict
        At a rate other than the design rate: the simulation at that rate and at the
        design rate (``status``, ``reasons``, ``rms_error`` [m], ``max_error`` [m],
        ``peak_command`` [V]); empty at the design rate.
    forced : bool
        The simulation argued against the rate and the caller ran it anyway.
    """

    rate: float
    design_rate: float
    statement: str
    simulated: dict = field(default_factory=dict)
    forced: bool = False

    @property
    def rediscretised(self) -> bool:
        """Whether the rate differs from the design rate."""
        return abs(self.rate / self.design_rate - 1.0) > SAME_RATE

    def record(self) -> dict:
        """Plain mapping for ``runner.json`` and the run's JSON."""
        return {
            "rate": self.rate,
            "design_rate": self.design_rate,
            "rediscretised": self.rediscretised,
            "forced": self.forced,
            "statement": self.statement,
            **({"simulated": self.simulated} if self.simulated else {}),
        }


def _simulate_at(scenario, controller: str, Ts: float, axis: str) -> dict:
    """The scenario simulated with ``controller`` at period ``Ts``: its assessment and
    error and command figures (of ``axis`` for a gantry scenario)."""
    from servogantry.simulation.assessment import assess_result

    if scenario.is_gantry:
        from servogantry.simulation.gantry import simulate_gantry

        kwargs = {**scenario.gantry_kwargs(), "Ts": Ts}
        pair = (scenario.controller(controller), scenario.controller(controller))
        result = simulate_gantry(pair, **kwargs).axis(axis)
    else:
        from servogantry.simulation import simulate

        kwargs = {**scenario.simulate_kwargs(), "Ts": Ts}
        result = simulate(scenario.controller(controller), **kwargs)
    verdict = assess_result(result, scenario.steady_after)
    error = np.asarray(result["error"], dtype=np.float64)
    command = np.asarray(result["command"], dtype=np.float64)
    finite = np.isfinite(error).all()
    return {
        "Ts": Ts,
        "status": verdict.status,
        "reasons": list(verdict.reasons),
        "rms_error": float(np.sqrt(np.mean(error**2))) if finite else None,
        "max_error": float(np.abs(error).max()) if finite else None,
        "peak_command": float(np.abs(command).max()) if np.isfinite(command).all() else None,
    }


def _um(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 1e6:.3g} µm"


def plan_rate(
    scenario,
    controller: str,
    rate: float | None = None,
    *,
    following_error_max: float | None = None,
    axis: str = "x",
    force: bool = False,
    option: str = "--rate",
    force_option: str = "--force-rate",
) -> RatePlan:
    """The loop rate of ``controller`` on ``scenario``: the design rate by default, another
    ``rate`` [Hz] only after a simulation at it (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``Ts``, stage, gains).
    controller : str
        A built-in controller name (the scenario's gains apply).
    rate : float, optional
        The rate asked for [Hz]; None: the design rate.
    following_error_max : float, optional
        The supervisor's following-error limit [m]; a simulated error beyond it refuses
        the rate.
    axis : {"x", "y"}
        The axis a gantry scenario's loop drives.
    force : bool
        Allow a rate the simulation argues against (the plan records it).
    option, force_option : str
        The names of the rate and of the force, for messages.

    Raises
    ------
    ParameterError
        The simulation at ``rate`` is not ``OK`` or exceeds the following-error limit
        (without ``force``); the message gives the numbers and the design rate.
    """
    designed = design_rate(scenario)
    if rate is None or abs(float(rate) / designed - 1.0) <= SAME_RATE:
        return RatePlan(
            rate=designed,
            design_rate=designed,
            statement=f"{controller} at its design rate {designed:g} Hz (Ts = {scenario.Ts:g} s "
            f"of scenario {scenario.name!r})",
        )
    from servogantry.simulation.engine.checks import MAX_MEMORY, work_limits

    rate = float(rate)
    # the check's own simulations, under the default memory limit (a --max-memory given for
    # the loop's log is not theirs)
    with work_limits(memory=MAX_MEMORY):
        at_rate = _simulate_at(scenario, controller, 1.0 / rate, axis)
        at_design = _simulate_at(scenario, controller, 1.0 / designed, axis)
    problems = []
    if at_rate["status"] != "OK":
        problems.append(f"{at_rate['status']} ({'; '.join(at_rate['reasons'])})")
    if following_error_max is not None and (
        at_rate["max_error"] is None or at_rate["max_error"] > following_error_max
    ):
        problems.append(
            f"largest error {_um(at_rate['max_error'])} beyond the supervisor's "
            f"following-error limit {_um(following_error_max)}"
        )
    head = (
        f"{controller} was designed for Ts = {scenario.Ts:g} s ({designed:g} Hz); re-discretised "
        f"for {option} {rate:g} Hz (its law packed for Ts = {1.0 / rate:.6g} s) and simulated on "
        f"{scenario.name!r}"
    )
    peak = at_rate["peak_command"]
    figures = (
        f"RMS error {_um(at_rate['rms_error'])} (at the design rate "
        f"{_um(at_design['rms_error'])}), peak command "
        + ("n/a" if peak is None else f"{peak:.3g} V")
    )
    simulated = {"at_rate": at_rate, "at_design_rate": at_design}
    if problems and not force:
        raise ParameterError(
            f"{head}, it is {'; '.join(problems)}; {figures}. Run at the design rate "
            f"(leave out {option}), or give {force_option}"
        )
    statement = f"{head}: " + (
        f"{'; '.join(problems)}, run anyway (forced); {figures}" if problems else f"OK; {figures}"
    )
    return RatePlan(rate, designed, statement, simulated, forced=bool(problems))
