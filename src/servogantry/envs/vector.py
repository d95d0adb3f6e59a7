"""N single-axis stages in one compiled call: ``servogantry/Axis-v0``'s vector entry point.

``gymnasium.make_vec("servogantry/Axis-v0", num_envs=N,
vectorization_mode="vector_entry_point", scenario=...)`` builds an
:class:`AxisVectorEnv`: one :class:`~servogantry.envs.bank.StageBank` of N rows,
stepped by one parallel compiled call (:func:`~servogantry.envs.kernel.step_stages`)
instead of N Python environments. Each stage behaves as one
:class:`~servogantry.envs.axis.AxisEnv` (same observation, action, reward).
Autoreset is ``next-step`` (Gymnasium's default): the step after a stage's
episode ends resets it, ignores its action and returns its first observation
with reward 0. ``reset(seed=s)`` seeds stage ``i``'s generator with
``(s, i)``; the info holds arrays (``time``, ``status`` codes, ``sensor_seed``)
and, at an episode's end, ``final_metrics`` (one dict per stage, else None).
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from servogantry.envs.axis import action_bound, load_config, observation_bounds
from servogantry.envs.bank import StageBank, reward_scales
from servogantry.models.base import ParameterError

__all__ = ["AxisVectorEnv"]


class AxisVectorEnv(gym.vector.VectorEnv):
    """N stages of one scenario (module docstring).

    Parameters
    ----------
    num_envs : int
        Number of stages, 1 to 4096.
    scenario : str or Scenario
        As :class:`~servogantry.envs.axis.AxisEnv`.
    render_mode : None
        No rendering.
    **options
        The fields of :class:`~servogantry.envs.config.EnvConfig` (``record`` excepted).
    """

    metadata: ClassVar[dict] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, scenario="sine", render_mode=None, **options) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= 4096:
            raise ParameterError(f"num_envs = {num_envs!r}: must be an integer from 1 to 4096")
        config, sc = load_config(scenario, options)
        if config.record:
            raise ParameterError("record: keeps a single environment's samples; not vectorised")
        if sc.is_gantry:
            raise ParameterError(f"scenario {sc.name!r} is a 2-D (gantry) scenario")
        self.config = config
        self.num_envs = num_envs
        self.bank = StageBank(config, sc, num_envs)
        self.scales = reward_scales(sc)
        self.bank.set_scales(self.scales)
        bound = action_bound(config, self.bank.u_max)
        self.single_action_space = gym.spaces.Box(-bound, bound, shape=(1,), dtype=np.float64)
        self._low, self._high = -bound, bound
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.single_observation_space = observation_bounds(self.bank.observation_size())
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.render_mode = render_mode
        self._rngs = [np.random.default_rng() for _ in range(num_envs)]  # unseeded: fresh entropy
        self._ended = np.zeros(num_envs, dtype=np.bool_)

    def reset(self, *, seed=None, options=None):
        """Reset every stage; ``seed`` (int) seeds stage ``i`` with ``(seed, i)``."""
        if seed is not None:
            self._rngs = [np.random.default_rng((int(seed), i)) for i in range(self.num_envs)]
        for i in range(self.num_envs):
            self.bank.reset(i, self._rngs[i])
        self._ended[:] = False
        return self.bank.OBS.copy(), self._info(None)

    def step(self, actions):
        """Step every stage once (``decimation`` samples); the batched 5-tuple."""
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs), self._low,
                    self._high)  # fmt: skip
        restart = self._ended
        for i in np.flatnonzero(restart):  # next-step autoreset: a new episode, action ignored
            self.bank.reset(int(i), self._rngs[i])
        b = self.bank
        b.step(a, skip=restart)
        b.REWARD[restart] = 0.0
        terminated, truncated = b.terminated(), b.truncated()
        terminated[restart] = False
        truncated[restart] = False
        self._ended = terminated | truncated
        return b.OBS.copy(), b.REWARD.copy(), terminated, truncated, self._info(self._ended)

    def _info(self, ended) -> dict:
        b = self.bank
        info = {
            "time": b.DONE * b.Ts,
            "status": b.STATUS.copy(),
            "sensor_seed": b.seeds.copy(),
        }
        if ended is not None and ended.any():
            info["final_metrics"] = np.array(
                [b.episode_metrics(i) if ended[i] else None for i in range(self.num_envs)],
                dtype=object,
            )
            info["_final_metrics"] = ended.copy()
        return info
