"""What a replay takes from a log (docs/validation.md): its replay metadata, checked
before any replay, and the inputs of a closed-loop record's own loop (its
``reference`` column as the set-point, its ``injection`` and ``disturbance``
columns as the volts added after the controller), with the integration and the
command error of such a replay."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import ClassVar

import numpy as np
from pydantic import Field, field_validator

from servogantry.identification.data import DataError, ExperimentData
from servogantry.models.base import describe_value
from servogantry.models.parameters import Axis
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.trajectories import Trajectory
from servogantry.simulation.trajectories.base import check_sample_times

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


#: Longest RK4 sub-step of a closed-loop replay on a static friction model [s]: its
#: ``sign(v)`` is discontinuous at rest, and one Dormand-Prince step per sample of a
#: 1 kHz record resolves sticking poorly (docs/validation.md).
STATIC_SUBSTEP = 5e-5


class RecordReference(Trajectory):
    """A record's ``reference`` column as the set-point of a closed-loop replay.

    ``yd`` is the column at each sample (``t = 0`` at the record's first
    row), held beyond its ends; ``yd'`` and ``yd''`` are its second-order
    central differences (:func:`numpy.gradient`), the feed-forward a drive's
    set-point generator gives.

    Parameters
    ----------
    position : tuple of float
        The set-point at each sample [m]; at least 2, finite.
    Ts : float
        The record's sample period [s]; > 0.
    """

    kind: ClassVar[str] = "record"
    position: tuple[float, ...]
    Ts: float = Field(gt=0, description="sample period [s]")

    @field_validator("position")
    @classmethod
    def _enough(cls, v):
        if len(v) < 2:
            raise ValueError(f"{len(v)} samples: at least 2 are needed")
        return v

    def sample(self, t) -> np.ndarray:
        """``[yd, yd', yd'']`` [m, m/s, m/s^2] at ``t`` [s] (the nearest sample)."""
        t = check_sample_times(t, "RecordReference.sample")
        yd = np.asarray(self.position, dtype=np.float64)
        v = np.gradient(yd, self.Ts)
        table = np.column_stack([yd, v, np.gradient(v, self.Ts)])
        k = np.clip(np.rint(t / self.Ts), 0, yd.size - 1).astype(np.int64)
        return table[k]


def record_excitation(
    data: ExperimentData, axis: Axis, offset: int
) -> tuple[np.ndarray | None, dict]:
    """Volts added after the law, before the clip: the record's injection [V] and its
    disturbance [N] over ``K_F K_u`` (a force at the plant), ``offset`` zeros first."""
    used = {}
    total = np.zeros(len(data))
    if data.injection is not None:
        total += data.injection
        used["injection"] = "column"
    if data.disturbance is not None:
        total += data.disturbance / (axis.K_F * axis.K_u)
        used["disturbance"] = "column"
    if not used:
        return None, used
    return np.concatenate([np.zeros(offset), total]), used


def replay_integrator(friction, Ts: float) -> Integrator | None:
    """The plant integration of a closed-loop replay at sample period ``Ts`` [s]: the
    simulator's default (None) on a dynamic friction model, RK4 with sub-steps of at
    most :data:`STATIC_SUBSTEP` on a static one (discontinuous at rest)."""
    if friction.is_dynamic:
        return None
    return Integrator(method="rk4", substeps=max(1, math.ceil(Ts / STATIC_SUBSTEP - 1e-9)))
