"""``servogantry/Axis-v0``: single-axis tracking as a Gymnasium environment.

One stage of a scenario (:class:`~servogantry.envs.bank.StageBank` with one
row) stepped by the compiled loop: observation, action, reward, termination
and truncation as the bank documents them. ``reset(seed=...)`` seeds the
environment's generator, from which every reset draws the randomised
parameters and the sensor-noise seed; ``info`` says what was drawn.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np

from servogantry.envs.bank import StageBank, reward_scales
from servogantry.envs.config import EnvConfig
from servogantry.models.base import ParameterError
from servogantry.simulation.scenario import load_scenario

__all__ = ["AxisEnv", "action_bound", "observation_bounds"]


def action_bound(config: EnvConfig, u_max: float) -> float:
    """The action's bound [V]: ``u_max``, or the residual limit."""
    if config.action == "residual" and config.residual_limit is not None:
        return float(config.residual_limit)
    return float(u_max)


def observation_bounds(size: int) -> gym.spaces.Box:
    """An unbounded float64 box of ``size`` (SI values, see the bank's layout)."""
    return gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)


def load_config(scenario, kwargs) -> tuple[EnvConfig, object]:
    """The options and the scenario (a built-in name, a file, or a ``Scenario``)."""
    from servogantry.simulation.scenario import Scenario

    if isinstance(scenario, Scenario):
        return EnvConfig(scenario=scenario.name, **kwargs), scenario
    config = EnvConfig(scenario=str(scenario), **kwargs)
    return config, load_scenario(config.scenario)


class AxisEnv(gym.Env):
    """Track a scenario's reference on one axis (``servogantry/Axis-v0``).

    Parameters
    ----------
    scenario : str or Scenario
        A built-in scenario's name, a scenario file, or a ``Scenario``; single-axis.
    render_mode : None
        No rendering (the episode log and the simulator's figures serve).
    **options
        The fields of :class:`~servogantry.envs.config.EnvConfig`.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, scenario="sine", render_mode=None, **options) -> None:
        config, sc = load_config(scenario, options)
        if sc.is_gantry:
            raise ParameterError(
                f"scenario {sc.name!r} is a 2-D (gantry) scenario: use servogantry/Gantry-v0"
            )
        self.config = config
        self.bank = StageBank(config, sc, 1)
        self.scales = reward_scales(sc)
        self.bank.set_scales(self.scales)
        bound = action_bound(config, self.bank.u_max)
        self.action_space = gym.spaces.Box(-bound, bound, shape=(1,), dtype=np.float64)
        self.observation_space = observation_bounds(self.bank.observation_size())
        self.render_mode = render_mode

    def reset(self, *, seed=None, options=None):
        """Start an episode; returns ``(observation, info)``."""
        super().reset(seed=seed)
        self.bank.reset(0, self.np_random)
        return self.bank.OBS[0].copy(), self._info()

    def step(self, action):
        """Hold ``action`` [V] for ``decimation`` samples; the Gymnasium 5-tuple."""
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0],
                          self.action_space.low[0], self.action_space.high[0]))  # fmt: skip
        self.bank.step(np.array([a]))
        obs = self.bank.OBS[0].copy()
        reward = float(self.bank.REWARD[0])
        terminated = bool(self.bank.terminated()[0])
        truncated = bool(self.bank.truncated()[0])
        info = self._info()
        if terminated or truncated:
            info["episode_metrics"] = self.bank.episode_metrics(0)
        return obs, reward, terminated, truncated, info

    def _info(self) -> dict:
        b = self.bank
        return {
            "time": float(b.DONE[0] * b.Ts),
            "samples": int(b.DONE[0]),
            "status": b.status(0).name,
            "command": float(b.U_PREV[0]),
            "sensor_seed": int(b.seeds[0]),
            "randomized": dict(b.parameters[0].get("values", {})),
        }

    def episode_log(self) -> dict[str, np.ndarray]:
        """This episode's samples so far (``record=True``): ``time`` [s], the applied
        ``command`` [V], the encoder point's ``position``, ``velocity``, ``z`` [m, m/s, m],
        and the ``law_command`` [V] before the command filters (the same as ``command``
        on a stage without filters: replay it through ``simulate`` as an ``OpenLoopCommand``)."""
        b = self.bank
        if not b.config.record:
            raise ParameterError("episode_log: make the environment with record=True")
        n = int(b.DONE[0])
        log = b.LOG[0, :n]
        return {"time": np.arange(n) * b.Ts, "command": log[:, 0].copy(),
                "position": log[:, 1].copy(), "velocity": log[:, 2].copy(),
                "z": log[:, 3].copy(), "law_command": log[:, 4].copy()}  # fmt: skip

    def stage_scenario(self):
        """The scenario this episode's stage runs (randomised values applied)."""
        return self.bank.parameters[0]["scenario"]
