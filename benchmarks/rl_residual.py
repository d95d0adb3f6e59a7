"""A residual policy learned on top of the PID, against the PID, the ASMC and
``asmc-integral`` on ``sine`` (not run in CI: it trains for minutes).

Run from anywhere (needs ``pip install ".[rl]" stable-baselines3``)::

    python benchmarks/rl_residual.py [--steps 30000] [--seed 0] [--out rl-residual]

Trains Stable-Baselines3's SAC on ``servogantry/Axis-v0`` (scenario ``sine``,
action ``residual`` on the scenario's PID, bounded to +-0.5 V, decimation 10:
the policy acts at 1 kHz on the 10 kHz loop, 2-s training episodes), with the
observation rescaled for the network (:class:`Features`: tracking error in um,
reference velocity and acceleration, last command, velocity-estimate error) and
the action rescaled to [-1, 1]. Then it runs the whole 10-s scenario once each:
the PID alone, the PID with the learned residual, and the ASMC and
``asmc-integral`` with the stored equal-activity gains (protocol 2), and writes

- ``results.json``: RMS error [m], RMS and TV of u [V, V/s] of each, the
  activity budget of protocol 2 (RMS u, TV u of the PID x 1.1 and x 2), whether
  each is within it, the training settings and the wall time;
- ``training.png``: the training curve (episode return against steps);

and prints the table. The numbers are what the run gives, whichever wins.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import servogantry as sg
import servogantry.envs
from servogantry.comparison.run import protocol_controller
from servogantry.simulation.scenario import load_scenario
from servogantry.simulation.style import new_figure, save_png, styled
from servogantry.tuning import activity_budget

#: Residual bound [V] and control decimation of the policy.
RESIDUAL_LIMIT = 0.5
DECIMATION = 10


class Features(gym.ObservationWrapper):
    """The environment's SI observation as network inputs of order one."""

    def __init__(self, env):
        super().__init__(env)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(5,), dtype=np.float32)

    def observation(self, obs):
        y, r, dr, ddr, u, v = obs[:6]
        return np.array([(y - r) / 1e-6, dr / 3e-3, ddr / 1e-2, u, (v - dr) / 1e-4],
                        dtype=np.float32)  # fmt: skip


def make_env(duration: float):
    env = gym.make("servogantry/Axis-v0", scenario="sine", action="residual", base="pid",
                   residual_limit=RESIDUAL_LIMIT, decimation=DECIMATION, duration=duration,
                   observe_velocity=True, record=True)  # fmt: skip
    return gym.wrappers.RescaleAction(Features(env), -1.0, 1.0)


def run_policy(model, duration: float) -> dict:
    env = make_env(duration)
    obs, _ = env.reset(seed=123)
    while True:
        action = model.predict(obs, deterministic=True)[0] if model is not None else np.zeros(1)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    m = info["episode_metrics"]
    return {"rms_error": m["rms_error"], "rms_u": m["rms_u"],
            "tv_u": m["u_total_variation_per_s"], "status": info["status"]}  # fmt: skip


def run_controller(scenario, name: str) -> dict:
    ctrl = protocol_controller(scenario, name, "activity")
    m = sg.tracking_metrics(sg.simulate(ctrl, **scenario.simulate_kwargs()))
    return {"rms_error": m["rms_error"], "rms_u": m["rms_u"],
            "tv_u": m["u_total_variation_per_s"], "status": "OK"}  # fmt: skip


@styled
def _curve(steps, returns, seed):
    fig = new_figure(6.4, 3.6)
    ax = fig.add_subplot()
    ax.plot(steps, returns, marker="o", lw=1)
    ax.set_xlabel("training steps [-] (actions at 1 kHz)")
    ax.set_ylabel("episode return [-]")
    ax.set_title(f"SAC residual on the PID, scenario sine, seed {seed}: "
                 "-(RMS e / e_PID)^2 - 0.1 TV u / TV_budget", fontsize=8)  # fmt: skip
    fig.tight_layout()
    return fig


def main() -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.monitor import Monitor

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=30000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("rl-residual"))
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario("sine")
    train = Monitor(make_env(duration=2.0))
    model = SAC("MlpPolicy", train, seed=a.seed, verbose=0, learning_starts=2000,
                gamma=0.99, train_freq=1, batch_size=256)  # fmt: skip
    start = time.perf_counter()
    model.learn(total_timesteps=a.steps)
    wall = time.perf_counter() - start
    rows = {
        "pid": run_policy(None, scenario.duration),
        "pid+residual (SAC)": run_policy(model, scenario.duration),
        "asmc (protocol 2)": run_controller(scenario, "asmc"),
        "asmc-integral (protocol 2)": run_controller(scenario, "asmc-integral"),
    }
    budget = activity_budget(scenario)
    for r in rows.values():
        r["within_budget"] = bool(r["rms_u"] <= budget.rms_u and r["tv_u"] <= budget.tv_u)
    returns = np.asarray(train.get_episode_rewards())
    lengths = np.cumsum(train.get_episode_lengths())
    save_png(_curve(lengths, returns, a.seed), a.out / "training.png")
    doc = {
        "results": rows,
        "budget": {"rms_u": budget.rms_u, "tv_u": budget.tv_u},
        "training": {"algorithm": "SAC", "steps": a.steps, "seed": a.seed, "wall_s": wall,
                     "episodes": int(returns.size), "residual_limit_V": RESIDUAL_LIMIT,
                     "decimation": DECIMATION},
        "returns": returns.tolist(),
    }  # fmt: skip
    (a.out / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"{'controller':28s} {'RMS e [um]':>10s} {'RMS u [V]':>9s} {'TV u [V/s]':>10s} budget")
    for name, r in rows.items():
        e = r["rms_error"] * 1e6 if math.isfinite(r["rms_error"]) else math.nan
        print(f"{name:28s} {e:10.4f} {r['rms_u']:9.4f} {r['tv_u']:10.1f} "
              f"{'within' if r['within_budget'] else 'OVER'}")  # fmt: skip
    print(
        f"budget: RMS u <= {budget.rms_u:.4f} V, TV u <= {budget.tv_u:.1f} V/s; "
        f"trained {a.steps} steps in {wall:.0f} s"
    )


if __name__ == "__main__":
    main()
