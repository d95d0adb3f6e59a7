"""The identification chain from any motion on a 60-s log: inverse dynamics, then output error.

    python benchmarks/identification_chain.py [--duration 60] [--repeats 3] [--seed 0]
        [--filter-columns]

The record is ``gantry_traverses`` of ``tests/identification/real_traits.py``:
a 95-kg axis under a drive cascade (position P, velocity P on a filtered
velocity, one sample of delay, +-10 V, 60 N/V), traverses at seven speeds
in both directions, 1 kHz, 1-um encoder with noise, a noisy force reading,
asymmetric Coulomb and viscous friction with an offset, integrated by a
truth model of its own (not servogantry's simulator). The chain is

1. ``fit_inverse_dynamics(data)`` (levels per direction, no separate offset:
   the levels hold it, ``Fc + F0``, ``Fc_neg - F0``, ..., the sums the record
   determines): the start (``--filter-columns``: with consistent filtering);
2. ``refine_output_error(data, start)``: the record simulated in segments
   from that start.

Budget: the chain within 30 s on 2 cores. Printed as JSON lines, one per
stage: ``generate`` (the record, not part of the chain), ``baseline`` (a
plain ``numpy.linalg.lstsq`` of the same inverse-dynamics regressor on the
same zero-phase filtered signals: the floor a fit of that regressor can
reach), ``inverse``, ``refine``, ``chain``; wall seconds of the first
(cold: numba compiles) and best of ``--repeats`` runs, the process CPU
seconds of the first (``cpu_first_s``: on a busy machine the wall time
stretches, the CPU time much less), the best's ratio to the
baseline measured in the same invocation, and per parameter the estimate,
the truth and its status; ``chain`` also gives the split, the share of each
fit in the chain's time. Exit code 1 when the chain is over budget, 2 when
the fits are not there.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
from real_traits import gantry_traverses

BUDGET_S = 30.0
CUTOFF_HZ = 30.0


def emit(record: dict) -> None:
    print(json.dumps(record), flush=True)


def the_fits():
    """``fit_inverse_dynamics`` and ``refine_output_error``, or exit 2 saying what is missing."""
    import servogantry.identification as ident

    missing = [n for n in ("fit_inverse_dynamics", "refine_output_error") if not hasattr(ident, n)]
    if missing:
        print(
            f"identification_chain: servogantry.identification has no {', '.join(missing)}: "
            "this benchmark measures the fits from any motion (issue #25); install a version "
            "that has them",
            file=sys.stderr,
        )
        sys.exit(2)
    return ident.fit_inverse_dynamics, ident.refine_output_error


def baseline(data) -> np.ndarray:
    """The inverse-dynamics regressor, least squares by numpy: M, Fc, Fc_neg, viscous(+/-), F0."""
    sos = signal.butter(2, CUTOFF_HZ, fs=1.0 / data.Ts, output="sos")
    x = signal.sosfiltfilt(sos, data.position)
    force = signal.sosfiltfilt(sos, data.force)
    v = np.gradient(x, data.Ts)
    a = np.gradient(v, data.Ts)
    pos, neg = (v > 1e-3).astype(float), (v < -1e-3).astype(float)
    X = np.column_stack([a, pos, -neg, v * pos, v * neg, np.ones_like(v)])
    theta, *_ = np.linalg.lstsq(X, force, rcond=None)
    return theta


#: Process CPU seconds of the last ``timed`` call's runs (a busy machine stretches wall time).
CPU: list[float] = []


def timed(fn, repeats: int):
    walls, out = [], None
    CPU.clear()
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - start)
        CPU.append(time.process_time() - cpu)
    return out, walls


def stage(name: str, walls: list[float], floor: float) -> dict:
    """The first (cold) and best wall times [s] and the best's ratio to the baseline."""
    return {"stage": name, "first_s": walls[0], "best_s": min(walls),
            "cpu_first_s": CPU[0] if CPU else None,
            "ratio_to_baseline": min(walls) / floor}  # fmt: skip


def estimates(report, truth: dict) -> dict:
    rows = {}
    for name, true in truth.items():
        try:
            e = report[name]
        except (KeyError, TypeError):
            continue
        rows[name] = {"value": float(e.value), "true": true,
                      "status": getattr(e, "status", None)}  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--filter-columns", action="store_true")
    args = parser.parse_args()
    fit_inverse_dynamics, refine_output_error = the_fits()

    start = time.perf_counter()
    data = gantry_traverses(args.seed, duration=args.duration)
    emit({"stage": "generate", "samples": len(data), "wall_s": time.perf_counter() - start})
    # what a fit without a separate offset should find: the levels with the offset in them
    t = data.metadata["identifiable"]
    truth = {"M": t["M"], "Fc": t["Fc+F0"], "Fs": t["Fs+F0"], "vs": t["vs"],
             "viscous": t["viscous"], "Fc_neg": t["Fc_neg-F0"], "Fs_neg": t["Fs_neg-F0"],
             "viscous_neg": t["viscous_neg"]}  # fmt: skip

    _, base = timed(lambda: baseline(data), max(args.repeats, 5))
    floor = min(base)
    emit({"stage": "baseline", "what": "numpy lstsq, filtered regressor", "wall_s": floor})

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first, inv = timed(lambda: fit_inverse_dynamics(data,
                                                        filter_columns=args.filter_columns),
                           args.repeats)  # fmt: skip
        emit(stage("inverse", inv, floor) | {"estimates": estimates(first, truth)})
        cpu_inv = CPU[0]
        refined, ref = timed(lambda: refine_output_error(data, first), args.repeats)
        emit(stage("refine", ref, floor) | {"estimates": estimates(refined, truth)})
        CPU[:] = [cpu_inv + CPU[0]]
    chain_first, chain_best = inv[0] + ref[0], min(inv) + min(ref)
    emit(
        stage("chain", [chain_first, chain_best], floor)
        | {
            "split": {"inverse": inv[0] / chain_first, "refine": ref[0] / chain_first},
            "budget_s": BUDGET_S,
            "within_budget": chain_first <= BUDGET_S,
        }
    )
    if chain_first > BUDGET_S:
        sys.exit(1)


if __name__ == "__main__":
    main()
