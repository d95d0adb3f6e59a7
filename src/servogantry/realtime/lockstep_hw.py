"""UDP hardware in lockstep (``servogantry realtime --lockstep``): one sample per packet.

Against hardware in lockstep (``servogantry virtual-hw --lockstep``,
``protocol.FLAG_LOCKSTEP``) the loop's clock is the sample time: position k
is sample k at ``k T``; :meth:`LockstepUdpHardware.wait_until` waits for the
position of the release, whatever the wall clock, and each command carries
the index of the position it was computed from. The real-time loop then runs
the sampled-data loop of :func:`servogantry.simulate` sample by sample
(docs/runner.md, Lockstep hardware-in-the-loop).
"""

from __future__ import annotations

import select
import time

from servogantry.realtime import protocol as wire
from servogantry.realtime.hardware import HardwareError, Measurement, UdpHardware

#: Seconds between two sendings of an unanswered command (UDP may lose it or its answer).
RESEND_INTERVAL = 0.05


class LockstepUdpHardware(UdpHardware):
    """:class:`UdpHardware` in lockstep: its clock is the sample time ``seq T``.

    Parameters
    ----------
    host : str
        The hardware's host and port, as for :class:`UdpHardware`.
    port : int
        See ``host``.
    period : float
        The sample period ``T`` [s] of the hardware (its ``--rate``: ``1 / T``).
    connect_timeout : float
        How long :meth:`open` waits for the first position packet, and
        :meth:`wait_until` for each next one [s]; > 0.
    """

    realtime = False  # the loop's releases are samples, not wall-clock instants
    lockstep = True

    def __init__(self, host: str, port: int, period: float, connect_timeout: float = 3.0) -> None:
        super().__init__(host, port, connect_timeout=connect_timeout)
        self.period = float(period)
        self.resent = 0
        self._command = b""

    def clock(self) -> float:
        """The sample time of the newest position packet [s] (``seq T``)."""
        return self._last.seq * self.period

    def wait_until(self, t: float, spin: float = 0.0) -> None:
        """Wait for the position of sample time ``t`` [s] (the command before it is sent
        again every :data:`RESEND_INTERVAL`).

        Raises
        ------
        HardwareError
            No such position within ``connect_timeout``, or the hardware refused.
        """
        k = round(t / self.period)
        now = time.perf_counter()
        deadline, resend = now + self.connect_timeout, now + RESEND_INTERVAL
        while self._last.seq < k:
            if self.refusal is not None or now > deadline:
                why = f": {self.refusal}" if self.refusal else ""
                raise HardwareError(
                    f"--lockstep: no position packet {k} from {self.url} within "
                    f"{self.connect_timeout:g} s{why}"
                )
            if now >= resend and self._command:
                self._send(self._command)
                self.resent += 1
                resend = now + RESEND_INTERVAL
            select.select([self._sock], [], [], 0.01)
            self.read_position()
            now = time.perf_counter()

    def read_position(self) -> Measurement:
        """:meth:`UdpHardware.read_position` without counting waits as stale reads."""
        stale = self.stale_reads
        m = super().read_position()
        self.stale_reads = stale
        return m

    def write_command(self, u: float) -> None:
        """Send the COMMAND of the newest position (its ``seq``, ``FLAG_LOCKSTEP``).

        Parameters
        ----------
        u : float
            Command [V].
        """
        self._cmd_seq = max(self._cmd_seq, self._last.seq)
        self._command = wire.encode_command(self._cmd_seq, time.perf_counter(), u, self._flags)
        self._send(self._command)
        self._cmd_seq += 1

    def enable(self) -> None:
        """Amplifier on; no command (each one advances the hardware a sample)."""
        self._reset_counters()
        self._first_seq = self._last.seq  # position 0 is sample 0's
        self.received = 1
        self.resent = 0
        self._flags = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP

    def disable(self) -> None:
        """Amplifier off (three commands, each advancing the hardware a sample)."""
        if self._sock is None:
            return
        self._flags = wire.FLAG_LOCKSTEP
        for _ in range(3):
            self.write_command(0.0)

    def stats(self) -> dict:
        """:meth:`UdpHardware.stats` and ``commands_resent``."""
        return {**super().stats(), "commands_resent": self.resent}
