"""Pieces of :class:`~servogantry.simulation.scenario.Scenario`'s validation."""

from __future__ import annotations

from typing import Any

from servogantry.controllers.filters import pack_filters
from servogantry.models.base import ParameterError, Params, describe_value


def tagged(value: Any, key: str, registry: dict[str, type], field: str) -> Any:
    """Turn ``{key: name, ...}`` into ``registry[name](...)``."""
    if not isinstance(value, dict):
        return value
    data = dict(value)
    name = data.pop(key, None)
    if not isinstance(name, str) or name not in registry:
        shown = describe_value(name)
        raise ValueError(f"{field}.{key} = {shown}: must be one of {sorted(registry)}")
    registry[name].check_keys(data)
    return registry[name](**data)


def untag(obj: Params, key: str, name: str) -> dict:
    """``{key: name, **fields}``: the inverse of :func:`tagged`."""
    return {key: name, **obj.model_dump()}


def check_dynamics_fit(dynamics, command_filters, axis, Ts: float, is_gantry: bool) -> None:
    """The two-mass stage's masses against ``axis.M``, the filters below Nyquist,
    and neither on a gantry (its loop has rigid axes only); raises ValueError."""
    if is_gantry and (not dynamics.is_rigid or command_filters):
        raise ValueError(
            "dynamics, command_filters: the X-Y gantry runs rigid axes without command "
            "filters; remove them or use a 1-D trajectory"
        )
    try:
        dynamics.check_axis(axis)
        pack_filters(command_filters, Ts)
    except ParameterError as err:
        raise ValueError(str(err)) from None
