"""On-demand benchmark of lockstep hardware-in-the-loop: samples per second.

Run from anywhere::

    python benchmarks/lockstep.py [--controller pid] [--duration 2] [--repeats 3]
                                  [--backend c|python]

Builds the runner (``servogantry codegen --runner`` at the design rate
``1 / Ts``) and the C virtual stage (RK4 step ``Ts``) of ``sine`` with RK4,
runs them in lockstep on loopback (``--lockstep`` on both sides) and measures
the samples per wall-clock second of the loop (the runner's
``rate_achieved``: from the first position packet to the last command, the
UDP round trips, the stage's RK4 and the controller included). The baseline,
measured in the same invocation, is ``servogantry.simulate`` of the same
scenario, controller and duration (compiled kernels, warm: the best of the
repeats). Each lockstep run is checked against that simulation (max |dy|
[m], max |du| [V]: 0 when the two agree bit for bit).

Prints one JSON object: ``lockstep_samples_per_s`` (best of the repeats),
``simulate_samples_per_s`` (best), ``ratio`` (lockstep / simulate),
``samples``, ``max_abs_position_difference``, ``max_abs_command_difference``,
``backend``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import servogantry as sg
from servogantry.cli.lockstep import build_lockstep, run_lockstep, simulate_reference
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="pid")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds of samples")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--backend", choices=("c", "python"), default="c")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sc = load_scenario("sine").replace(name="sine-lockstep", duration=args.duration,
                                           integrator=Integrator(method="rk4"))  # fmt: skip
        scenario = folder / "sine.yaml"
        scenario.write_text(sc.to_yaml() + "supervisor:\n  rate_max: 1.0e9\n")
        build = build_lockstep(args.controller, scenario, folder / "build", args.duration)
        ref = simulate_reference(build)  # also compiles the simulator's kernels
        ctrl = sc.controller(args.controller)
        sim_best, loop_best, dy, du = 0.0, 0.0, 0.0, 0.0
        for i in range(args.repeats):
            start = time.perf_counter()
            sg.simulate(ctrl, **sc.simulate_kwargs())
            sim_best = max(sim_best, len(ref) / (time.perf_counter() - start))
            run = run_lockstep(build, folder / f"run{i}.bin", backend=args.backend)
            loop_best = max(loop_best, run.samples_per_second)
            dy = max(dy, float(np.max(np.abs(run.log["position"] - ref["measured_position"]))))
            du = max(du, float(np.max(np.abs(run.log["command"] - ref["command"]))))
    print(json.dumps({
        "backend": args.backend, "controller": args.controller, "samples": len(ref),
        "lockstep_samples_per_s": round(loop_best), "simulate_samples_per_s": round(sim_best),
        "ratio": loop_best / sim_best, "max_abs_position_difference": dy,
        "max_abs_command_difference": du,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
