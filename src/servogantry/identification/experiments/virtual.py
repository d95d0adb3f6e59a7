"""The virtual stage: its encoder, open-loop runs, and the data it records."""

from __future__ import annotations

import numpy as np

from servogantry.controllers import OpenLoopCommand
from servogantry.identification.data import ExperimentData
from servogantry.models.base import ParameterError, Params
from servogantry.models.friction import FrictionModel, LuGre
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine import friction_record, simulate
from servogantry.simulation.engine.arguments import check_arguments, describe
from servogantry.simulation.results import SimulationResult
from servogantry.simulation.trajectories import Hold

__all__ = ["EXPERIMENT_SENSOR", "simulate_open_loop"]

#: The encoder of the virtual experiments: 0.1 µm quantisation and 0.02 µm rms
#: noise (docs/scenarios.md, "realistic" sensor option).
EXPERIMENT_SENSOR = Sensor(resolution=1e-7, noise_rms=2e-8, seed=0)


def _data_from(
    result: SimulationResult,
    experiment: str,
    settings: Params,
    axis: Axis,
    friction: FrictionModel,
    sensor: Sensor,
    disturbance: Disturbance,
) -> ExperimentData:
    if not result.success:
        raise ParameterError(f"virtual {experiment} experiment failed: {result.message}")
    meta = {
        "experiment": experiment,
        "virtual": True,
        "settings": settings.model_dump(mode="json"),
        "true": {
            "axis": axis.model_dump(mode="json"),
            "friction": friction_record(friction),
            "sensor": sensor.model_dump(mode="json"),
            "disturbance": disturbance.model_dump(mode="json"),
        },
        "replay": _replay_record(result, sensor),
    }
    return ExperimentData(
        time=result.time.copy(),
        position=result["measured_position"].copy(),
        command=result["command"].copy(),
        metadata=meta,
        source=f"virtual {experiment} experiment",
    )


def _replay_record(result: SimulationResult, sensor: Sensor) -> dict:
    """What replaying the run needs (``servogantry validate``, docs/validation.md).

    ``loop``: ``"open"`` (the logged command is the excitation) or
    ``"closed"`` (the ``trajectory`` went through ``controller``, designed
    on ``nominal_axis``); ``Ts`` [s]; the run's ``start_time`` [s] and
    ``initial_state`` ``(x1 [m], x2 [m/s], z [m])`` there; the encoder.
    """
    p = result.params
    closed = p["controller"]["name"] != OpenLoopCommand.name
    return {
        "loop": "closed" if closed else "open",
        "Ts": p["Ts"],
        "start_time": 0.0,
        "initial_state": list(p["initial_state"]),
        "sensor": sensor.model_dump(mode="json"),
        "controller": p["controller"] if closed else None,
        "trajectory": p["trajectory"] if closed else None,
        "nominal_axis": p["nominal_axis"] if closed else None,
        "nominal_friction": p["nominal_friction"] if closed else None,
    }


def _defaults(axis, friction, sensor, disturbance):
    return (
        axis or Axis(),
        friction or LuGre(),
        sensor or EXPERIMENT_SENSOR,
        disturbance if disturbance is not None else Disturbance.none(),
    )


def simulate_open_loop(
    command: np.ndarray,
    Ts: float,
    axis: Axis,
    friction: FrictionModel,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
    integrator=None,
    initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> SimulationResult:
    """Simulate a held command sequence ``u_k`` [V] (one per sample).

    Parameters
    ----------
    command : array, shape (n,)
        Command at each sample [V] (zero-order hold).
    Ts : float
        Sample period [s].
    axis, friction : parameter sets (or mappings of their fields)
        The stage and its friction.
    sensor, disturbance : parameter sets (or mappings), optional
        Encoder (default ideal) and external force (default none, as in
        :func:`servogantry.simulate`'s open-loop modes).
    integrator : Integrator, optional
        RK4 sub-stepping (default of :func:`servogantry.simulate`).
    initial_state : (x1, x2, z)
        Initial position [m], velocity [m/s], bristle deflection [m].

    Returns
    -------
    SimulationResult
        Stopped (``Status.POSITION_LIMIT``) beyond 1 m of travel: the fits
        run it with trial parameters, some of which send the stage away.
    """
    ctx = "simulate_open_loop"
    try:
        command = np.asarray(command, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{ctx}: command must be a 1-D array of numbers [V], got {describe(command)}"
        ) from None
    if command.ndim != 1 or command.size < 1:
        raise ParameterError(
            f"{ctx}: command must be a 1-D array of numbers [V], got shape {command.shape}"
        )
    if not (isinstance(Ts, int | float) and not isinstance(Ts, bool)):
        raise ParameterError(f"{ctx}: Ts must be a number > 0 [s], got {describe(Ts)}")
    if axis is None or friction is None:
        missing = "axis" if axis is None else "friction"
        raise ParameterError(f"{ctx}: {missing} is required (the stage and its friction)")
    args = check_arguments(
        ctx, axis=axis, friction=friction, sensor=sensor, disturbance=disturbance,
        integrator=integrator, initial_state=initial_state,
    )  # fmt: skip
    return simulate(
        OpenLoopCommand(command=tuple(command.tolist())),
        trajectory=Hold(),
        duration=command.size * Ts,
        Ts=Ts,
        axis=args["axis"],
        friction=args["friction"],
        sensor=args["sensor"] or Sensor(resolution=0.0),
        disturbance=args["disturbance"] or Disturbance.none(),
        integrator=args["integrator"],
        initial_state=args["initial_state"],
        position_limit=1.0,
    )
