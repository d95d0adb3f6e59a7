"""The loop's log: its columns, the ring of rows and the sinks.

The loop writes one row per sample (:data:`LOG_COLUMNS`, SI units) into a
preallocated :class:`RingLog`, never blocking; the writer thread
(:mod:`~servogantry.realtime.loop.writer`) drains it into a :class:`LogSink`:
memory (:class:`MemorySink`) or a Parquet/CSV file
(:class:`~servogantry.realtime.loop.logfile.FileSink`, crash-safe).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError

#: Columns of the loop log, one row per sample, SI units.
LOG_COLUMNS: tuple[str, ...] = (
    "seq",  # sample index, 0, 1, 2, ... without gaps [-]
    "tick",  # release index k of r_k = t0 + k T (jumps over skipped releases) [-]
    "time",  # wake-up time t_wake - t0 [s]
    "jitter",  # t_wake - r_k [s]
    "compute",  # from wake-up to the command sent [s]
    "position",  # measured position used [m]
    "sample_time",  # the hardware's timestamp of that position [s]
    "hw_seq",  # the hardware's sequence number of that position [-]
    "fresh",  # 1 if the sample is newer than the previous one [-]
    "reference",  # yd [m]
    "reference_velocity",  # yd' [m/s]
    "reference_acceleration",  # yd'' [m/s^2]
    "error",  # position - reference [m]
    "velocity_estimate",  # controller's velocity estimate [m/s]
    "controller_command",  # controller output (0 while tripped) [V]
    "command",  # command sent, after the supervisor [V]
    "applied_command",  # command the amplifier reports applying (NaN: not reported) [V]
    "tripped",  # 1 once the supervisor has tripped [-]
    "trip_reason",  # TripReason code [-]
)
INT_COLUMNS = frozenset({"seq", "tick", "hw_seq", "fresh", "tripped", "trip_reason"})
_N_COLUMNS = len(LOG_COLUMNS)


class RingLog:
    """Preallocated single-producer ring of log rows.

    The loop writes row ``head % capacity`` and then advances ``head``; the
    writer copies rows ``[tail, head)`` and then advances ``tail``. A row
    that finds the ring full is dropped and counted (a gap in ``seq``), so
    the loop never waits for the writer.

    Parameters
    ----------
    capacity : int
        Rows; >= 1.
    columns : int
        Values per row.
    """

    def __init__(self, capacity: int, columns: int = _N_COLUMNS) -> None:
        if capacity < 1:
            raise ParameterError(f"RingLog: capacity = {capacity!r}: must be >= 1")
        self.capacity = int(capacity)
        self.buffer = np.zeros((self.capacity, columns))
        self.head = 0
        self.tail = 0
        self.dropped = 0

    def push(self, row) -> bool:
        """Append one row (a sequence of floats); False (and counted) if full.

        Parameters
        ----------
        row : sequence of float
            One value per column.
        """
        h = self.head
        if h - self.tail >= self.capacity:
            self.dropped += 1
            return False
        self.buffer[h % self.capacity] = row
        self.head = h + 1
        return True

    def take(self, max_rows: int) -> np.ndarray | None:
        """Copy out and release up to ``max_rows`` of the oldest rows (None if empty).

        Parameters
        ----------
        max_rows : int
            Largest block returned.
        """
        tail = self.tail
        m = min(self.head - tail, max_rows)
        if m <= 0:
            return None
        i = tail % self.capacity
        j = i + m
        if j <= self.capacity:
            block = self.buffer[i:j].copy()
        else:
            block = np.concatenate((self.buffer[i:], self.buffer[: j - self.capacity]))
        self.tail = tail + m
        return block


class LogSink:
    """Where the writer thread puts the drained rows (base: discards them)."""

    def write(self, block: np.ndarray) -> None:
        """Store one block of rows, shape (m, len(LOG_COLUMNS)).

        Parameters
        ----------
        block : ndarray
            Rows in ``LOG_COLUMNS`` order.
        """

    def close(self) -> None:
        """Finish (flush files)."""


class MemorySink(LogSink):
    """Keeps the rows in memory (:meth:`frame`)."""

    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []

    def write(self, block: np.ndarray) -> None:
        """Keep ``block``.

        Parameters
        ----------
        block : ndarray
            Rows in ``LOG_COLUMNS`` order.
        """
        self.blocks.append(block)

    def frame(self) -> pd.DataFrame:
        """All rows as a DataFrame with ``LOG_COLUMNS`` (integer columns as int64)."""
        data = np.concatenate(self.blocks) if self.blocks else np.zeros((0, _N_COLUMNS))
        frame = pd.DataFrame(data, columns=list(LOG_COLUMNS))
        return frame.astype({c: "int64" for c in INT_COLUMNS})
