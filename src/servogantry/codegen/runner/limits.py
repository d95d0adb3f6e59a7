"""The supervisor's limits against what the controller does in simulation.

:func:`check_supervisor_limits` simulates the controller on its scenario at
the loop rate (the compiled simulator; a gantry scenario's both axes) and
compares each limit of the supervisor (the fields of
``servogantry.realtime.supervisor.SupervisorConfig``) with the simulated
peak of what it limits:

- ``following_error_max`` [m]: the largest ``|error|``;
- ``rate_max`` [V/s]: the command's largest ``|u_k - u_(k-1)| / T``;
- ``u_max`` [V] (the clamp): the largest ``|u|`` (the simulator clips at the
  stage's ``u_max``);
- ``max_speed`` [m/s]: the measured position's largest ``|y_k - y_(k-1)| / T``;
- ``position_min``, ``position_max`` [m]: the measured position's extremes.

It derives defaults with a margin of :data:`MARGIN` times the simulated peak
(the position limits: :data:`MARGIN` times the largest excursion on each side
of zero), never below the configuration's own defaults (the floor: 0.5 mm,
2000 V/s, 0.5 m/s, +-20 mm), and returns a warning with both numbers for
every limit in effect that the simulated run would exceed (a trip or a
clipped command). ``u_max`` keeps its value (the amplifier's), and the
watchdog and amplifier settings are not compared. The hold budget
(``servogantry.realtime.hold_budget.tolerated_hold``) is passed in by the
caller, so that ``runner.json`` can carry ``max_late`` beside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from servogantry.models.base import ParameterError

__all__ = ["MARGIN", "LimitCheck", "check_supervisor_limits"]

#: Derived limit / simulated peak.
MARGIN = 2.0
#: Each compared limit: (what it bounds, unit, the trip or effect beyond it).
_LIMITS = {
    "following_error_max": ("|error|", "m", "trips FOLLOWING_ERROR"),
    "rate_max": ("command rate", "V/s", "clips the command's rate"),
    "u_max": ("|command|", "V", "clips the command"),
    "max_speed": ("measured speed", "m/s", "trips ENCODER_JUMP"),
    "position_max": ("position", "m", "trips SOFT_LIMIT"),
    "position_min": ("position", "m", "trips SOFT_LIMIT"),
}


@dataclass(frozen=True)
class LimitCheck:
    """:func:`check_supervisor_limits`'s answer.

    Parameters
    ----------
    rate : float
        The loop rate simulated [Hz].
    peaks : dict
        Per axis (``"x"``, ``"y"``), the simulated peak of each limited quantity (SI).
    derived : dict
        The derived default of each limit (SI): ``MARGIN`` x peak, at least the floor.
    limits : dict
        The limits in effect (SI; ``u_max`` None: the stage's).
    given : tuple of str
        The limits set explicitly.
    warnings : list of str
        One per limit the simulated run exceeds, with both numbers.
    hold : dict or None
        The hold budget's record (``max_late`` [s] among it), when given.
    """

    rate: float
    peaks: dict
    derived: dict
    limits: dict
    given: tuple[str, ...]
    warnings: list[str] = field(default_factory=list)
    hold: dict | None = None

    @property
    def max_late(self) -> float | None:
        """The hold budget [s] (None without one)."""
        return None if self.hold is None else self.hold["max_late"]

    def record(self) -> dict:
        """Plain mapping for ``runner.json``."""
        return {"rate": self.rate, "margin": MARGIN, "peaks": self.peaks,
                "derived": self.derived, "limits": self.limits, "given": list(self.given),
                "warnings": list(self.warnings), "max_late": self.max_late,
                "hold_budget": self.hold}  # fmt: skip


def _peaks(result, T: float) -> dict:
    """The simulated peaks of one axis' run."""
    error = np.asarray(result["error"], dtype=np.float64)
    u = np.asarray(result["command"], dtype=np.float64)
    y = np.asarray(result["measured_position"], dtype=np.float64)
    if not (np.isfinite(error).all() and np.isfinite(u).all() and np.isfinite(y).all()):
        raise ParameterError("check_supervisor_limits: the simulated run diverged (non-finite)")
    diff = lambda x: float(np.abs(np.diff(x)).max()) / T if x.size > 1 else 0.0  # noqa: E731
    return {"following_error_max": float(np.abs(error).max()), "rate_max": diff(u),
            "u_max": float(np.abs(u).max()), "max_speed": diff(y),
            "position_max": float(y.max()), "position_min": float(y.min())}  # fmt: skip


def _simulate(scenario, controller, T: float) -> dict:
    if scenario.is_gantry:
        from servogantry.simulation.gantry import simulate_gantry

        pair = (scenario.controller(controller), scenario.controller(controller))
        result = simulate_gantry(pair, **{**scenario.gantry_kwargs(), "Ts": T})
        return {axis: _peaks(result.axis(axis), T) for axis in ("x", "y")}
    from servogantry.simulation import simulate

    result = simulate(scenario.controller(controller), **{**scenario.simulate_kwargs(), "Ts": T})
    return {"x": _peaks(result, T)}


def _fields(limits) -> tuple[dict, dict, tuple[str, ...]]:
    """(values, floors, given) of a ``SupervisorConfig`` (or a mapping with the same keys)."""
    if isinstance(limits, dict):
        return dict(limits), {}, tuple(limits)
    try:
        values = limits.model_dump()
        floors = {k: f.default for k, f in type(limits).model_fields.items()}
    except AttributeError:
        raise ParameterError(
            f"check_supervisor_limits: limits must be a SupervisorConfig, got {limits!r}"
        ) from None
    return values, floors, tuple(sorted(limits.model_fields_set))


def check_supervisor_limits(scenario, controller: str, rate: float, limits, *,
                            hold=None, peaks: dict | None = None) -> LimitCheck:  # fmt: skip
    """Compare the supervisor's ``limits`` with ``controller``'s simulation on ``scenario``
    at ``rate`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its stage, reference and gains; a gantry: both axes).
    controller : str
        A built-in controller name (the scenario's gains).
    rate : float
        The loop rate [Hz], in (0, 1e5]; the controller is re-discretised for it.
    limits : SupervisorConfig or dict
        The supervisor's configuration (its explicitly set fields count as given).
    hold : HoldBudget, optional
        The controller's tolerated hold (``realtime.hold_budget.tolerated_hold``), recorded.
    peaks : dict, optional
        The simulated peaks of an earlier check at the same rate (``LimitCheck.peaks``):
        other limits compared without simulating again.
    """
    if not (isinstance(rate, int | float) and math.isfinite(rate) and 0 < rate <= 1e5):
        raise ParameterError(f"check_supervisor_limits: rate = {rate!r}: must be in (0, 1e5] Hz")
    values, floors, given = _fields(limits)
    T = 1.0 / float(rate)
    if peaks is None:
        peaks = _simulate(scenario, controller, T)
    top = {k: max(p[k] for p in peaks.values()) for k in _LIMITS}
    top["position_min"] = min(p["position_min"] for p in peaks.values())
    derived = {}
    for name in ("following_error_max", "rate_max", "max_speed"):
        derived[name] = max(MARGIN * top[name], floors.get(name, 0.0))
    derived["position_max"] = max(MARGIN * max(top["position_max"], 0.0),
                                  floors.get("position_max", 0.0))  # fmt: skip
    derived["position_min"] = min(MARGIN * min(top["position_min"], 0.0),
                                  floors.get("position_min", 0.0))  # fmt: skip
    derived["u_max"] = values.get("u_max")
    warnings = []
    where = f"{controller} on {scenario.name!r} at {rate:g} Hz"
    for name, (what, unit, effect) in _LIMITS.items():
        limit = values.get(name)
        if limit is None:
            continue
        for axis, p in peaks.items():
            beyond = p[name] < limit if name == "position_min" else p[name] > limit
            if beyond:
                side = "below" if name == "position_min" else "above"
                kind = "given" if name in given else "default"
                on = f" (axis {axis})" if scenario.is_gantry else ""
                tail = ("" if derived[name] is None
                        else f" (derived default {derived[name]:.4g} {unit})")  # fmt: skip
                warnings.append(
                    f"supervisor.{name} = {limit:.4g} {unit} ({kind}) {effect}: the simulated "
                    f"{what} of {where}{on} reaches {p[name]:.4g} {unit}, {side} it{tail}"
                )
    record = None if hold is None else (hold if isinstance(hold, dict) else hold.record())
    return LimitCheck(rate=float(rate), peaks=peaks, derived=derived,
                      limits={k: values.get(k) for k in _LIMITS}, given=given,
                      warnings=warnings, hold=record)  # fmt: skip
