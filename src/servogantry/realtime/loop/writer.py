"""The log writer: a thread that drains the ring into a sink."""

from __future__ import annotations

import threading

import numpy as np

from servogantry.realtime.loop.log import LogSink, RingLog


class LogWriter(threading.Thread):
    """Drains a :class:`RingLog` into a :class:`LogSink` from its own thread.

    The loop calls :meth:`kick` once ``chunk`` rows are waiting, just before
    it goes to sleep until its next release, so the drain (a short copy
    under the GIL) runs while the loop sleeps; the sink receives blocks of
    about ``flush_rows`` rows (pyarrow writes them without the GIL). Without
    kicks the writer drains every ``period`` seconds.

    Parameters
    ----------
    ring : RingLog
        The loop's ring.
    sink : LogSink
        Destination.
    flush_rows : int
        Rows gathered before a write to the sink; >= 1.
    period : float
        Longest time between drains without a kick [s].
    """

    def __init__(self, ring: RingLog, sink: LogSink, flush_rows: int = 16384,
                 period: float = 1.0) -> None:  # fmt: skip
        super().__init__(name="servogantry-log-writer", daemon=True)
        self.ring = ring
        self.sink = sink
        self.flush_rows = max(1, int(flush_rows))
        self.period = period
        self._kick = threading.Event()
        self._done = False
        self._blocks: list[np.ndarray] = []
        self._gathered = 0
        self.error: BaseException | None = None

    def kick(self) -> None:
        """Wake the writer (called by the loop)."""
        self._kick.set()

    def run(self) -> None:
        try:
            while not self._done:
                self._kick.wait(self.period)
                self._kick.clear()
                self._drain()
                if self._gathered >= self.flush_rows:
                    self._flush()
            self._drain()
            self._flush()
        except BaseException as err:  # reported by close(); the loop must not die of it
            self.error = err
        finally:
            try:
                self.sink.close()
            except BaseException as err:
                self.error = self.error or err

    def _drain(self) -> None:
        block = self.ring.take(self.ring.capacity)
        if block is not None:
            self._blocks.append(block)
            self._gathered += block.shape[0]

    def _flush(self) -> None:
        if not self._blocks:
            return
        block = self._blocks[0] if len(self._blocks) == 1 else np.concatenate(self._blocks)
        self._blocks = []
        self._gathered = 0
        self.sink.write(block)

    def close(self) -> None:
        """Drain what is left, close the sink and join; re-raise a writer error."""
        self._done = True
        self._kick.set()
        self.join()
        if self.error is not None:
            raise self.error
