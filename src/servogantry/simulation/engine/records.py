"""The parameter record of a run, and the run rebuilt from it."""

from __future__ import annotations

from servogantry.models.base import ParameterError
from servogantry.models.friction import FRICTION_MODELS, FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine.integrator import Integrator


def friction_record(friction: FrictionModel) -> dict:
    """``{"model": name, **fields}`` with the name of ``FRICTION_MODELS``."""
    name = next(k for k, cls in FRICTION_MODELS.items() if type(friction) is cls)
    return {"model": name, **friction.model_dump(mode="json")}


def rebuild_simulation(params: dict) -> dict:
    """Keyword arguments of :func:`simulate` from a stored ``result.params``.

    Parameters
    ----------
    params : dict
        ``SimulationResult.params`` (also as read back from Parquet or CSV).

    Returns
    -------
    dict
        ``simulate(**rebuild_simulation(result.params))`` repeats the run exactly.
    """
    from servogantry.controllers import CONTROLLERS, OpenLoopCommand
    from servogantry.simulation.trajectories import TRAJECTORIES

    def tagged(record: dict, key: str, registry: dict):
        fields = {k: v for k, v in record.items() if k != key}
        return registry[record[key]](**fields)

    controller = params["controller"]
    if controller["name"] == "open_loop_force":
        raise ParameterError(
            "rebuild_simulation: an open-loop force run does not store its force table; "
            "pass open_loop_force=(t, F) again (the applied force is the 'command' signal "
            "times K_F K_u)"
        )
    registry = {**CONTROLLERS, OpenLoopCommand.name: OpenLoopCommand}
    return {
        "controller": tagged(controller, "name", registry),
        "trajectory": tagged(params["trajectory"], "kind", TRAJECTORIES),
        "duration": params["duration"],
        "Ts": params["Ts"],
        "axis": Axis(**params["axis"]),
        "friction": tagged(params["friction"], "model", FRICTION_MODELS),
        "sensor": Sensor(**params["sensor"]),
        "disturbance": Disturbance(**params["disturbance"]),
        "integrator": Integrator(**params["integrator"]),
        "nominal_axis": Axis(**params["nominal_axis"]),
        "nominal_friction": tagged(params["nominal_friction"], "model", FRICTION_MODELS),
        "initial_state": tuple(params["initial_state"]),
        "position_limit": params["position_limit"],
        "command_limit": params.get("command_limit"),
        "metadata": params.get("metadata", {}),
    }
