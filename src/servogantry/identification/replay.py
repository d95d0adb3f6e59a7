"""The replay metadata of a log (docs/validation.md), checked before any replay."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from servogantry.identification.data import DataError, ExperimentData
from servogantry.models.base import describe_value

#: Largest relative difference between the replay metadata's ``Ts`` and the log's
#: median sample period.
TS_TOLERANCE = 0.01
#: The ``loop`` values of the replay metadata.
LOOPS = ("open", "closed")


def _number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def check_replay(data: ExperimentData) -> dict:
    """The ``replay`` metadata of ``data`` (docs/validation.md), each field checked.

    An absent or null field is left to its default; a present one must be:
    ``loop`` one of :data:`LOOPS`; ``Ts`` a finite number > 0 [s] within
    :data:`TS_TOLERANCE` (relative) of the log's median sample period;
    ``start_time`` a finite number [s], at most the log's first time;
    ``initial_state`` 3 finite numbers; ``sensor``, ``controller``,
    ``trajectory``, ``nominal_axis`` and ``nominal_friction`` mappings.

    Parameters
    ----------
    data : ExperimentData
        The log.

    Returns
    -------
    dict
        The metadata (empty without any).

    Raises
    ------
    DataError
        A field out of its range, naming it, its value and what it must be.
    """
    replay = data.metadata.get("replay")
    if replay is None:
        return {}
    where = f"{data.source}: replay metadata"
    if not isinstance(replay, Mapping):
        raise DataError(
            f"{where}: {describe_value(replay)} must be a mapping of loop, Ts, start_time, ..."
        )
    loop = replay.get("loop")
    if loop is not None and loop not in LOOPS:
        raise DataError(
            f"{where}: loop = {describe_value(loop)}: must be one of {', '.join(LOOPS)}"
        )
    period = float(np.median(np.diff(data.time)))
    Ts = replay.get("Ts")
    if Ts is not None:
        if not (_number(Ts) and math.isfinite(Ts) and Ts > 0):
            raise DataError(f"{where}: Ts = {describe_value(Ts)}: must be a finite number > 0 s")
        if abs(Ts - period) > TS_TOLERANCE * period:
            raise DataError(
                f"{where}: Ts = {Ts:.6g} s disagrees with the log's median sample period "
                f"{period:.6g} s by {abs(Ts - period) / period:.3g} (relative), more than "
                f"{TS_TOLERANCE:g}: the metadata is not this log's (or its time is not in seconds)"
            )
    start = replay.get("start_time")
    if start is not None:
        if not (_number(start) and math.isfinite(start)):
            raise DataError(
                f"{where}: start_time = {describe_value(start)}: must be a finite number [s]"
            )
        if start > data.time[0] + 0.5 * period:
            raise DataError(
                f"{where}: start_time = {start:.6g} s is after the log's first sample "
                f"({data.time[0]:.6g} s): the run cannot start after its log"
            )
    state = replay.get("initial_state")
    if state is not None and not (
        isinstance(state, list | tuple)
        and len(state) == 3
        and all(_number(x) and math.isfinite(x) for x in state)
    ):
        raise DataError(
            f"{where}: initial_state = {describe_value(state)}: must be 3 finite numbers "
            "(position [m], velocity [m/s], bristle deflection [m])"
        )
    for key in ("sensor", "controller", "trajectory", "nominal_axis", "nominal_friction"):
        value = replay.get(key)
        if value is not None and not isinstance(value, Mapping):
            raise DataError(
                f"{where}: {key} = {describe_value(value)}: must be a mapping of field: value "
                "(or null)"
            )
    return dict(replay)
