"""Control samples per second of the Gymnasium environments: one compiled bank of N
stages against Gymnasium's ``SyncVectorEnv`` of N single environments, same run.

Run from anywhere (needs ``pip install ".[rl]"``)::

    python benchmarks/envs.py [--stages 1,64,256] [--decimation 1,10] [--seconds 3]
        [--scenario sine] [--action residual|command]

For each stage count N and decimation k it steps, for about ``--seconds`` wall
seconds each, after a warm-up step (the kernels compiled or loaded):

- ``bank``: ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
  the :class:`~servogantry.envs.AxisVectorEnv` (one compiled call per step);
- ``sync``: ``gymnasium.make_vec(..., vectorization_mode="sync")``, N
  :class:`~servogantry.envs.AxisEnv` stepped one after another in Python;

and prints one JSON line per (N, k): ``samples_per_s`` of both (N x k control
samples per step), their ratio ``bank_over_sync``, the cores and the load
average before the runs. Episodes are long enough (10 s of stage time) that no
reset falls in a measurement unless the stage count x steps reaches it; resets
are part of the cost when they do.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np

import servogantry.envs  # noqa: F401  (registers the environments)


def _rate(env, num: int, decimation: int, seconds: float) -> float:
    env.reset(seed=0)
    actions = np.zeros((num, 1))
    env.step(actions)  # warm-up: compiled or loaded
    steps, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        env.step(actions)
        steps += 1
    return steps * num * decimation / elapsed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--stages", default="1,64,256")
    p.add_argument("--decimation", default="1,10")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--scenario", default="sine")
    p.add_argument("--action", default="residual", choices=("residual", "command"))
    a = p.parse_args()
    load = os.getloadavg()[0]
    for num in (int(s) for s in a.stages.split(",")):
        for k in (int(s) for s in a.decimation.split(",")):
            opts = {"scenario": a.scenario, "action": a.action, "decimation": k}
            bank = gym.make_vec("servogantry/Axis-v0", num_envs=num,
                                vectorization_mode="vector_entry_point", **opts)  # fmt: skip
            sync = gym.make_vec("servogantry/Axis-v0", num_envs=num, vectorization_mode="sync",
                                **opts)  # fmt: skip
            rb = _rate(bank, num, k, a.seconds)
            rs = _rate(sync, num, k, a.seconds)
            print(json.dumps({
                "stages": num, "decimation": k, "action": a.action, "scenario": a.scenario,
                "bank_samples_per_s": round(rb), "sync_samples_per_s": round(rs),
                "bank_over_sync": round(rb / rs, 2), "cores": os.cpu_count(),
                "load_before": round(load, 2),
            }), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
