"""The supervisor's limits and hold budget of a deployed loop, from the controller's simulation.

Shared by ``codegen --runner`` and ``realtime``: the limits the scenario's
``supervisor:`` section does not set are derived from the controller's
simulation (:mod:`servogantry.codegen.runner.limits`, twice the simulated
peaks, never below the defaults), the ones it sets are checked against it
(warnings), and the hold budget ``--max-late`` defaults to the controller's
tolerated hold (:mod:`servogantry.realtime.hold_budget`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SupervisorLimits:
    """The supervisor limits and hold budget a deployed loop (the C runner, ``realtime``) runs with.

    ``config`` is the scenario's ``supervisor:`` section with every limit it does not
    set derived from the controller's simulation (:mod:`servogantry.codegen.runner.limits`);
    ``check`` is the check of those limits against the simulation (its ``warnings``: given
    limits the simulated run would exceed); ``budget`` is the hold budget of the tightest
    axis (:func:`servogantry.realtime.hold_budget.run_hold_budget`).
    """

    config: object  # SupervisorConfig
    check: object  # LimitCheck
    budget: dict

    def record(self) -> dict:
        """For ``runner.json`` and the run's summary."""
        return {"supervisor_check": self.check.record(), "max_late_source": self.budget["source"]}


def supervisor_limits(sc, config, controller: str, rate: float, max_late: float | None,
                  axes: tuple[str, ...]) -> SupervisorLimits:  # fmt: skip
    """Derive the supervisor's unset limits from ``controller``'s simulation on ``sc`` at
    ``rate`` [Hz], check them, and find the hold budget (``max_late`` [s] when given).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    config : SupervisorConfig
        Its ``supervisor:`` section (the fields it sets are kept).
    controller : str
        Controller name.
    rate : float
        Loop rate [Hz].
    max_late : float or None
        ``--max-late`` [s]; None: the controller's tolerated hold.
    axes : tuple of str
        The axes the loop drives.
    """
    from dataclasses import replace

    from servogantry.codegen.runner.limits import check_supervisor_limits
    from servogantry.realtime.hold_budget import run_hold_budget

    first = check_supervisor_limits(sc, controller, rate, config)
    derived = {k: v for k, v in first.derived.items()
               if v is not None and k != "u_max" and k not in first.given}  # fmt: skip
    config = config.model_copy(update=derived)
    check = check_supervisor_limits(sc, controller, rate, config, peaks=first.peaks)
    budgets = [run_hold_budget(sc, controller, rate, config, max_late, axis=a) for a in axes]
    budget = min(budgets, key=lambda b: b["max_late"])
    check = replace(check, given=first.given, hold=budget)
    return SupervisorLimits(config=config, check=check, budget=budget)
