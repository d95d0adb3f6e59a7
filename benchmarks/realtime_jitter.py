"""Real-time loop timing: rate achieved, jitter p50/p99/max and deadline misses.

Runs ``servogantry virtual-hw`` and ``servogantry realtime`` as two processes on
127.0.0.1 (the path a user runs), at 1 kHz and at increasing rates, and prints
one JSON line per rate, then a JSON summary naming the highest rate the loop
sustains: achieved rate within 0.5 % of the request and deadline misses at most
0.1 % of the samples. The virtual hardware samples at ``max(2 kHz, rate)``
(capped at 10 kHz). The supervisor limits are wide (a timing benchmark must not
stop on a following error).

    python benchmarks/realtime_jitter.py [--duration 10] [--rates 1000,2000,5000,10000,20000]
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


def run_rate(rate: float, duration: float, scenario: Path) -> dict:
    hw_rate = min(max(2000.0, rate), 10000.0)
    hw = subprocess.Popen(
        [*CLI, "virtual-hw", "--port", "0", "--host", "127.0.0.1", "--rate", str(hw_rate),
         "--scenario", str(scenario), "--exit-on-bye"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        line = hw.stdout.readline()
        m = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        if not m:
            raise RuntimeError(f"virtual-hw did not start: {line}")
        out = subprocess.run(
            [*CLI, "realtime", str(scenario), "--hw", f"udp://127.0.0.1:{m.group(1)}",
             "--rate", str(rate), "--duration", str(duration), "--json",
             "--max-consecutive-misses", "0"],  # measure the timing: no OVERRUN trip
            capture_output=True, text=True, timeout=duration + 300,
        )  # fmt: skip
        lines = [x for x in out.stdout.splitlines() if x.startswith("{")]
        if not lines:
            raise RuntimeError(f"realtime failed (rc {out.returncode}): {out.stderr}")
        s = json.loads(lines[-1])
    finally:
        try:
            hw.wait(30)
        except subprocess.TimeoutExpired:
            hw.terminate()
            hw.wait()
    sustained = (
        s["rate_achieved"] >= (1 - RATE_TOL) * rate
        and s["deadline_misses"] <= MISS_TOL * s["samples"]
        and s["status"] == "finished"
    )
    return {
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
        "longest_miss_streak": s["longest_miss_streak"],
        "max_error_um": s["max_error"] * 1e6,
        "sustained": sustained,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per rate")
    parser.add_argument("--rates", default="1000,2000,5000,10000,15000,20000,30000",
                        help="comma-separated loop rates [Hz]")  # fmt: skip
    args = parser.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "jitter.yaml"
        scenario.write_text(SCENARIO)
        failures = 0
        for rate in rates:
            started = time.perf_counter()
            r = run_rate(rate, args.duration, scenario)
            r["wall_seconds"] = round(time.perf_counter() - started, 1)
            print(json.dumps(r), flush=True)
            results.append(r)
            failures = 0 if r["sustained"] else failures + 1
            if failures == 2:  # two rates in a row not sustained: stop climbing
                break
    sustained = [r for r in results if r["sustained"]]
    summary = {
        "at_1kHz": next((r for r in results if r["rate"] == 1000.0), None),
        "highest_sustained": max(sustained, key=lambda r: r["rate"]) if sustained else None,
        "criteria": {"rate_within": RATE_TOL, "misses_at_most": MISS_TOL},
    }
    print(json.dumps({"summary": summary}))


if __name__ == "__main__":
    main()
