"""On-demand benchmark of lockstep hardware-in-the-loop: samples per second.

Run from anywhere::

    python benchmarks/lockstep.py [--controller pid] [--duration 2] [--repeats 3]
                                  [--backend c|python] [--scenario sine|circle]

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

``--scenario circle`` does the same for the gantry: one runner and one C stage
for both axes (protocol version 3), against ``servogantry.simulate_gantry``
(both axes in one compiled loop), the differences over both axes (the C
stage only: the Python stage simulates one axis).

Prints one JSON object: ``lockstep_samples_per_s`` (best of the repeats),
``simulate_samples_per_s`` (best), ``ratio`` (lockstep / simulate),
``samples``, ``max_abs_position_difference``, ``max_abs_command_difference``,
``backend``, ``scenario``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import servogantry as sg
from servogantry.cli.lockstep import (
    build_lockstep,
    run_lockstep,
    simulate_gantry_reference,
    simulate_reference,
)
from servogantry.simulation.engine import Integrator
from servogantry.simulation.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="pid")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds of samples")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--backend", choices=("c", "python"), default="c")
    parser.add_argument("--scenario", choices=("sine", "circle"), default="sine")
    args = parser.parse_args()
    if args.scenario == "circle" and args.backend != "c":
        parser.error("--scenario circle: the gantry's stage is the C one (--backend c)")
    gantry = args.scenario == "circle"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sc = load_scenario(args.scenario).replace(name=f"{args.scenario}-lockstep",
                                                  duration=args.duration,
                                                  integrator=Integrator(method="rk4"))  # fmt: skip
        scenario = folder / f"{args.scenario}.yaml"
        scenario.write_text(sc.to_yaml() + "supervisor:\n  rate_max: 1.0e9\n")
        build = build_lockstep(args.controller, scenario, folder / "build", args.duration)
        # the reference also compiles the simulator's kernels
        ref = simulate_gantry_reference(build) if gantry else simulate_reference(build)
        samples = len(ref.time) if gantry else len(ref)
        ctrl = sc.controller(args.controller)
        sim_best, loop_best, dy, du = 0.0, 0.0, 0.0, 0.0
        for i in range(args.repeats):
            start = time.perf_counter()
            if gantry:
                sg.simulate_gantry((ctrl, sc.controller(args.controller)), **sc.gantry_kwargs())
            else:
                sg.simulate(ctrl, **sc.simulate_kwargs())
            sim_best = max(sim_best, samples / (time.perf_counter() - start))
            run = run_lockstep(build, folder / f"run{i}.bin", backend=args.backend)
            loop_best = max(loop_best, run.samples_per_second)
            pairs = [(f"_{a}", ref.axis(a)) for a in "xy"] if gantry else [("", ref)]
            for suffix, r in pairs:
                y, u = run.log[f"position{suffix}"], run.log[f"command{suffix}"]
                dy = max(dy, float(np.max(np.abs(y - np.asarray(r["measured_position"])))))
                du = max(du, float(np.max(np.abs(u - np.asarray(r["command"])))))
    print(json.dumps({
        "backend": args.backend, "scenario": args.scenario, "controller": args.controller,
        "samples": samples,
        "lockstep_samples_per_s": round(loop_best), "simulate_samples_per_s": round(sim_best),
        "ratio": loop_best / sim_best, "max_abs_position_difference": dy,
        "max_abs_command_difference": du,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
