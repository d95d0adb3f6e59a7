"""``servogantry/Gantry-v0``: the X-Y gantry's contouring as a Gymnasium environment.

The two axes of a 2-D scenario (uncoupled, each integrated on its own as
:func:`~servogantry.simulation.simulate_gantry` does without coupling) are
two rows of one :class:`~servogantry.envs.bank.StageBank`-like pair stepped
together: the action is the two commands (or residuals) [V], the observation
the X axis' then the Y axis' (the single-axis layout each). The reward replaces
the tracking error by the contour error (the distance from the actual point to
the path, ``path.contour_error``) over the step, with the same scales (the
PID's RMS contour error on the nominal scenario, twice its summed TV of u):

    r = -sum_k c_k^2 / (N c_s^2) - lambda (TV_x + TV_y) / (N Ts TV_s)
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np

from servogantry.controllers import PID
from servogantry.envs.axis import action_bound, load_config, observation_bounds
from servogantry.envs.bank import RewardScales, StageBank
from servogantry.models.base import ParameterError
from servogantry.simulation.gantry import simulate_gantry
from servogantry.simulation.scenario import Scenario
from servogantry.tuning.tuner import nominal_scenario

__all__ = ["GantryEnv", "contour_scales"]


def contour_scales(scenario: Scenario) -> RewardScales:
    """The PID pair's RMS contour error and twice its summed TV of u, nominal stage."""
    g = simulate_gantry((PID(), PID()), **nominal_scenario(scenario).gantry_kwargs())
    c = g.contour_error
    tv = sum(np.abs(np.diff(g.axis(a)["command"])).sum() for a in ("x", "y"))
    duration = g.time[-1] - g.time[0]
    return RewardScales(float(np.sqrt(np.mean(c**2))), 2.0 * float(tv) / duration)


#: Scenario fields of the Y axis and the single-axis field each stands for.
Y_FIELDS = {"axis_y": "axis", "friction_y": "friction", "sensor_y": "sensor",
            "disturbance_y": "disturbance", "nominal_axis_y": "nominal_axis",
            "nominal_friction_y": "nominal_friction"}  # fmt: skip


def axis_scenario(sc: Scenario, which: str) -> Scenario:
    """Axis ``"x"`` or ``"y"`` of a gantry scenario as a single-axis one (its reference
    comes from the path: the trajectory here is a placeholder)."""
    from servogantry.simulation.trajectories import Hold

    fields = {f: getattr(sc, f) for f in Scenario.model_fields if f not in Y_FIELDS}
    fields.update(trajectory=Hold(), coupling=None)
    if which == "y":
        fields.update({single: getattr(sc, name) for name, single in Y_FIELDS.items()})
    return Scenario(**{k: v for k, v in fields.items() if v is not None})


def _axis_randomize(randomize: dict, which: str) -> dict:
    """The randomised paths of one axis, named as a single axis' (``axis_y.M`` -> ``axis.M``)."""
    out = {}
    for path, spec in randomize.items():
        root, _, rest = path.partition(".")
        if which == "y" and root in Y_FIELDS:
            out[f"{Y_FIELDS[root]}.{rest}"] = spec
        elif which == "x" and root not in Y_FIELDS:
            out[path] = spec
    return out


class GantryEnv(gym.Env):
    """Contour a 2-D scenario's path on the X-Y gantry (``servogantry/Gantry-v0``).

    Parameters
    ----------
    scenario : str or Scenario
        A 2-D (gantry) scenario: built-in ``circle``, a file, or a ``Scenario``;
        without cross-coupling.
    render_mode : None
        No rendering.
    **options
        The fields of :class:`~servogantry.envs.config.EnvConfig`; ``randomize``
        paths of the Y axis start with ``axis_y``, ``friction_y``, ...
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, scenario="circle", render_mode=None, **options) -> None:
        config, sc = load_config(scenario, options)
        if not sc.is_gantry:
            raise ParameterError(f"scenario {sc.name!r} has one axis: use servogantry/Axis-v0")
        if not sc.dynamics.is_rigid or sc.command_filters:
            raise ParameterError(
                f"scenario {sc.name!r}: the gantry's axes are rigid, without command filters "
                "(as simulate_gantry runs them)"
            )
        if sc.coupling.active:
            raise ParameterError(
                f"scenario {sc.name!r}: a cross-coupled gantry is not supported by the "
                "environment (its axes are integrated together); set coupling to 0"
            )
        self.config = config
        self.scenario = sc
        self.path = sc.trajectory
        n = max(1, round((config.duration or sc.duration) / sc.Ts))
        ref = self.path.sample(np.arange(n) * sc.Ts)  # (n, 2, 3)
        self.banks = tuple(
            StageBank(config, axis_scenario(sc, a), 1, reference=np.ascontiguousarray(ref[:, j]),
                      randomize=_axis_randomize(config.randomize, a))
            for j, a in enumerate(("x", "y"))
        )  # fmt: skip
        self.scales = contour_scales(sc)
        bounds = [action_bound(config, b.u_max) for b in self.banks]
        self.action_space = gym.spaces.Box(-np.array(bounds), np.array(bounds), dtype=np.float64)
        size = self.banks[0].observation_size()
        self.observation_space = observation_bounds(2 * size)
        self.render_mode = render_mode

    def _observation(self) -> np.ndarray:
        return np.concatenate([b.OBS[0] for b in self.banks])

    def reset(self, *, seed=None, options=None):
        """Start an episode; returns ``(observation, info)``."""
        super().reset(seed=seed)
        for b in self.banks:
            b.reset(0, self.np_random)
        return self._observation(), self._info()

    def step(self, action):
        """Hold the two commands (or residuals) [V]; the Gymnasium 5-tuple."""
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), self.action_space.low,
                    self.action_space.high)  # fmt: skip
        k0 = int(self.banks[0].DONE[0])
        for b, u in zip(self.banks, a, strict=True):
            b.step(np.array([u]))
        bx, by = self.banks
        k1 = int(min(bx.DONE[0], by.DONE[0]))
        points = np.column_stack([bx.LOG[0, k0:k1, 1], by.LOG[0, k0:k1, 1]])
        c2 = float(np.sum(self.path.contour_error(points) ** 2)) if k1 > k0 else 0.0
        n, Ts = bx.n, bx.Ts
        tv = float(bx.SUMS[0, 1] + by.SUMS[0, 1])
        reward = -c2 / (n * self.scales.error**2)
        reward -= self.config.activity_weight * tv / (n * Ts * self.scales.activity)
        terminated = bool(bx.terminated()[0] or by.terminated()[0])
        truncated = bool(bx.truncated()[0] and by.truncated()[0]) and not terminated
        if terminated:
            reward -= self.config.failure_penalty
            for b in self.banks:  # one axis failed: the other stops there too
                if b.STATUS[0] == 0:
                    b.STATUS[0] = -1
        info = self._info()
        if terminated or truncated:
            info["episode_metrics"] = {
                a: b.episode_metrics(0) for a, b in zip("xy", self.banks, strict=True)
            }
        return self._observation(), reward, terminated, truncated, info

    def _info(self) -> dict:
        bx, by = self.banks
        return {
            "time": float(bx.DONE[0] * bx.Ts),
            "status": [b.status(0).name if b.STATUS[0] >= 0 else "STOPPED" for b in self.banks],
            "command": [float(bx.U_PREV[0]), float(by.U_PREV[0])],
            "sensor_seed": [int(bx.seeds[0]), int(by.seeds[0])],
        }
