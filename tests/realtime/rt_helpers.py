"""Helpers of the real-time tests: CLI subprocesses on the loopback address only."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading

#: The only address the tests use (the issue: loopback only).
LOOPBACK = "127.0.0.1"
#: ``servogantry`` of the interpreter running the tests (editable or installed alike).
CLI = [sys.executable, "-c", "from servogantry.cli.main import app; app()"]
#: A cold numba cache compiles the loop's kernels in each new process: allow for it.
STARTUP_TIMEOUT = 180.0

#: The end-to-end scenario: the built-in sine (1 mm, 0.5 Hz) with a PID of 20 Hz
#: bandwidth, whose delay margin (3 samples at 1 kHz; the default 40 Hz has 1) survives
#: the scheduling stalls of shared CI cores, and supervisor limits that such stalls
#: cannot reach (a real stage would keep the 5 ms watchdog default).
E2E_SCENARIO = """\
name: e2e-sine
duration: 10.0
trajectory: {kind: sine, amplitude: 1.0e-3, frequency: 0.5}
gains: {pid: {bandwidth_hz: 20.0}}
supervisor:
  following_error_max: 1.0e-3
  stale_timeout: 0.1
"""


class Process:
    """A CLI subprocess whose stdout and stderr are collected by threads."""

    def __init__(self, args: list[str]) -> None:
        self.popen = subprocess.Popen(
            CLI + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        self.out: list[str] = []
        self.err: list[str] = []
        self._lines = threading.Condition()
        self._readers = [
            threading.Thread(target=self._read, args=(self.popen.stdout, self.out), daemon=True),
            threading.Thread(target=self._read, args=(self.popen.stderr, self.err), daemon=True),
        ]
        for r in self._readers:
            r.start()

    def _read(self, stream, sink: list[str]) -> None:
        for line in stream:
            with self._lines:
                sink.append(line)
                self._lines.notify_all()

    def wait_for(self, pattern: str, stream: str = "out", timeout: float = STARTUP_TIMEOUT):
        """The first match of ``pattern`` in a line of ``stream``, waiting for it."""
        regex = re.compile(pattern)
        sink = self.out if stream == "out" else self.err
        with self._lines:
            seen = 0
            while True:
                for line in sink[seen:]:
                    m = regex.search(line)
                    if m:
                        return m
                seen = len(sink)
                if self.popen.poll() is not None:
                    raise AssertionError(
                        f"process ended (rc {self.popen.returncode}) before {pattern!r}: "
                        f"{''.join(self.out)}{''.join(self.err)}"
                    )
                if not self._lines.wait(timeout):
                    raise AssertionError(f"no {pattern!r} within {timeout} s: {''.join(sink)}")

    def finish(self, timeout: float) -> int:
        """Wait for the exit code (kill after ``timeout``)."""
        try:
            rc = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise
        for r in self._readers:
            r.join(5.0)
        return rc

    def stop(self) -> None:
        """Terminate if still running."""
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(10.0)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()

    @property
    def stdout(self) -> str:
        return "".join(self.out)

    @property
    def stderr(self) -> str:
        return "".join(self.err)


def summary_of(proc: Process) -> dict:
    """The JSON summary ``servogantry realtime --json`` printed."""
    lines = [line for line in proc.out if line.startswith("{")]
    assert lines, f"no JSON summary: {proc.stdout}{proc.stderr}"
    return json.loads(lines[-1])


#: Trips a late loop can cause: a physical rule broken while the command was held, the
#: overrun policy's own (too many consecutive misses), or a stage process that was held up
#: as well and sent no fresh position within the watchdog's time.
STALL_TRIPS = ("FOLLOWING_ERROR", "ENCODER_JUMP", "SOFT_LIMIT", "OVERRUN", "STALE_SENSOR")


def run_pid_loop(port: int, scenario, n: int, rate: float):
    """The scenario's PID in a :class:`RealtimeLoop` against the stage on ``port``
    (loopback) for ``n`` releases at ``rate`` [Hz], limits no stall of a shared core
    reaches first (5 mm following error, 0.2 s stale); BYE at the end."""
    import numpy as np

    from servogantry.realtime import RealtimeLoop, Supervisor, SupervisorConfig, UdpHardware
    from servogantry.realtime.loop import MemorySink
    from servogantry.realtime.simulate import compile_for

    T = 1.0 / rate
    hw = UdpHardware(LOOPBACK, port)
    cfg = SupervisorConfig(following_error_max=5e-3, stale_timeout=0.2)
    loop = RealtimeLoop(hw, compile_for(scenario, "pid", T), Supervisor(cfg, T, scenario.axis),
                        scenario.trajectory.sample(np.arange(n) * T), rate,
                        log=MemorySink())  # fmt: skip
    hw.open()
    try:
        return loop.run()
    finally:
        hw.close()  # BYE


def holds_from_log(log):
    """``(at_wake, at_send)`` per logged sample, as the loop measures them (independently of
    its code): the time since the command of the last fresh sample left, at the sample's
    wake-up, and for a fresh sample how long the previous fresh command was held until its
    own left (NaN for a stale one). The enable's 0 V leaves at time 0."""
    import numpy as np

    time = log["time"].to_numpy()
    done = time + log["compute"].to_numpy()
    fresh = log["fresh"].to_numpy() != 0
    at_wake = np.empty(len(log))
    at_send = np.full(len(log), np.nan)
    since = 0.0
    for i in range(len(log)):
        at_wake[i] = time[i] - since
        if fresh[i]:
            at_send[i] = done[i] - since
            since = done[i]
    return at_wake, at_send


def check_hold_policy(log, summary: dict, period: float) -> None:
    """What the overrun policy promises, from the log: no OVERRUN trip while every hold
    stays within ``period + max_late``, one as soon as a hold exceeds it (1e-9 s slack for
    the rounding of the logged times), and ``longest_hold`` at least the longest seen."""
    import numpy as np

    limit = period + (summary["max_late"] if summary["max_late"] is not None else np.inf)
    at_wake, at_send = holds_from_log(log)
    tripped = log["tripped"].to_numpy() != 0
    first = int(np.argmax(tripped)) if tripped.any() else len(log)
    wake, send = at_wake[: first + 1], np.nan_to_num(at_send[:first], nan=0.0)
    if summary["trip_reason"] == "OVERRUN":
        # tripped at this sample's wake-up, or when the previous sample's command left
        assert wake[-1] > limit - 1e-9 or (first > 0 and send[-1] > limit - 1e-9), (first, limit)
        assert (wake[:-1] <= limit + 1e-9).all() and (send[:-1] <= limit + 1e-9).all()
        assert "held" in summary["trip_message"] and "budget" in summary["trip_message"]
    else:
        assert (wake[:first] <= limit + 1e-9).all() and (send <= limit + 1e-9).all()
    if first:
        longest = max(wake[:first].max(), send.max() if len(send) else 0.0)
        assert summary["longest_hold"] >= longest - 1e-9
