"""The fixed-rate real-time loop: hardware -> controller -> supervisor -> hardware.

Each period ``T = 1 / rate`` the loop

1. waits for the release time ``r_k = t0 + k T`` on the hardware's clock
   (sleep, then busy-wait the last ``spin`` seconds),
2. reads the newest position sample,
3. runs the controller (the compiled kernel the simulator runs) on it with
   the reference ``ref[k]``, unless the supervisor has tripped or the
   position is not finite; with ``command_filters`` through the chain as
   the simulator does (:mod:`~servogantry.realtime.loop.kernels`),
4. passes the controller's output through the safety supervisor and
   writes the result to the hardware,
5. logs the sample into a preallocated ring buffer (never blocking: a
   writer thread drains it to Parquet/CSV or memory).

Timing: the *jitter* of a sample is its wake-up lateness ``t_wake - r_k``;
a *deadline miss* is a sample whose command left after the next release
``r_(k+1)``. The overrun policy, on a miss:

- the last command is held (the hardware keeps it: zero-order hold); no
  command is sent for a release the loop missed;
- the releases already past are skipped (``skipped_ticks``) instead of
  bursting to catch up, so ``tick`` (the release index, which selects the
  reference) can jump while ``seq`` (the sample index) never does;
- a release is *missed* when no command left for it before the next
  release: a late sample, or a skipped release. After
  ``max_consecutive_misses`` consecutive missed releases (default
  :data:`DEFAULT_MAX_CONSECUTIVE_MISSES`; 0: never) the supervisor trips
  with ``OVERRUN`` (safe state ``"zero"``); fewer are counted, never fatal.

The loop ends after the last release, on a supervisor trip once the
command has reached the safe state (plus ``after_trip`` seconds of log), or
on SIGINT: the first Ctrl-C asks the supervisor for a stop
(``STOP_REQUESTED``, the configured safe state), a second one ends at once.
The hardware is disabled at the end in every case, and every logged sample
is written.

While the loop runs it disables the cyclic garbage collector and lowers the
interpreter's thread switch interval (so that the writer thread cannot hold
the GIL for long); both are restored afterwards.
"""

from __future__ import annotations

import gc
import math
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from servogantry.controllers.base import CUSTOM_KIND, CompiledController, ControllerRuntime
from servogantry.models.base import ParameterError
from servogantry.realtime.hardware import HardwareInterface
from servogantry.realtime.loop.kernels import (
    CommandChain,
    control_sample,
    filtered_control_sample,
)
from servogantry.realtime.loop.log import LOG_COLUMNS, LogSink, MemorySink, RingLog
from servogantry.realtime.loop.logfile import FLUSH_SECONDS, FileSink
from servogantry.realtime.loop.result import LoopResult, LoopStatus
from servogantry.realtime.loop.writer import LogWriter
from servogantry.realtime.supervisor import STATE_LAYOUT, Supervisor, TripReason, supervisor_step
from servogantry.realtime.supervisor.kernel import supervisor_trip
from servogantry.simulation.engine import check_work

#: Highest loop rate [Hz]: a period under 10 us is below what the loop (a
#: Python thread: read, compiled step, write, log) can hold on any machine.
MAX_RATE = 100_000.0

#: Consecutive missed releases that trip ``OVERRUN`` by default: 10 periods of the
#: last command held open loop (10 ms at 1 kHz), see docs/realtime.md.
DEFAULT_MAX_CONSECUTIVE_MISSES = 10
#: Largest ``max_consecutive_misses`` accepted.
MAX_CONSECUTIVE_MISSES = 1_000_000
_OVERRUN = int(TripReason.OVERRUN)

# supervisor state entries the loop reads every sample
_TRIPPED = STATE_LAYOUT.index("tripped")
_REASON = STATE_LAYOUT.index("reason")
_SAFE = STATE_LAYOUT.index("safe")


def check_loop_work(rate: float, n: int, in_memory: bool) -> None:
    """Refuse, before anything is allocated, a loop faster than :data:`MAX_RATE` or
    whose ``n`` samples (reference, jitter and compute time, and the log rows when
    held in memory) need more memory than ``work_limit("memory")`` (2 GiB)."""
    if not rate <= MAX_RATE:
        raise ParameterError(
            f"realtime: rate = {rate:.6g} Hz is beyond the limit of {MAX_RATE:g} Hz (a period "
            f"of {1e6 / MAX_RATE:g} us): the loop cannot be scheduled that fast"
        )
    check_work(f"realtime: {n / rate:.6g} s at {rate:.6g} Hz", samples=n,
               values=5 + (len(LOG_COLUMNS) if in_memory else 0),
               hint="give a shorter duration")  # fmt: skip


def _percentiles(x: np.ndarray) -> tuple[float, float, float]:
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    p50, p99 = np.percentile(x, [50.0, 99.0])
    return float(p50), float(p99), float(np.max(x))


class RealtimeLoop:
    """A controller and a supervisor run at a fixed rate against a hardware interface.

    Parameters
    ----------
    hardware : HardwareInterface
        The stage (opened by the caller; enabled and disabled here).
    controller : CompiledController or ControllerRuntime
        Compiled for the period ``1 / rate``.
    supervisor : Supervisor
        Built for the period ``1 / rate``.
    reference : ndarray, shape (n, 3)
        ``[yd, yd', yd'']`` [m, m/s, m/s^2] at the releases ``r_k``; ``n``
        releases are run.
    rate : float
        Loop rate [Hz]; > 0.
    log : str, Path, LogSink or None
        Where the rows go: a ``.parquet``/``.csv`` path, a sink, or None
        (discarded; the statistics are still computed). A simulated run
        defaults to memory.
    spin : float
        Busy-wait margin before each release [s]; >= 0.
    ring_capacity : int
        Rows of the log ring (65536: over a minute at 1 kHz of writer stall).
    after_trip : float
        Seconds of log kept after the safe state is reached [s]; >= 0.
    lead : float
        Delay from the start call to the first release [s] (wall-clock only).
    switch_interval : float
        Interpreter thread switch interval while running [s].
    metadata : dict, optional
        JSON-ready description stored in a Parquet log.
    max_consecutive_misses : int
        Trip ``OVERRUN`` after this many consecutive missed releases; 0: never
        (misses are only counted); 0 to 1 000 000.
    command_filters : sequence of Notch, LowPass or mappings
        Command filter chain on the controller's output (a scenario's
        ``command_filters``), discretised for ``1 / rate``, run as the
        simulator runs it; default none.
    """

    def __init__(
        self,
        hardware: HardwareInterface,
        controller: CompiledController | ControllerRuntime,
        supervisor: Supervisor,
        reference: np.ndarray,
        rate: float,
        log: str | Path | LogSink | None = None,
        spin: float = 2e-4,
        ring_capacity: int = 1 << 16,
        after_trip: float = 0.05,
        lead: float = 0.02,
        switch_interval: float = 5e-5,
        metadata: dict | None = None,
        max_consecutive_misses: int = DEFAULT_MAX_CONSECUTIVE_MISSES,
        command_filters=(),
    ) -> None:
        n_max = max_consecutive_misses
        if (
            isinstance(n_max, bool)
            or not isinstance(n_max, int | np.integer)
            or not (0 <= n_max <= MAX_CONSECUTIVE_MISSES)
        ):
            raise ParameterError(
                f"realtime: max_consecutive_misses = {n_max!r}: must be an integer in "
                f"0-{MAX_CONSECUTIVE_MISSES} (0: never trip on missed deadlines)"
            )
        self.max_consecutive_misses = int(n_max)
        if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
            raise ParameterError(f"realtime: rate = {rate!r}: must be a finite number > 0 Hz")
        if not (math.isfinite(spin) and spin >= 0):
            raise ParameterError(f"realtime: spin = {spin!r}: must be >= 0 s")
        check_loop_work(rate, len(reference), not hardware.realtime and log is None)
        ref = np.ascontiguousarray(reference, dtype=np.float64)
        if ref.ndim != 2 or ref.shape[1] != 3 or ref.shape[0] < 1:
            raise ParameterError(f"realtime: reference must have shape (n, 3), got {ref.shape}")
        period = 1.0 / rate
        if abs(supervisor.Ts - period) > 1e-9 * period:
            raise ParameterError(
                f"realtime: the supervisor was built for Ts = {supervisor.Ts!r} s, "
                f"the loop runs at T = {period!r} s"
            )
        self.hardware = hardware
        self.runtime = (controller if isinstance(controller, ControllerRuntime)
                        else controller.runtime())  # fmt: skip
        ts = float(self.runtime.compiled.velocity_params[2])
        if abs(ts - period) > 1e-9 * period:
            raise ParameterError(
                f"realtime: the controller was compiled for Ts = {ts!r} s, "
                f"the loop runs at T = {period!r} s"
            )
        self.supervisor = supervisor
        self.chain = CommandChain(command_filters, period, self.runtime.compiled, supervisor.u_max)
        self.reference = ref
        self.rate = float(rate)
        self.period = period
        self.spin = float(spin)
        self.after_trip = float(after_trip)
        self.lead = float(lead)
        self.switch_interval = float(switch_interval)
        self.metadata = metadata or {}
        n = ref.shape[0]
        if log is None:
            self.sink: LogSink = LogSink() if hardware.realtime else MemorySink()
        elif isinstance(log, LogSink):
            self.sink = log
        else:
            self.sink = FileSink(log, self.metadata)
        # a simulated run is not time-bound: hold every row so none can be dropped
        capacity = ring_capacity if hardware.realtime else max(ring_capacity, n)
        self.ring = RingLog(capacity)
        self._stop_requested = False
        self._abort = False
        self._warm_up()

    def stop(self) -> None:
        """Ask for a stop: the first call a supervised stop, the second an immediate end."""
        if self._stop_requested:
            self._abort = True
        self._stop_requested = True

    def _on_sigint(self, signum, frame) -> None:
        self.stop()

    def _warm_up(self) -> None:
        """Run the compiled kernels once, so that the first sample neither compiles nor loads."""
        rt = self.runtime
        c = rt.compiled
        scratch = Supervisor(self.supervisor.config, self.supervisor.Ts)
        out = np.zeros(2)
        ch = self.chain
        if c.kind == CUSTOM_KIND:
            (ch.custom_step if len(ch) else type(ch).plain_step)(rt, 0.0, 0.0, self.reference[0])
        elif len(ch):
            filtered_control_sample(c.kind, c.params, rt.state, ch.window_index, ch.u_law,
                                    ch.packed, ch.state, c.velocity_params, rt.velocity_state,
                                    rt.signals, scratch.params, scratch.state, 0.0, 0.0,
                                    self.reference[0], 0.0, 0.0, out, 0.0)  # fmt: skip
        else:
            control_sample(c.kind, c.params, rt.state, c.velocity_params, rt.velocity_state,
                           rt.signals, scratch.params, scratch.state, 0.0, 0.0,
                           self.reference[0], 0.0, 0.0, out, 0.0)  # fmt: skip
        scratch.step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        rt.reset()
        ch.reset()

    def run(self) -> LoopResult:
        """Run the loop (see the module docstring); returns the :class:`LoopResult`."""
        hw = self.hardware
        realtime = hw.realtime
        # a file log is made durable every FLUSH_SECONDS of samples (survives kill -9)
        durable = realtime and isinstance(self.sink, FileSink)
        flush_rows = max(1, int(FLUSH_SECONDS * self.rate)) if durable else 16384
        writer = LogWriter(self.ring, self.sink, flush_rows=flush_rows)
        self._kick_seconds = 0.5 * FLUSH_SECONDS if durable else 0.5
        writer.start()
        in_main = threading.current_thread() is threading.main_thread()
        old_handler = signal.signal(signal.SIGINT, self._on_sigint) if in_main else None
        old_switch = sys.getswitchinterval()
        gc_enabled = gc.isenabled()
        if realtime:
            sys.setswitchinterval(self.switch_interval)
            # no collector pause in the loop: the heap as it is set aside (gc.freeze, cheap),
            # not collected (gc.collect holds the GIL for a time that grows with the heap, and
            # the hardware's session is open: a large heap outlasted a stage's 1-s timeout)
            gc.freeze()
            gc.disable()
        try:
            stats = self._run(hw, realtime, writer)
        finally:
            try:
                hw.disable()
            finally:
                if realtime:
                    sys.setswitchinterval(old_switch)
                    gc.unfreeze()
                    if gc_enabled:
                        gc.enable()
                if in_main:
                    signal.signal(signal.SIGINT, old_handler)
                writer.close()
        return self._result(*stats)

    def _run(self, hw: HardwareInterface, realtime: bool, writer: LogWriter):
        ref = self.reference
        n = ref.shape[0]
        T = self.period
        spin = self.spin
        clock = hw.clock
        wait = hw.wait_until
        read = hw.read_position
        write = hw.write_command
        rt = self.runtime
        c = rt.compiled
        kind = c.kind
        custom = kind == CUSTOM_KIND
        cp, cs, vp, vs, sig = c.params, rt.state, c.velocity_params, rt.velocity_state, rt.signals
        chain = self.chain
        filtered = len(chain) > 0
        step = chain.custom_step if filtered else CommandChain.plain_step
        wi, u_law, fp, fs = chain.window_index, chain.u_law, chain.packed, chain.state
        sup = self.supervisor
        sp = sup.params
        ss = sup.state
        out = np.zeros(2)  # controller output [V], velocity estimate [m/s]
        ring = self.ring
        buf = ring.buffer
        cap = ring.capacity
        # kick the writer twice a second (a file log: twice per FLUSH_SECONDS), right
        # before the loop sleeps: each drain may cost a forced GIL switch
        chunk = max(1, min(cap // 4, int(round(self._kick_seconds * self.rate))))
        kick = writer.kick
        isfinite = math.isfinite
        jitter = np.empty(n)
        compute = np.empty(n)
        tick = seq = misses = skipped = streak = longest = 0
        n_trip = self.max_consecutive_misses or math.inf
        last_ty = -math.inf
        e_sq = 0.0
        e_max = 0.0
        e_n = 0
        end_at = math.inf
        last_tick = 0
        hw.enable()
        t0 = clock() + (self.lead if realtime else 0.0)
        while tick < n:
            r = t0 + tick * T
            wait(r, spin)
            now = clock()
            m = read()
            y = m[0]
            ty = m[1]
            fresh = 1.0 if ty > last_ty else 0.0
            if fresh:
                last_ty = ty
            row = ref[tick]
            t = now - t0
            if self._stop_requested and ss[_TRIPPED] == 0.0:
                sup.request_stop(t)
            if custom:
                uc = step(rt, y, tick * T, row) if ss[_TRIPPED] == 0.0 and isfinite(y) else 0.0
                u = supervisor_step(sp, ss, t, y, ty, row[0], uc, m[4])
                v = rt.velocity
            elif filtered:
                u = filtered_control_sample(kind, cp, cs, wi, u_law, fp, fs, vp, vs, sig, sp, ss,
                                            y, tick * T, row, t, ty, out, m[4])  # fmt: skip
                uc = out[0]
                v = out[1]
            else:
                u = control_sample(kind, cp, cs, vp, vs, sig, sp, ss, y, tick * T, row, t, ty,
                                   out, m[4])  # fmt: skip
                uc = out[0]
                v = out[1]
            write(u)
            done = clock()
            yd = row[0]
            e = y - yd
            h = ring.head
            if h - ring.tail < cap:
                buf[h % cap] = (seq, tick, t, now - r, done - now, y, ty, m[2], fresh, yd, row[1],
                                row[2], e, v, uc, u, m[4], ss[_TRIPPED], ss[_REASON])  # fmt: skip
                ring.head = h + 1
                if h + 1 - ring.tail >= chunk:
                    kick()
            else:
                ring.dropped += 1
            jitter[seq] = now - r
            compute[seq] = done - now
            if done > r + T:  # the command for release r left after the next release
                misses += 1
                streak += 1
            else:
                streak = 0
            if ss[_TRIPPED] == 0.0:
                if isfinite(e):
                    e_sq += e * e
                    e_n += 1
                    if abs(e) > e_max:
                        e_max = abs(e)
            elif end_at == math.inf and ss[_SAFE] != 0.0:  # safe state reached
                end_at = t + self.after_trip
            last_tick = tick
            seq += 1
            tick += 1
            if t >= end_at or self._abort:
                break
            late = done - (t0 + tick * T)
            if late > T:  # skip the releases already past: no catch-up burst
                j = min(int(late / T), n - tick)  # releases past the end are not run
                skipped += j
                tick += j
                streak += j  # each a release without a command: the last one is held
            if streak > longest:
                longest = streak
                if streak >= n_trip:
                    supervisor_trip(sp, ss, _OVERRUN, done - t0)
        first = jitter[0] if seq else math.nan
        span = (last_tick * T + jitter[seq - 1]) - first if seq > 1 else math.nan
        rate_achieved = (seq - 1) / span if seq > 1 and span > 0 else math.nan
        rms = math.sqrt(e_sq / e_n) if e_n else math.nan
        return (seq, min(tick, n), jitter[:seq], compute[:seq], misses, skipped, longest,
                float(rate_achieved), rms, float(e_max) if e_n else math.nan)  # fmt: skip

    def _result(self, samples, ticks, jitter, compute, misses, skipped, longest, rate_achieved,
                rms, e_max) -> LoopResult:  # fmt: skip
        status_sup = self.supervisor.status()
        if status_sup.tripped:
            stop = status_sup.reason == TripReason.STOP_REQUESTED
            status = LoopStatus.INTERRUPTED if stop else LoopStatus.TRIPPED
        elif self._abort:
            status = LoopStatus.INTERRUPTED
        else:
            status = LoopStatus.FINISHED
        j50, j99, jmax = _percentiles(jitter)
        c50, c99, cmax = _percentiles(compute)
        sink = self.sink
        return LoopResult(
            status=status,
            supervisor=status_sup,
            rate=self.rate,
            samples=samples,
            ticks=ticks,
            rate_achieved=rate_achieved,
            jitter_p50=j50,
            jitter_p99=j99,
            jitter_max=jmax,
            compute_p50=c50,
            compute_p99=c99,
            compute_max=cmax,
            deadline_misses=misses,
            skipped_ticks=skipped,
            longest_miss_streak=longest,
            max_consecutive_misses=self.max_consecutive_misses,
            log_dropped=self.ring.dropped,
            rms_error=rms,
            max_error=e_max,
            hardware=self.hardware.stats(),
            log=sink.frame() if isinstance(sink, MemorySink) else None,
            log_path=sink.path if isinstance(sink, FileSink) else None,
        )
