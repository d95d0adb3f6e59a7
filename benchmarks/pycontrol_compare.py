"""servogantry against python-control on the anchor loop, in the same run.

Run from anywhere (needs python-control: ``pip install ".[bench]"``)::

    python benchmarks/pycontrol_compare.py --controller asmc|pid [--horizon 2] [--repeats 3]
        [--anchor-dir DIR]

Runs the shipped ``benchmarks/reference/pycontrol_peer.py discrete CONTROLLER
T=HORIZON`` (the same loop assembled the way python-control users do it: the
plant as a discrete ``nlsys`` whose update is the sampled-data RK4 map, the
controller as a discrete ``nlsys``, ``interconnect`` + ``input_output_response``)
in a subprocess with this interpreter, then servogantry on the same horizon with
the anchor's configuration, and prints one JSON line with both wall times
(servogantry: best of ``--repeats`` after warm-up, interleaved with the C
runs; python-control: one run, it takes seconds), ``speedup`` =
python-control / servogantry (target >= 60), both RMS errors and their
relative difference (should be <= 1e-3; the shipped peer performs
servogantry's operations, so it is at the print precision), and the shipped
C loop (``benchmarks/reference/closed_loop.c``, ``anchors.C_FLAGS``,
same horizon, best of ``--repeats``) with the ratios of both to it.
``--anchor-dir DIR`` (or ``$SERVOGANTRY_ANCHOR_DIR``) runs the
``pycontrol_peer.py`` and ``closed_loop.c`` of DIR instead.
"""

from __future__ import annotations

import argparse
import json

from anchors import (
    add_anchor_dir_option,
    anchor_dir,
    anchor_simulation,
    describe,
    run_pycontrol_peer,
)
from closed_loop import interleaved_best

import servogantry as sg


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=("asmc", "pid"), default="asmc")
    parser.add_argument("--horizon", type=float, default=2.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    add_anchor_dir_option(parser)
    args = parser.parse_args(argv)

    folder = anchor_dir(args.anchor_dir)
    peer = run_pycontrol_peer(folder, args.controller, args.horizon)
    ours, _, result, c_best = interleaved_best(
        anchor_simulation(args.controller, duration=args.horizon), args.controller,
        args.repeats, {"c": (folder, (f"T={args.horizon:g}",))},
    )  # fmt: skip
    c = c_best["c"]
    rms = sg.tracking_metrics(result)["rms_error"]
    print(json.dumps({
        "benchmark": "pycontrol_compare",
        "controller": args.controller,
        "horizon_s": args.horizon,
        "pycontrol_mode": "discrete",
        "references": describe(folder),
        "pycontrol_seconds": peer["wall_s"],
        "seconds_per_run": ours,
        "speedup": peer["wall_s"] / ours,
        "c_seconds_per_run": c["wall_s"],
        "ratio_to_c": ours / c["wall_s"],
        "pycontrol_ratio_to_c": peer["wall_s"] / c["wall_s"],
        "rms_error": rms,
        "pycontrol_rms_error": peer["rms_e"],
        "rms_relative_difference": abs(rms - peer["rms_e"]) / peer["rms_e"],
        "c_rms_error": c["rms_e"],
        "c_rms_relative_difference": abs(rms - c["rms_e"]) / c["rms_e"],
        "servogantry": sg.__version__,
    }), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
