"""The fixed-rate real-time loop and its non-blocking log.

- :mod:`~servogantry.realtime.loop.runner`: :class:`RealtimeLoop`, the loop
  itself (releases, stale periods, deadline misses, stopping);
- :mod:`~servogantry.realtime.loop.overrun`: its timing policy (``sync``,
  ``stale``, the hold budget ``max_late``) and the ``OVERRUN`` message;
- :mod:`~servogantry.realtime.loop.kernels`: its compiled per-sample steps
  ``control_sample`` and ``filtered_control_sample`` (with a scenario's
  command filter chain, :class:`CommandChain`);
- :mod:`~servogantry.realtime.loop.result`: :class:`LoopResult` and
  :class:`LoopStatus`, what a run did (jitter statistics, summary);
- :mod:`~servogantry.realtime.loop.log`: the log's columns, the preallocated
  ring of rows and the sinks (memory);
- :mod:`~servogantry.realtime.loop.logfile`: the crash-safe Parquet/CSV log
  file, :func:`read_log` and :func:`recover_log`;
- :mod:`~servogantry.realtime.loop.writer`: the thread that drains the ring
  into a sink.
"""

from servogantry.realtime.loop.kernels import (
    CommandChain,
    control_sample,
    filtered_control_sample,
)
from servogantry.realtime.loop.log import (
    INT_COLUMNS,
    LOG_COLUMNS,
    LogSink,
    MemorySink,
    RingLog,
)
from servogantry.realtime.loop.logfile import FLUSH_SECONDS, FileSink, read_log, recover_log
from servogantry.realtime.loop.overrun import (
    DEFAULT_MAX_LATE_PERIODS,
    MAX_RATE,
    STALE_POLICIES,
    SYNC_MODES,
    check_loop_work,
)
from servogantry.realtime.loop.result import LoopResult, LoopStatus
from servogantry.realtime.loop.runner import RealtimeLoop
from servogantry.realtime.loop.writer import LogWriter

__all__ = [
    "DEFAULT_MAX_LATE_PERIODS",
    "FLUSH_SECONDS",
    "INT_COLUMNS",
    "LOG_COLUMNS",
    "MAX_RATE",
    "STALE_POLICIES",
    "SYNC_MODES",
    "CommandChain",
    "FileSink",
    "LogSink",
    "LogWriter",
    "LoopResult",
    "LoopStatus",
    "MemorySink",
    "RealtimeLoop",
    "RingLog",
    "check_loop_work",
    "control_sample",
    "filtered_control_sample",
    "read_log",
    "recover_log",
]
