"""Plant integrators: accuracy against Radau and cost, relative to the anchor's RK4 x 10.

Run from anywhere::

    python benchmarks/integrators.py [--repeats 5] [--anchor-dir DIR] [--reference radau|dop853]
        [--schemes rk4:10,dp5:1] [--controllers asmc,pid]

For each scheme (``Integrator(method, substeps)``, ``max_rate_step=0``):

- ``open_loop_max_dx_relative``: the open-loop test of ``simulator.py``
  (10 s of F = 2 sin(2 pi 0.5 t) N, LuGre with beta1 = sqrt(1e5)) against
  ``solve_ivp(Radau, rtol=1e-10)`` (``--reference dop853``: DOP853 at
  rtol 1e-13, about 2.5 min): max position error / position range;
- ``closed_loop_s``: best wall time of the anchor loop (``anchors.py``,
  ASMC and PID) with that scheme, end to end (``loop_s``: inside the
  compiled loop, the run's ``stats["wall_seconds"]``), its ratio to the
  first scheme measured in the same run (RK4 x 10 by default), and its
  ratios to the C loop with the same scheme and to the C RK4 x 10 loop
  (the shipped ``benchmarks/reference/closed_loop.c``, built once and run
  interleaved with servogantry's runs; ``--anchor-dir`` /
  ``$SERVOGANTRY_ANCHOR_DIR`` takes the RK4 x 10 program from another folder);
- ``rms_error`` of that closed loop and its relative difference from the C
  RK4 x 10 loop's (the encoder quantiser makes the loop chaotic at about
  1e-4 (PID) / 1e-3 (ASMC): that, not the integrator, is the floor there)
  and from the C loop with the same scheme's (the same arithmetic: it should
  be at the last digits).

``--schemes`` selects schemes as ``method:substeps`` (default: all five of
:data:`SCHEMES`), ``--controllers`` the controllers (default: both).

Prints one JSON line per scheme and controller.
"""

from __future__ import annotations

import argparse
import json

from anchors import REFERENCE_DIR, add_anchor_dir_option, anchor_dir, anchor_simulation
from closed_loop import interleaved_best
from simulator import REFERENCES, open_loop_error, open_loop_reference

import servogantry as sg

SCHEMES = (("rk4", 10), ("rk4", 3), ("rk4", 1), ("dp5", 1), ("dp5", 2))


def parse_schemes(text: str) -> tuple[tuple[str, int], ...]:
    """``"dp5:1,rk4:10"`` -> ``(("dp5", 1), ("rk4", 10))``."""
    schemes = []
    for item in text.split(","):
        method, _, substeps = item.partition(":")
        if method not in ("rk4", "dp5") or not substeps.isdigit() or int(substeps) < 1:
            raise argparse.ArgumentTypeError(f"{item!r}: expected rk4:N or dp5:N, N >= 1")
        schemes.append((method, int(substeps)))
    return tuple(schemes)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    add_anchor_dir_option(parser)
    parser.add_argument("--reference", choices=sorted(REFERENCES), default="radau")
    parser.add_argument(
        "--schemes", type=parse_schemes, default=SCHEMES,
        help="comma-separated method:substeps, e.g. dp5:1,rk4:10 (default: all)",
    )  # fmt: skip
    parser.add_argument(
        "--controllers", type=lambda text: tuple(text.split(",")), default=("asmc", "pid"),
        help="comma-separated asmc,pid (default: both)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if not set(args.controllers) <= {"asmc", "pid"}:
        parser.error("--controllers: asmc and/or pid")

    reference, about = open_loop_reference(exact_sine=False, reference=args.reference)
    folder = anchor_dir(args.anchor_dir)
    for controller in args.controllers:
        baseline = None
        for method, substeps in args.schemes:
            integrator = sg.Integrator(method=method, substeps=substeps, max_rate_step=0.0)
            accuracy = open_loop_error(reference, integrator)
            c_runs = {
                "rk4x10": (folder, ()),
                "same": (REFERENCE_DIR, (f"integrator={method}", f"nsub={substeps}")),
            }
            wall, loop, result, c_best = interleaved_best(
                anchor_simulation(controller, integrator=integrator), controller, args.repeats,
                c_runs,
            )  # fmt: skip
            c, same = c_best["rk4x10"], c_best["same"]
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
                "loop_s": loop,
                "closed_loop_rhs_evaluations": result.stats["rhs_evaluations"],
                "ratio_to_rk4x10": wall / baseline,
                "ratio_to_c": wall / c["wall_s"],
                "c_seconds_per_run": c["wall_s"],
                "c_same_scheme_seconds_per_run": same["wall_s"],
                "ratio_to_c_same_scheme": wall / same["wall_s"],
                "loop_ratio_to_c_same_scheme": loop / same["wall_s"],
                "c_same_scheme_rhs_evaluations": int(same["rhs_evals"]),
                "rms_error": rms,
                "rms_relative_difference_to_c": abs(rms - c["rms_e"]) / c["rms_e"],
                "rms_relative_difference_to_c_same_scheme": abs(rms - same["rms_e"])
                / same["rms_e"],
                **about,
            }), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
