"""The highest rate the C runner holds, beside the bare platform's (``servogantry rt-check``).

For one controller and scenario (a gantry scenario such as ``circle``: both axes in one
runner and one two-axis stage, or one axis with ``--axis x|y``), the
generated C runner (``codegen --runner``, one build per rate) runs short runs against the
C virtual stage (``virtual-hw --backend c`` at the same rate) on 127.0.0.1, the rate
stepped up by ``--factor`` from ``--start`` until a rate is not held, then bisected
(geometrically, ``--bisect`` times) between the last rate held and the first not held;
each rate gets up to ``--repeats`` runs, the best counting (one stall of a shared machine
does not decide it).
A rate is *held* when the run finishes, achieves the rate within 0.5 % and meets at least
99.9 % of its deadlines: a period meets it when its command left before the next expected
sample; a late command, a skipped release and a stale period (no sample: the stage's
stream, on the same machine) each miss it.

The same search runs for the bare platform in the same invocation: the wake-up loop of
``servogantry rt-check`` (``measure_wakeups``, no work at all), a period met when it woke
within one period. The summary gives the ratio of the two rates (the runner's own cost
above the platform's floor), and the runner's compute time p50/p99 at its highest held
rate, in periods of that rate. Ratios, not absolute targets: the machine is shared.

The supervisor limits are widened (following error 1 cm, stale sensor 0.5 s, no rate
limit) and the runner's hold budget is off (``--max-late 3600 --force-platform
--platform-check 0``): a timing benchmark must not stop on a trip.

    python benchmarks/runner_rate.py [--controller pid] [--scenario sine|circle] [--axis x|y]
        [--duration 2] [--start 1000] [--factor 2] [--max-rate 100000] [--bisect 3] [--repeats 2]
        [--sync hardware|clock] [--priority 0] [--cpu N]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

CLI = [sys.executable, "-c", "from servogantry.cli.main import app; app()"]
RATE_TOL = 0.005
MISS_TOL = 0.001
MIN_RATE = 100.0
WIDE_SUPERVISOR = {"following_error_max": 1.0e-2, "stale_timeout": 0.5, "rate_max": 1.0e6}


def benchmark_scenario(name: str, folder: Path) -> Path:
    """The scenario as a YAML file with wide supervisor limits."""
    import yaml

    from servogantry.realtime.simulate import load_supervised_scenario

    sc, config = load_supervised_scenario(name)
    data = yaml.safe_load(sc.to_yaml())
    data["supervisor"] = {**config.model_dump(mode="json"), **WIDE_SUPERVISOR}
    path = folder / "benchmark.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def build(controller: str, scenario: Path, axis: str, rate: float, duration: float,
          folder: Path) -> Path:  # fmt: skip
    """The runner generated for ``rate`` (forced: a timing benchmark) and built; its program."""
    from servogantry.cli.codegen import build_runner

    code = build_runner(controller, scenario, rate=rate, duration=duration, axis=axis,
                        force_rate=True)  # fmt: skip
    code.write(folder)
    subprocess.run(["make", "-C", str(folder)], check=True, capture_output=True, text=True)
    return folder / code.program


def start_stage(rate: float, scenario: Path, axis: str, priority: int) -> tuple:
    """The C stage at ``rate`` (under ``chrt -f priority`` if > 0) and its port."""
    chrt = ["chrt", "-f", str(priority)] if priority > 0 else []
    hw = subprocess.Popen(
        [*chrt, *CLI, "virtual-hw", "--port", "0", "--host", "127.0.0.1", "--rate", repr(rate),
         "--scenario", str(scenario), *(["--axis", axis] if axis else []), "--backend", "c",
         "--exit-on-bye"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    for line in hw.stdout:
        m = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        if m:
            return hw, int(m.group(1))
        if "error" in line.lower():
            break
    hw.kill()
    raise RuntimeError(f"virtual-hw --backend c did not start at {rate:g} Hz")


def run_runner(args, scenario: Path, rate: float, folder: Path) -> dict:
    program = build(args.controller, scenario, args.axis, rate, args.duration, folder)
    hw, port = start_stage(rate, scenario, args.axis, args.priority - 1 if args.priority else 0)
    rt = ["--priority", str(args.priority), "--lock-memory"] if args.priority > 0 else []
    rt += ["--cpu", str(args.cpu)] if args.cpu is not None else []
    try:
        out = subprocess.run(
            [str(program), "--hw", f"udp://127.0.0.1:{port}", "--sync", args.sync,
             "--max-late", "3600", "--force-platform", "--platform-check", "0", *rt],
            capture_output=True, text=True, timeout=args.duration + 120,
        )  # fmt: skip
    finally:
        try:
            hw.wait(30)
        except subprocess.TimeoutExpired:
            hw.terminate()
            hw.wait()
    lines = [x for x in out.stdout.splitlines() if x.startswith("{")]
    if not lines:
        raise RuntimeError(f"the runner failed at {rate:g} Hz (rc {out.returncode}): {out.stderr}")
    s = json.loads(lines[-1])
    ticks = max(1, s["ticks"])
    missed = s["deadline_misses"] + s["skipped_ticks"] + s["stale_samples"]
    met = 1.0 - missed / ticks
    held = (
        s["status"] == "finished"
        and s["rate_achieved"] is not None
        and s["rate_achieved"] >= (1 - RATE_TOL) * rate
        and met >= 1.0 - MISS_TOL
    )
    return {
        "what": "runner",
        "rate": rate,
        "held": held,
        "deadlines_met": met,
        "status": s["status"],
        "trip_reason": s["trip_reason"],
        "rate_achieved": s["rate_achieved"],
        "deadline_misses": s["deadline_misses"],
        "skipped_ticks": s["skipped_ticks"],
        "stale_samples": s["stale_samples"],
        "jitter_p50_us": _us(s["jitter_p50"]),
        "jitter_p99_us": _us(s["jitter_p99"]),
        "compute_p50_us": _us(s["compute_p50"]),
        "compute_p99_us": _us(s["compute_p99"]),
        "longest_hold_us": _us(s["longest_hold"]),
        "rms_error_um": _us(s["rms_error"]),
    }


def run_platform(args, rate: float) -> dict:
    from servogantry.realtime.platform_check import measure_wakeups

    w = measure_wakeups(rate, args.duration, priority=args.priority or None,
                        cpus={args.cpu} if args.cpu is not None else None,
                        lock_memory=args.priority > 0)  # fmt: skip
    met = 1.0 - w.late_periods / w.periods
    return {
        "what": "platform",
        "rate": rate,
        "held": met >= 1.0 - MISS_TOL,
        "deadlines_met": met,
        "latency_p50_us": w.latency_p50 * 1e6,
        "latency_p99_us": w.latency_p99 * 1e6,
        "latency_max_us": w.latency_max * 1e6,
        "extra_hold_us": w.extra_hold * 1e6,
        "refused": w.refused,
    }


def _us(x):
    return None if x is None else x * 1e6


def highest(measure, args) -> tuple[dict | None, list[dict]]:
    """Step the rate up by ``factor`` until one is not held, then bisect; the highest held."""
    tried: list[dict] = []

    def at(rate: float) -> dict:
        best_of = None  # the best of --repeats runs: the machine is shared
        for _ in range(args.repeats):
            r = measure(float(round(rate)))  # whole Hz: a whole number of periods per scenario
            print(json.dumps(r), flush=True)
            tried.append(r)
            if best_of is None or r["deadlines_met"] > best_of["deadlines_met"]:
                best_of = r
            if r["held"]:
                break
        return best_of

    rate, best, failed = args.start, None, None
    while rate <= args.max_rate:
        r = at(rate)
        if not r["held"]:
            failed = rate
            break
        best = r
        rate *= args.factor
    while best is None and failed is not None and failed / args.factor >= MIN_RATE:
        r = at(failed / args.factor)  # the start not held: step down
        if r["held"]:
            best = r
        else:
            failed = r["rate"]
    if best is not None and failed is not None:
        lo, hi = best["rate"], failed
        for _ in range(args.bisect):
            mid = (lo * hi) ** 0.5
            r = at(mid)
            if r["held"]:
                best, lo = r, mid
            else:
                hi = mid
    return best, tried


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="pid")
    parser.add_argument("--scenario", default="sine", help="built-in name or FILE.yaml")
    parser.add_argument(
        "--axis",
        default=None,
        help="one axis of a gantry scenario: x or y (default: both, one runner)",
    )
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per run")
    parser.add_argument("--start", type=float, default=1000.0, help="first rate [Hz]")
    parser.add_argument("--factor", type=float, default=2.0, help="rate step while held")
    parser.add_argument("--max-rate", type=float, default=100_000.0, help="highest rate [Hz]")
    parser.add_argument("--bisect", type=int, default=3, help="bisection steps")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs per rate, the best counts (a shared machine)")  # fmt: skip
    parser.add_argument("--sync", choices=("hardware", "clock"), default="hardware")
    parser.add_argument("--priority", type=int, default=0,
                        help="SCHED_FIFO priority of the runner (stage: one less)")  # fmt: skip
    parser.add_argument("--cpu", type=int, default=None, help="pin the runner to this CPU")
    args = parser.parse_args()
    if not (args.factor > 1 and 0 < args.start <= args.max_rate <= 100_000 and args.duration > 0
            and args.repeats >= 1):  # fmt: skip
        parser.error("need --factor > 1, 0 < --start <= --max-rate <= 100000, --duration > 0, "
                     "--repeats >= 1")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        scenario = benchmark_scenario(args.scenario, Path(tmp))
        counter = iter(range(1_000_000))
        runner, _ = highest(
            lambda rate: run_runner(args, scenario, rate, Path(tmp) / f"r{next(counter)}"), args
        )
        platform, _ = highest(lambda rate: run_platform(args, rate), args)
    summary = {
        "controller": args.controller,
        "scenario": args.scenario,
        "axis": args.axis,
        "sync": args.sync,
        "priority": args.priority,
        "runner_highest_rate": runner["rate"] if runner else None,
        "platform_highest_rate": platform["rate"] if platform else None,
        "criteria": {"deadlines_met_at_least": 1.0 - MISS_TOL, "rate_within": RATE_TOL},
    }
    if runner and platform:
        period_us = 1e6 / runner["rate"]
        summary["rate_ratio_runner_to_platform"] = runner["rate"] / platform["rate"]
        summary["compute_p50_in_periods"] = runner["compute_p50_us"] / period_us
        summary["compute_p99_in_periods"] = runner["compute_p99_us"] / period_us
        summary["runner_at_highest"] = runner
        summary["platform_at_highest"] = platform
    print(json.dumps({"summary": summary}))


if __name__ == "__main__":
    main()
