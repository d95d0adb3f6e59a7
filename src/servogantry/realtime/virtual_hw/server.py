"""The virtual stage in wall-clock time behind the UDP protocol."""

from __future__ import annotations

import contextlib
import heapq
import math
import select
import socket
import time

from servogantry.models.base import ParameterError
from servogantry.realtime import protocol as wire
from servogantry.realtime.faults import FaultInjector, FaultSchedule
from servogantry.realtime.virtual_hw.stage import (
    DEFAULT_COMMAND_TIMEOUT,
    VirtualStage,
    _check_timeout,
)

#: Default session timeout [s]: a client silent for this long loses its session.
DEFAULT_SESSION_TIMEOUT = 1.0


#: The REFUSE_MODE message, by whether the server is in lockstep.
_MODE_MISMATCH = {
    True: "lockstep: this virtual-hw advances one sample per command and waits for COMMAND "
    "with the LOCKSTEP flag (the runner's --lockstep)",
    False: "not in lockstep: this virtual-hw samples on its own clock; start it with "
    "--lockstep to advance one sample per command",
}


class VirtualHardwareServer:
    """The UDP virtual hardware (``servogantry virtual-hw``), one client session at a time.

    Each session (a HELLO from a new address while none is active) starts
    from the stage's initial state: the stage, the server's clock, the fault
    clock and the position ``seq`` are reset. Another client is refused
    (REFUSE packet) while the session is active; the session ends on BYE or
    after ``session_timeout`` of silence from its client.

    Parameters
    ----------
    stage : VirtualStage
        The simulated stage; its time is the server's clock (seconds since
        the current session started, or since the server was created).
    host : str
        Address to bind (default the loopback ``127.0.0.1``).
    port : int
        UDP port; 0 picks a free one (see ``address``).
    rate : float
        Encoder sample (and position packet) rate [Hz]; > 0.
    faults : FaultSchedule, optional
        Faults; the fault clock starts at the first command with ENABLE.
    command_timeout : float
        Drive-side watchdog [s]: the amplifier switches off when no command
        has arrived for this long (the next command switches it on again);
        0 disables it.
    session_timeout : float
        A session ends when its client has sent nothing for this long [s];
        > 0 (default 1 s).
    lockstep : bool
        No sample clock (``protocol.FLAG_LOCKSTEP``): the HELLO is answered by
        position 0 at ``t = 0``, command ``seq`` k by position k + 1, the stage
        integrated over ``[k T, (k + 1) T]`` with the command held (``T =
        1 / rate``); the fault clock is the sample time. ``loss`` and
        ``delay`` faults (the network's) are refused.
    """

    def __init__(
        self,
        stage: VirtualStage,
        host: str = "127.0.0.1",
        port: int = 0,
        rate: float = 2000.0,
        faults: FaultSchedule | None = None,
        command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
        session_timeout: float = DEFAULT_SESSION_TIMEOUT,
        lockstep: bool = False,
    ) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ParameterError(f"virtual-hw: rate = {rate!r}: must be a finite number > 0 Hz")
        if not (math.isfinite(session_timeout) and session_timeout > 0):
            raise ParameterError(
                f"virtual-hw: session_timeout = {session_timeout!r}: must be a finite number > 0 s"
            )
        self.session_timeout = float(session_timeout)
        self.stage = stage
        self.rate = float(rate)
        self.command_timeout = _check_timeout(command_timeout)
        self.schedule = faults or FaultSchedule()
        self.lockstep = bool(lockstep)
        network = sorted({f.kind for f in self.schedule.faults} & {"loss", "delay"})
        if self.lockstep and network:
            raise ParameterError(
                f"virtual-hw --lockstep: {', '.join(network)} faults delay or drop packets, "
                "which lockstep takes out of the loop (one answer per command)"
            )
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, int(port)))
        except OSError as err:
            self._sock.close()
            raise ParameterError(f"virtual-hw: cannot bind udp://{host}:{port} ({err})") from None
        self._sock.setblocking(False)
        self.address: tuple[str, int] = self._sock.getsockname()
        self._stop = False
        self._client = None
        self._heard = -math.inf  # perf_counter of the session client's last packet
        self._rx = bytearray(2048)
        self.counts = {"samples": 0, "positions_sent": 0, "commands_received": 0,
                       "commands_out_of_order": 0, "packets_malformed": 0, "clients": 0,
                       "clients_refused": 0, "packets_wrong_version": 0, "sessions_expired": 0,
                       "watchdog_trips": 0, "positions_resent": 0}  # fmt: skip
        self._reset()

    def _reset(self) -> None:
        """A fresh session: the stage's initial state, clock, faults and ``seq`` from zero."""
        self._origin = time.perf_counter()
        self.stage.reset()
        self.faults = FaultInjector(self.schedule)
        self._enabled = False
        self._t_enable: float | None = None
        self._last_command = -math.inf
        self._last_cmd_seq = -1
        self._seq = 0
        self._pending: list[tuple[float, int, bytes]] = []
        self._next_sample = 0.0
        self._last_position = b""
        self._new_session = True

    def now(self) -> float:
        """The server's clock [s]."""
        return time.perf_counter() - self._origin

    def stop(self) -> None:
        """Ask :meth:`serve` to return (safe from a signal handler)."""
        self._stop = True

    def _fault_time(self, t: float) -> float:
        return t - self._t_enable if self._t_enable is not None else -math.inf

    def _send(self, packet: bytes) -> None:
        if self._client is None:
            return
        try:
            self._sock.sendto(packet, self._client)
            self.counts["positions_sent"] += 1
        except OSError:
            pass

    def _refuse(self, addr, code: int, message: str) -> None:
        with contextlib.suppress(OSError):
            self._sock.sendto(wire.encode_refuse(code, message), addr)

    def _admit(self, addr, hello: bool) -> bool:
        """Whether a packet from ``addr`` belongs to the session (a HELLO may start one)."""
        wall = time.perf_counter()
        if addr == self._client:
            self._heard = wall
            return True
        if self._client is not None:
            silent = wall - self._heard
            host, port = self._client[:2]
            self.counts["clients_refused"] += 1
            self._refuse(addr, wire.REFUSE_BUSY,
                         f"busy: another client (udp://{host}:{port}) holds the session, heard "
                         f"{silent:.2f} s ago; a session ends on BYE or after "
                         f"{self.session_timeout:g} s of silence")  # fmt: skip
            return False
        if not hello:
            ends = f"a session ends on BYE or after {self.session_timeout:g} s of silence"
            self._refuse(addr, wire.REFUSE_BUSY, f"no session: send HELLO first ({ends})")
            return False
        self._reset()
        self._client = addr
        self._heard = wall
        self.counts["clients"] += 1
        return True

    def _end_session(self) -> None:
        self._client = None
        self._enabled = False
        if not self.lockstep:  # in lockstep the stage's time is the samples'
            self.stage.advance(self.now())
        self.stage.apply(0.0)

    def _drain(self, exit_on_bye: bool) -> None:
        buf = self._rx
        while True:
            try:
                n, addr = self._sock.recvfrom_into(buf)
            except BlockingIOError:
                return
            except OSError:
                return
            data = memoryview(buf)[:n]
            try:
                fields = wire.decode(data)
            except wire.ProtocolError:
                self.counts["packets_malformed"] += 1
                version = wire.peek_version(data)
                if version is not None and version != wire.VERSION:
                    self.counts["packets_wrong_version"] += 1
                    why = (f"protocol version {version} not supported: this virtual-hw "
                           f"speaks version {wire.VERSION}")  # fmt: skip
                    self._refuse(addr, wire.REFUSE_VERSION, why)
                continue
            kind = fields[0]
            if kind == wire.HELLO:
                self._admit(addr, hello=True)
            elif kind == wire.BYE:
                if addr == self._client:
                    self._end_session()
                    if exit_on_bye:
                        self._stop = True
            elif kind == wire.COMMAND and self._admit(addr, hello=False):
                if bool(fields[4] & wire.FLAG_LOCKSTEP) != self.lockstep:
                    self.counts["packets_malformed"] += 1
                    self._refuse(addr, wire.REFUSE_MODE, _MODE_MISMATCH[self.lockstep])
                elif self.lockstep:
                    self._lockstep_command(*fields[1:])
                else:
                    self._command(*fields[1:])

    def _lockstep_command(self, seq: int, t_send: float, u: float, flags: int) -> None:
        """Command ``seq`` k applied at ``k T``, answered by position k + 1 (see the class)."""
        period = 1.0 / self.rate
        if seq + 1 == self._seq:
            t, t1 = seq * period, self._seq * period
            self._watchdog(t)
            self._command(seq, t_send, u, flags, t)
            self.stage.advance_period(period, t1)  # exactly one period (t1 - t is rounded)
            self._sample(t1)
        elif seq + 2 == self._seq:  # its answer was lost: the same answer again
            self._send(self._last_position)
            self.counts["positions_resent"] += 1
        else:
            self.counts["commands_out_of_order"] += 1

    def _watchdog(self, t: float) -> None:
        """The drive's watchdog at time ``t``: off when no command came for too long."""
        t_off = self._last_command + self.command_timeout
        if self._enabled and self.command_timeout > 0 and t_off < t:
            self.stage.advance(t_off)
            self.stage.apply(0.0)
            self._enabled = False
            self.counts["watchdog_trips"] += 1

    def _command(self, seq: int, t_send: float, u: float, flags: int,
                 t: float | None = None) -> None:  # fmt: skip
        if seq <= self._last_cmd_seq:
            self.counts["commands_out_of_order"] += 1
            return
        self._last_cmd_seq = seq
        self.counts["commands_received"] += 1
        t = self.now() if t is None else t
        enable = bool(flags & wire.FLAG_ENABLED)
        if enable and self._t_enable is None:
            self._t_enable = t
        tf = self._fault_time(t)
        if self.faults.command_lost(tf):
            return
        self._last_command = t
        self.stage.advance(t)
        self._enabled = enable
        self.stage.apply(self.faults.applied_command(tf, u) if enable else 0.0)

    def _sample(self, t: float) -> None:
        stage = self.stage
        stage.advance(t)
        tf = self._fault_time(t)
        t_sample, y = self.faults.sensor(tf, t, stage.measure())
        self.counts["samples"] += 1
        if self._client is None:
            return
        latency = self.faults.position_latency(tf)
        flags = (wire.FLAG_ENABLED if self._enabled else 0) | (
            wire.FLAG_LOCKSTEP if self.lockstep else 0
        )
        packet = wire.encode_position(self._seq, t_sample, y, stage.u_applied, flags)
        self._last_position = packet
        self._seq += 1
        if latency is None:
            return
        if latency > 0.0:
            heapq.heappush(self._pending, (t + latency, self._seq, packet))
        else:
            self._send(packet)

    def serve(self, duration: float | None = None, exit_on_bye: bool = False) -> dict:
        """Run until :meth:`stop`, ``duration`` or (with ``exit_on_bye``) a client's BYE.

        Parameters
        ----------
        duration : float, optional
            Return after this many seconds [s] (wall clock, from this call).
        exit_on_bye : bool
            Return when the client says BYE.

        Returns
        -------
        dict
            Counters: samples, packets sent, commands received, fault effects.
        """
        period = 1.0 / self.rate
        sock = self._sock
        end = time.perf_counter() + duration if duration is not None else math.inf
        self._next_sample = self.now()
        if self.lockstep:
            return self._serve_lockstep(end, exit_on_bye)
        while not self._stop:
            if time.perf_counter() >= end:
                break
            now = self.now()
            next_sample = self._next_sample
            wake = min(next_sample, self._pending[0][0]) if self._pending else next_sample
            timeout = min(wake - now, self.session_timeout)
            if timeout > 0.0:
                select.select([sock], [], [], timeout)
            self._drain(exit_on_bye)  # may start a session: the clock restarts at zero
            if (
                self._client is not None
                and time.perf_counter() - self._heard > self.session_timeout
            ):
                self._end_session()  # the client went silent (killed, unplugged)
                self.counts["sessions_expired"] += 1
            now = self.now()
            self._watchdog(now)
            while self._pending and self._pending[0][0] <= now:
                self._send(heapq.heappop(self._pending)[2])
            if now >= self._next_sample:
                self._sample(now)
                self._next_sample += period
                if self._next_sample < now - period:  # stalled: no burst of catch-up samples
                    self._next_sample = now + period
        return self.stats()

    def _serve_lockstep(self, end: float, exit_on_bye: bool) -> dict:
        """:meth:`serve` in lockstep: no sample clock, answers only (see the class)."""
        self._new_session = False
        while not self._stop and time.perf_counter() < end:
            select.select([self._sock], [], [], min(0.1, max(end - time.perf_counter(), 0.0)))
            self._drain(exit_on_bye)
            if self._new_session and self._client is not None:
                self._new_session = False
                self._sample(0.0)  # the session's first sample: the initial state
            elif (
                self._client is not None
                and time.perf_counter() - self._heard > self.session_timeout
            ):
                self._end_session()
                self.counts["sessions_expired"] += 1
        return self.stats()

    def stats(self) -> dict:
        """Counters of the server and of the injected faults."""
        return {**self.counts, **self.faults.counts, "rhs_evaluations": self.stage.evaluations}

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()
