"""What the tuner refuses before its first simulation: a gantry scenario, and a tuning
whose simulations would take too long.

A tuning runs the same scenario tens to hundreds of times
(:func:`~servogantry.tuning.tuner.total_evaluations`),
so a stage that makes each simulation slow makes the tuning take hours: a very light
moving mass against the LuGre bristles (``axis.M = 1e-6`` kg asks for 63 000 plant
sub-steps per control period), a very stiff mode, a very long run. The work is
estimated up front as the simulator estimates a run's (samples x sub-steps per sample x
slope evaluations per sub-step x (1 + disturbance sines),
:func:`servogantry.simulation.engine.check_work`), times the simulations, and refused
beyond the work limit in force (``work_limit("evaluations")``: 1e10 slope evaluations by
default, tens of minutes; ``servogantry tune --max-work``). The frequency-response
measurements of the robustness limit come on top: the estimate is a lower bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.simulation.engine import minimum_substeps, work_limit
from servogantry.simulation.engine.extended import extended_substeps
from servogantry.simulation.engine.integrator import sliding_substeps
from servogantry.simulation.scenario import Scenario

#: Right-hand-side evaluations per plant sub-step of each integration method (the
#: simulator's own estimate: Dormand-Prince's six stages and an occasional reversal).
SLOPE_EVALUATIONS = {"rk4": 4, "dp5": 7}
#: Instants at which the reference is sampled for its peak speed (at most).
_SPEED_SAMPLES = 100_001


@dataclass(frozen=True)
class SimulationWork:
    """The estimated work of one simulation of a scenario's nominal stage: ``samples``,
    plant ``substeps`` per sample, slope ``evaluations`` in all, and what sets the
    sub-steps (``cause``, a phrase naming the fields)."""

    samples: int
    substeps: int
    evaluations: float
    cause: str


def check_tunable(scenario: Scenario) -> None:
    """Refuse a gantry scenario (a 2-D trajectory): the tuner tunes one axis."""
    if scenario.is_gantry:
        raise ParameterError(
            f"scenario {scenario.name!r} is a gantry scenario (a 2-D trajectory, "
            f"{scenario.trajectory.kind}): the tuner tunes single-axis scenarios. The "
            "built-in circle runs protocol 2 with sine's stored gains (`servogantry run "
            "circle --protocol activity`); for a gantry of your own, tune a single-axis "
            "copy of its stage (a 1-D trajectory such as sine) and pass that gains file "
            "to run with --force-gains"
        )


def simulation_work(sc: Scenario) -> SimulationWork:
    """:class:`SimulationWork` of one run of the nominal stage ``sc``
    (:func:`~servogantry.tuning.tuner.nominal_scenario`; the rigid body of the activity
    budget's run needs no more). A :class:`ParameterError` for a stage the simulator
    refuses outright (beyond its sub-step limit)."""
    integ, Ts, axis, friction = sc.integrator, sc.Ts, sc.axis, sc.friction
    samples = max(1, round(sc.duration / Ts))
    m = axis.M
    causes = [
        (
            minimum_substeps(integ, axis, friction, Ts),
            f"the sticking bristle mode (friction.beta0, beta1 with axis.M = {m:.6g} kg)",
        )
    ]
    dyn = sc.dynamics
    if dyn.two_mass is not None:
        motor = axis.replace(M=dyn.two_mass.motor_mass)
        causes.append((minimum_substeps(integ, motor, friction, Ts),
                       "the sticking bristle mode on dynamics.two_mass.motor_mass = "
                       f"{dyn.two_mass.motor_mass:.6g} kg"))  # fmt: skip
    if not dyn.is_rigid:
        causes.append((extended_substeps(dyn, integ, Ts, 1),
                       "the fastest rate of dynamics (the coupling mode, further modes, "
                       "actuator lag)"))  # fmt: skip
    times = np.linspace(0.0, sc.duration, min(samples, _SPEED_SAMPLES))
    speed = float(np.max(np.abs(sc.trajectory.sample(times)[:, 1])))
    sliding = sliding_substeps(integ, friction, Ts, speed if math.isfinite(speed) else 0.0)
    causes.append((int(min(sliding, 2**62)),
                   f"the LuGre sliding rate (friction.sigma0) at the reference's peak speed "
                   f"{speed:.4g} m/s"))  # fmt: skip
    substeps, cause = max(causes, key=lambda c: c[0])
    substeps = max(substeps, integ.substeps)
    if substeps == integ.substeps:
        cause = f"integrator.substeps = {integ.substeps}"
    sines = int(sc.disturbance.to_array()[0])
    evaluations = float(samples) * substeps * SLOPE_EVALUATIONS[integ.method] * (1 + sines)
    return SimulationWork(samples, substeps, evaluations, cause)


def check_tuning_work(scenario: Scenario, simulations: int, what: str = "tune") -> None:
    """Refuse a tuning of ``simulations`` runs of the nominal stage ``scenario`` whose
    estimated slope evaluations (:func:`simulation_work`) exceed the work limit in force,
    before any runs; the message names the figures, what sets them and what to change."""
    work = simulation_work(scenario)
    total = simulations * work.evaluations
    limit = work_limit("evaluations")
    if total <= limit:
        return
    if work.substeps > 100:
        fix = (f"a stage that needs {work.substeps} sub-steps per sample is most likely a "
               "unit slip: check axis.M, the friction's and the dynamics' fields")  # fmt: skip
    else:
        fix = "shorten the scenario (duration) or lower --max-evaluations"
    raise ParameterError(
        f"{what} {scenario.name!r}: {simulations} simulations of about {work.evaluations:.3g} "
        f"slope evaluations each ({work.samples} samples x {work.substeps} plant sub-steps "
        f"per sample, set by {work.cause}) make {total:.3g} at least, beyond the limit of "
        f"{limit:.3g} (tens of minutes of computing; raise it with --max-work or "
        f"servogantry.simulation.work_limits(evaluations=...)): {fix}"
    )
