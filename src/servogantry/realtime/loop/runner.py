"""The real-time loop: hardware -> controller -> supervisor -> hardware, once a period.

Each period ``T = 1 / rate`` the loop

1. waits for its release: with ``sync="hardware"`` (hardware that streams a
   sample a period, as a drive's sync event clocks a servo cycle) a blocking
   receive of the position packet after the one used last, whose arrival
   is the release; with ``sync="clock"`` the loop's own release time
   ``r_k = t0 + k T`` (sleep, then busy-wait the last ``spin`` seconds),
   then the newest packet is read;
2. runs the controller (the compiled kernel the simulator runs) on a
   *fresh* sample (its sample time later than any seen) with the reference
   ``ref[k]``, unless the supervisor has tripped or the position is not
   finite; with ``command_filters`` through the chain as the simulator does
   (:mod:`~servogantry.realtime.loop.kernels`);
3. passes the output through the safety supervisor, writes the result and
   logs the sample into a preallocated ring (a writer thread drains it).

A period without a fresh sample is *stale* (:mod:`~servogantry.realtime.loop.overrun`):
with ``sync="hardware"`` its deadline, the expected arrival plus one period,
passed without a new packet; with ``sync="clock"`` the read found none. The
controller is not stepped (never fed an old sample as new); the supervisor
is, with the last controller output (its watchdog and a trip's ramp to the
safe state go on), and its command is re-sent: while healthy the last
command. Stale periods are counted (``stale_samples``, the log's ``fresh``).
The first fresh sample after a gap (its sample time more than one period after
the last fresh one's) has the velocity estimator span the gap
(:func:`~servogantry.controllers.velocity.bridge_gap`), not one period.

Timing: with ``sync="hardware"`` the period a sample belongs to comes from
its sample time (:class:`~servogantry.realtime.loop.overrun.SampleSync`; a
sample of a period already run releases nothing), the expected arrival of a
period is the previous fresh release plus one period per period since, and
the *jitter* is the arrival (the loop's wake-up) minus it; a stale period has
no arrival, its jitter (the wake-up at the deadline minus the expected
arrival) is logged but left out of the statistics. With ``sync="clock"`` the
jitter is the wake-up lateness ``t_wake - r_k``. A *deadline miss* is a
sample whose command left after the next release. When the loop is more
than a period late it skips the releases already past (``skipped_ticks``),
without a catch-up burst: ``tick`` (the release index, which selects the
reference) jumps, ``seq`` never does. The loop trips ``OVERRUN`` (safe state
``"zero"``) when the command of the last fresh sample has been held longer
than one period plus ``max_late`` [s]: a late loop, skipped releases and
stale periods all hold it.

The loop ends after the last release, on a supervisor trip once the
command has reached the safe state (plus ``after_trip`` seconds of log), or
on SIGINT: the first Ctrl-C asks the supervisor for a stop
(``STOP_REQUESTED``, the configured safe state), a second one ends at once.
The hardware is disabled at the end in every case, and every logged sample
is written. While the loop runs it disables the cyclic garbage collector
and lowers the interpreter's thread switch interval; both are restored.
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
from servogantry.controllers.velocity import bridge_gap, gap_periods
from servogantry.models.base import ParameterError
from servogantry.realtime.hardware import HardwareInterface
from servogantry.realtime.loop.kernels import (
    CommandChain,
    control_sample,
    filtered_control_sample,
)
from servogantry.realtime.loop.log import LogSink, MemorySink, RingLog
from servogantry.realtime.loop.logfile import FLUSH_SECONDS, FileSink
from servogantry.realtime.loop.overrun import (
    HOLD_SLACK,
    STALE_POLICIES,
    SYNC_MODES,
    SampleSync,
    check_choice,
    check_loop_work,
    check_max_late,
    default_max_late,
    overrun_message,
)
from servogantry.realtime.loop.result import LoopResult, build_result
from servogantry.realtime.loop.writer import LogWriter
from servogantry.realtime.supervisor import STATE_LAYOUT, Supervisor, TripReason, supervisor_step
from servogantry.realtime.supervisor.kernel import supervisor_trip

_OVERRUN = int(TripReason.OVERRUN)
# supervisor state entries the loop reads every sample
_TRIPPED = STATE_LAYOUT.index("tripped")
_REASON = STATE_LAYOUT.index("reason")
_SAFE = STATE_LAYOUT.index("safe")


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
    max_late : float, optional
        Hold budget [s]: trip ``OVERRUN`` when the command computed from the
        last fresh sample has been held longer than ``1 / rate + max_late``;
        >= 0, ``inf``: never. Default ``DEFAULT_MAX_LATE_PERIODS`` periods.
    sync : {"clock", "hardware"}
        What releases a period: the loop's clock (default; the newest sample
        is read) or the hardware's samples (wall-clock hardware only, see
        the module docstring).
    stale : {"hold"}
        What a period without a fresh sample does (module docstring).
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
        command_filters=(),
        max_late: float | None = None,
        sync: str = "clock",
        stale: str = "hold",
    ) -> None:
        self.sync = check_choice(sync, SYNC_MODES, "sync")
        self.stale = check_choice(stale, STALE_POLICIES, "stale")
        if sync == "hardware" and not hardware.realtime:
            raise ParameterError(
                "realtime: sync = 'hardware' needs hardware that streams samples in wall-clock "
                f"time; {type(hardware).__name__} does not (give sync='clock')"
            )
        if max_late is not None:
            check_max_late(max_late)
        if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
            raise ParameterError(f"realtime: rate = {rate!r}: must be a finite number > 0 Hz")
        if not (math.isfinite(spin) and spin >= 0):
            raise ParameterError(f"realtime: spin = {spin!r}: must be >= 0 s")
        check_loop_work(rate, len(reference), not hardware.realtime and log is None)
        ref = np.ascontiguousarray(reference, dtype=np.float64)
        if ref.ndim != 2 or ref.shape[1] != 3 or ref.shape[0] < 1:
            raise ParameterError(f"realtime: reference must have shape (n, 3), got {ref.shape}")
        period = 1.0 / rate
        self.max_late = default_max_late(period) if max_late is None else float(max_late)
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
        self.overrun: str | None = None  # why OVERRUN tripped, with the numbers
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
        return build_result(self, stats)

    def _run(self, hw: HardwareInterface, realtime: bool, writer: LogWriter) -> dict:
        ref = self.reference
        n = ref.shape[0]
        T = self.period
        spin = self.spin
        clock = hw.clock
        wait = hw.wait_until
        read = hw.read_position
        write = hw.write_command
        sync = self.sync == "hardware"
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
        tick = seq = misses = skipped = stale_n = stale_run = 0
        hold_limit = T + self.max_late + HOLD_SLACK * T
        longest = 0.0
        last_ty = -math.inf
        uc = v = 0.0
        e_sq = 0.0
        e_max = 0.0
        e_n = 0
        end_at = math.inf
        first_wake = last_wake = math.nan
        hw.enable()
        t0 = clock() + (self.lead if realtime else 0.0)
        held_since = t0  # when the command of the last fresh sample left (the enable's 0 V)
        if sync:
            wait(t0, spin)
            release = SampleSync(hw, T, t0).release  # packets before t0 are not this run's
        while tick < n:
            if sync:  # released by the next sample's arrival, its tick from its sample time
                m, k, r, now, new = release(tick)
                skipped += min(k, n) - tick
                tick = k
                if k >= n:  # a sample past the last release
                    break
            else:
                r = t0 + tick * T
                wait(r, spin)
                now = clock()
                m = read()
                new = True
            y = m[0]
            ty = m[1]
            fresh = new and ty > last_ty
            row = ref[tick]
            t = now - t0
            held = now - held_since
            if held > longest:
                longest = held
            if ss[_TRIPPED] == 0.0:
                if held > hold_limit:
                    supervisor_trip(sp, ss, _OVERRUN, t)
                    self.overrun = overrun_message(held, T, self.max_late, stale_run)
                elif self._stop_requested:
                    sup.request_stop(t)
            if fresh and ty - last_ty > 1.5 * T:  # after a gap: its velocity not one period's
                bridge_gap(vp, vs, y, gap_periods(ty, last_ty, T))
            if not fresh:  # stale: the controller is not stepped, the last command held
                stale_n += 1
                stale_run += 1
                u = supervisor_step(sp, ss, t, y, ty, row[0], uc, m[4])
            elif custom:
                last_ty = ty
                uc = step(rt, y, tick * T, row) if ss[_TRIPPED] == 0.0 and isfinite(y) else 0.0
                u = supervisor_step(sp, ss, t, y, ty, row[0], uc, m[4])
                v = rt.velocity
            elif filtered:
                last_ty = ty
                u = filtered_control_sample(kind, cp, cs, wi, u_law, fp, fs, vp, vs, sig, sp, ss,
                                            y, tick * T, row, t, ty, out, m[4])  # fmt: skip
                uc = out[0]
                v = out[1]
            else:
                last_ty = ty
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
            if fresh:  # the previous command was held until this one left (logged: healthy)
                held = done - held_since
                if held > longest:
                    longest = held
                if held > hold_limit and ss[_TRIPPED] == 0.0:
                    supervisor_trip(sp, ss, _OVERRUN, done - t0)
                    self.overrun = overrun_message(held, T, self.max_late, stale_run)
                held_since = done
                stale_run = 0
            jitter[seq] = now - r if new else math.nan  # no arrival: out of the statistics
            compute[seq] = done - now
            if done > r + T:  # the command for release r left after the next release
                misses += 1
            if ss[_TRIPPED] == 0.0:
                if fresh and isfinite(e):
                    e_sq += e * e
                    e_n += 1
                    if abs(e) > e_max:
                        e_max = abs(e)
            elif end_at == math.inf and ss[_SAFE] != 0.0:  # safe state reached
                end_at = t + self.after_trip
            if seq == 0:
                first_wake = now
            last_wake = now
            seq += 1
            tick += 1
            if t >= end_at or self._abort:
                break
            late = done - (t0 + tick * T)
            if late > T and not sync:  # skip the releases already past: no catch-up burst
                j = min(int(late / T), n - tick)  # releases past the end are not run
                skipped += j
                tick += j
        span = last_wake - first_wake if seq > 1 else math.nan
        return {
            "samples": seq, "ticks": min(tick, n), "jitter": jitter[:seq],
            "compute": compute[:seq], "misses": misses, "skipped": skipped,
            "stale": stale_n, "longest_hold": longest,
            "rate_achieved": (seq - 1) / span if seq > 1 and span > 0 else math.nan,
            "rms": math.sqrt(e_sq / e_n) if e_n else math.nan,
            "e_max": float(e_max) if e_n else math.nan,
        }  # fmt: skip
