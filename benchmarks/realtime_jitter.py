"""Real-time loop timing: rate achieved, jitter p50/p99/max and deadline misses.

Runs a control loop against a virtual stage as two processes on 127.0.0.1 (the
path a user runs), at increasing rates, and prints one JSON line per rate, then
a JSON summary naming the highest rate the loop sustains: achieved rate within
0.5 % of the request and at least 99.9 % of the deadlines met.

- ``--loop python``: ``servogantry realtime`` (the Python loop); ``--loop c``:
  the generated C runner (``servogantry codegen pid --runner``, built with its
  Makefile, one folder per rate).
- ``--stage python``: ``servogantry virtual-hw``, sampling at ``max(2 kHz,
  rate)`` capped at 10 kHz; ``--stage c``: ``virtual-hw --backend c`` at
  ``max(2 kHz, rate)``.
- ``--busy N``: N busy-loop neighbour processes run through each measurement
  (``--busy 2``: both cores of a 2-core machine busy).
- ``--priority P``: the loop at SCHED_FIFO priority P with its memory locked,
  the stage under ``chrt -f P-1`` (needs the right to use real-time
  priorities).

``deadlines_met`` is the fraction of releases whose command left before the
next release (a late sample and a skipped release are both missed).

The supervisor limits are wide and the overrun trip is off
(the Python loop: ``--max-late inf --platform-check 0``; the C runner:
``--max-late 3600 --force-platform --platform-check 0``): a timing benchmark must not stop on a
following error or a missed deadline. ``max_error_um`` is the tracking error of
the PID (20 Hz) on the 1 mm, 0.5 Hz sine.

    python benchmarks/realtime_jitter.py [--duration 10] [--rates 1000,2000,5000,10000,20000]
        [--loop python|c] [--stage python|c] [--busy 0] [--priority 0] [--all-rates]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = [sys.executable, "-c", "from servogantry.cli.main import app; app()"]
SCENARIO = """\
name: jitter
trajectory: {kind: sine, amplitude: 1.0e-3, frequency: 0.5}
gains: {pid: {bandwidth_hz: 20.0}}
supervisor:
  following_error_max: 1.0e-2
  stale_timeout: 0.5
  rate_max: 1.0e6
"""
RATE_TOL = 0.005
MISS_TOL = 0.001


def start_stage(stage: str, rate: float, scenario: Path,
                priority: int) -> tuple[subprocess.Popen, int, float]:  # fmt: skip
    """The virtual stage's process (under ``chrt -f priority`` if > 0), its port and
    its sample rate [Hz]."""
    hw_rate = max(2000.0, rate) if stage == "c" else min(max(2000.0, rate), 10000.0)
    chrt = ["chrt", "-f", str(priority)] if priority > 0 else []
    hw = subprocess.Popen(
        [*chrt, *CLI, "virtual-hw", "--port", "0", "--host", "127.0.0.1", "--rate", str(hw_rate),
         "--scenario", str(scenario), "--exit-on-bye", *(["--backend", "c"] if stage == "c"
                                                          else [])],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    line = hw.stdout.readline()
    m = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
    if not m:
        hw.kill()
        raise RuntimeError(f"virtual-hw --backend {stage} did not start: {line}")
    return hw, int(m.group(1)), hw_rate


def build_runner(rate: float, duration: float, scenario: Path, folder: Path) -> Path:
    """The C runner for ``rate``, generated and built in ``folder``; its program."""
    subprocess.run(
        [*CLI, "codegen", "pid", "--runner", "--out", str(folder), "--scenario", str(scenario),
         "--rate", str(rate), "--duration", str(duration)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    subprocess.run(["make", "-C", str(folder)], check=True, capture_output=True, text=True)
    return folder / "pid_runner"


def run_rate(rate: float, duration: float, scenario: Path, loop: str, stage: str,
             runner: Path | None, priority: int = 0) -> dict:  # fmt: skip
    hw, port, hw_rate = start_stage(stage, rate, scenario, priority - 1 if priority else 0)
    address = f"udp://127.0.0.1:{port}"
    rt = ["--priority", str(priority), "--lock-memory"] if priority > 0 else []
    try:
        if loop == "c":
            command = [str(runner), "--hw", address, "--max-late", "3600", "--force-platform",
                       "--platform-check", "0", *rt]  # fmt: skip
        else:
            command = [*CLI, "realtime", str(scenario), "--hw", address, "--rate", str(rate),
                       "--duration", str(duration), "--json",
                       "--max-late", "inf", "--platform-check", "0", *rt]  # fmt: skip
        out = subprocess.run(command, capture_output=True, text=True, timeout=duration + 300)
        lines = [x for x in out.stdout.splitlines() if x.startswith("{")]
        if not lines:
            raise RuntimeError(f"{loop} loop failed (rc {out.returncode}): {out.stderr}")
        s = json.loads(lines[-1])
    finally:
        try:
            hw.wait(30)
        except subprocess.TimeoutExpired:
            hw.terminate()
            hw.wait()
    met = 1.0 - (s["deadline_misses"] + s["skipped_ticks"]) / max(1, s["ticks"])
    sustained = (
        s["rate_achieved"] >= (1 - RATE_TOL) * rate
        and met >= 1.0 - MISS_TOL
        and s["status"] == "finished"
    )
    return {
        "loop": loop,
        "stage": stage,
        "rate": rate,
        "hw_rate": hw_rate,
        "duration": duration,
        "status": s["status"],
        "samples": s["samples"],
        "rate_achieved": s["rate_achieved"],
        "jitter_p50_us": s["jitter_p50"] * 1e6,
        "jitter_p99_us": s["jitter_p99"] * 1e6,
        "jitter_max_us": s["jitter_max"] * 1e6,
        "compute_p50_us": s["compute_p50"] * 1e6,
        "compute_p99_us": s["compute_p99"] * 1e6,
        "deadline_misses": s["deadline_misses"],
        "skipped_ticks": s["skipped_ticks"],
        "longest_miss_streak": s.get("longest_miss_streak"),
        "longest_hold_us": None if s.get("longest_hold") is None else s["longest_hold"] * 1e6,
        # releases with their command out before the next one (late samples and
        # skipped releases are both missed)
        "deadlines_met": met,
        "max_error_um": s["max_error"] * 1e6,
        "sustained": sustained,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per rate")
    parser.add_argument("--rates", default="1000,2000,5000,10000,15000,20000,30000",
                        help="comma-separated loop rates [Hz]")  # fmt: skip
    parser.add_argument("--loop", choices=("python", "c"), default="python")
    parser.add_argument("--stage", choices=("python", "c"), default="python")
    parser.add_argument("--busy", type=int, default=0, help="busy-loop neighbour processes")
    parser.add_argument("--priority", type=int, default=0,
                        help="SCHED_FIFO priority of the loop; 0: none")  # fmt: skip
    parser.add_argument("--all-rates", action="store_true",
                        help="every rate (default: stop after two unsustained)")  # fmt: skip
    args = parser.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "jitter.yaml"
        scenario.write_text(SCENARIO)
        failures = 0
        for rate in rates:
            runner = None
            if args.loop == "c":
                runner = build_runner(rate, args.duration, scenario, Path(tmp) / f"runner-{rate:g}")
            neighbours = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                          for _ in range(args.busy)]  # fmt: skip
            try:
                started = time.perf_counter()
                r = run_rate(rate, args.duration, scenario, args.loop, args.stage, runner,
                             args.priority)  # fmt: skip
            finally:
                for p in neighbours:
                    p.kill()
                    p.wait()
            r["busy_neighbours"] = args.busy
            r["priority"] = args.priority
            r["wall_seconds"] = round(time.perf_counter() - started, 1)
            print(json.dumps(r), flush=True)
            results.append(r)
            failures = 0 if r["sustained"] else failures + 1
            if failures == 2 and not args.all_rates:  # two in a row not sustained: stop climbing
                break
    sustained = [r for r in results if r["sustained"]]
    summary = {
        "loop": args.loop,
        "stage": args.stage,
        "busy_neighbours": args.busy,
        "priority": args.priority,
        "at_1kHz": next((r for r in results if r["rate"] == 1000.0), None),
        "highest_sustained": max(sustained, key=lambda r: r["rate"]) if sustained else None,
        "criteria": {"rate_within": RATE_TOL, "deadlines_met_at_least": 1.0 - MISS_TOL},
    }
    print(json.dumps({"summary": summary}))


if __name__ == "__main__":
    main()
