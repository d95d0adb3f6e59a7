"""Plant integrators: accuracy against Radau and cost, relative to the anchor's RK4 x 10.

Run from anywhere::

    python benchmarks/integrators.py [--repeats 5] [--anchor-dir DIR] [--reference radau|dop853]

For each scheme (``Integrator(method, substeps)``, ``max_rate_step=0``):

- ``open_loop_max_dx_relative``: the open-loop test of ``simulator.py``
  (10 s of F = 2 sin(2 pi 0.5 t) N, LuGre with beta1 = sqrt(1e5)) against
  ``solve_ivp(Radau, rtol=1e-10)`` (``--reference dop853``: DOP853 at
  rtol 1e-13, about 2.5 min): max position error / position range;
- ``closed_loop_s``: best wall time of the anchor loop (``anchors.py``,
  ASMC and PID) with that scheme, its ratio to RK4 x 10 measured in the same
  run and its ratio to the C anchor (built and run in the same invocation);
- ``rms_error`` of that closed loop and its relative difference from the C
  anchor's (the encoder quantiser makes the loop chaotic at about 1e-4
  (PID) / 1e-3 (ASMC): that, not the integrator, is the floor there).

Prints one JSON line per scheme and controller.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from anchors import DEFAULT_ANCHOR_DIR, anchor_simulation, run_c_anchor
from closed_loop import best_of
from simulator import REFERENCES, open_loop_error, open_loop_reference

import servogantry as sg

SCHEMES = (("rk4", 10), ("rk4", 3), ("rk4", 1), ("dp5", 1), ("dp5", 2))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--anchor-dir", type=Path, default=DEFAULT_ANCHOR_DIR)
    parser.add_argument("--reference", choices=sorted(REFERENCES), default="radau")
    args = parser.parse_args(argv)

    reference, about = open_loop_reference(exact_sine=False, reference=args.reference)
    for controller in ("asmc", "pid"):
        c = run_c_anchor(args.anchor_dir.resolve(), controller, args.repeats)
        baseline = None
        for method, substeps in SCHEMES:
            integrator = sg.Integrator(method=method, substeps=substeps, max_rate_step=0.0)
            accuracy = open_loop_error(reference, integrator)
            wall, result = best_of(
                anchor_simulation(controller, integrator=integrator), args.repeats
            )
            baseline = baseline or wall
            rms = sg.tracking_metrics(result)["rms_error"]
            print(json.dumps({
                "benchmark": "integrators",
                "controller": controller,
                "method": method,
                "substeps": substeps,
                "open_loop_max_dx_relative": accuracy["max_dx_relative"],
                "open_loop_rhs_evaluations": accuracy["rhs_evaluations"],
                "closed_loop_s": wall,
                "closed_loop_rhs_evaluations": result.stats["rhs_evaluations"],
                "ratio_to_rk4x10": wall / baseline,
                "ratio_to_c": wall / c["wall_s"],
                "c_seconds_per_run": c["wall_s"],
                "rms_error": rms,
                "rms_relative_difference_to_c": abs(rms - c["rms_e"]) / c["rms_e"],
                **about,
            }), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
