"""What an environment is built from: :class:`EnvConfig` (every option, checked)."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, field_validator

from servogantry.models.base import Params

__all__ = ["ACTIONS", "RESIDUAL_BASES", "EnvConfig"]

#: What the action is.
ACTIONS = ("command", "residual")
#: Built-in controllers a residual action may be added to.
RESIDUAL_BASES = ("pid", "pd", "smc", "asmc", "asmc-integral", "asmc-fixed", "pid-lugre")


class EnvConfig(Params):
    """The options of ``servogantry/Axis-v0`` and ``servogantry/Gantry-v0``.

    Parameters
    ----------
    scenario : str
        A built-in scenario's name or a scenario file (``.yaml``); its stage,
        friction, sensor, disturbance, integrator, reference, Ts and duration.
    action : str
        ``"command"``: the action is the amplifier command ``u`` [V];
        ``"residual"``: it is added to the command of ``base``.
    base : str
        The built-in controller under a residual action (with the scenario's gains).
    residual_limit : float or None
        Bound of a residual action [V], > 0; default the amplifier's ``u_max``.
    decimation : int
        Control samples per step, 1 to 100 000: the action is held for them.
    duration : float or None
        Episode length [s], > 0; default the scenario's duration.
    observe_velocity : bool
        Append the velocity estimate [m/s] the controller's estimator gives.
    observe_state : bool
        Append the plant's hidden state: position, velocity, bristle deflection
        ``z`` [m, m/s, m] (not measurable on a machine).
    activity_weight : float
        Weight ``lambda`` >= 0 of the control-activity term of the reward.
    failure_penalty : float
        Subtracted from the reward of the step that ends an episode by a
        failure (divergence, position limit, non-finite command), >= 0.
    randomize : dict
        Dotted scenario path -> distribution, as the ``random`` section of a sweep
        file (``{"axis.M": {"uniform": [0.9, 1.1]}}``); drawn at every reset
        from the environment's seeded generator. The controller's nominal model
        stays the scenario's.
    record : bool
        Keep the command and plant state of every sample of the episode
        (``env.unwrapped.episode_log()``; single environments only).
    """

    scenario: str = "sine"
    action: Literal["command", "residual"] = "command"
    base: Literal["pid", "pd", "smc", "asmc", "asmc-integral", "asmc-fixed", "pid-lugre"] = "pid"
    residual_limit: float | None = Field(None, gt=0.0)
    decimation: int = Field(1, ge=1, le=100_000)
    duration: float | None = Field(None, gt=0.0)
    observe_velocity: bool = False
    observe_state: bool = False
    activity_weight: float = Field(0.1, ge=0.0)
    failure_penalty: float = Field(10.0, ge=0.0)
    randomize: dict[str, Any] = Field(default_factory=dict)
    record: bool = False

    @field_validator("residual_limit", "duration", "activity_weight", "failure_penalty")
    @classmethod
    def _finite(cls, v: float | None) -> float | None:
        if v is not None and not math.isfinite(v):
            raise ValueError("must be finite")
        return v
