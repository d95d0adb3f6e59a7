"""The real-time log survives a crash (docs/realtime.md, "The log survives a crash").

Spec: a file log is appended and fsync'ed at least every FLUSH_SECONDS of
samples, so after ``kill -9`` of ``servogantry realtime`` every row up to the
last flushed block can be read back (``read_log``), consecutive from seq 0;
a Parquet log's journal is turned into the Parquet file by ``recover_log``
(``servogantry recover-log LOG``); a CSV log cut mid-line loses that line only.
"""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pandas as pd
import pytest
from rt_helpers import CLI, LOOPBACK, Process

from servogantry.realtime import LOG_COLUMNS
from servogantry.realtime.loop import FileSink, read_log, recover_log
from servogantry.realtime.loop.logfile import journal_path

# a stage held at rest by a slow PID, with limits a loaded machine cannot reach: the loop
# is still running when it is killed
KILL_SCENARIO = """\
name: kill-hold
duration: 60.0
trajectory: {kind: hold}
gains: {pid: {bandwidth_hz: 10.0}}
supervisor:
  following_error_max: 1.0e-2
  stale_timeout: 1.0
"""


def _rows(start: int, n: int) -> np.ndarray:
    rows = np.zeros((n, len(LOG_COLUMNS)))
    rows[:, 0] = np.arange(start, start + n)
    rows[:, LOG_COLUMNS.index("command")] = 0.5 * rows[:, 0]
    return rows


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_sink_rows_are_readable_without_close(tmp_path, suffix):
    path = tmp_path / f"log{suffix}"
    sink = FileSink(path, {"scenario": "x"})
    sink.write(_rows(0, 100))
    sink.write(_rows(100, 50))
    stream = journal_path(path) if suffix == ".parquet" else path
    with open(stream, "ab") as f:  # a kill in the middle of the next write
        f.write(b"1" * 7 if suffix == ".parquet" else b"150,0,0.25")
    frame = read_log(path)  # never closed: a crash
    np.testing.assert_array_equal(frame["seq"], np.arange(150))
    np.testing.assert_array_equal(frame["command"], 0.5 * np.arange(150))
    assert frame["seq"].dtype == np.int64 and list(frame.columns) == list(LOG_COLUMNS)
    if suffix == ".parquet":
        assert not path.exists()
        assert recover_log(path) == 150
        assert not journal_path(path).exists()
        pd.testing.assert_frame_equal(pd.read_parquet(path), frame)


def test_an_old_log_is_not_mistaken_for_a_crashed_run(tmp_path):
    path = tmp_path / "log.parquet"
    old = FileSink(path)
    old.write(_rows(0, 10))
    old.close()
    FileSink(path).write(_rows(0, 3))  # the new run, killed
    assert len(read_log(path)) == 3


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_kill_9_keeps_every_flushed_row(virtual_hw, tmp_path, suffix):
    scenario = tmp_path / "kill.yaml"
    scenario.write_text(KILL_SCENARIO)
    _hw, port = virtual_hw("--scenario", str(scenario), "--command-timeout", "0")
    log = tmp_path / f"run{suffix}"
    stream = journal_path(log) if suffix == ".parquet" else log
    # the subject is the log of a killed run: a stall of the busy machine must not end the
    # run first (the overrun policy's trip is tested in test_realtime_degrade.py)
    rt = Process(["realtime", str(scenario), "--hw", f"udp://{LOOPBACK}:{port}", "--rate",
                  "1000", "--log", str(log), "--max-late", "inf"])  # fmt: skip
    try:
        rt.wait_for("running kill-hold", stream="err")
        header = stream.stat().st_size
        deadline = time.monotonic() + 60
        while stream.stat().st_size == header:  # the first block is flushed
            assert rt.popen.poll() is None, rt.stdout + rt.stderr
            assert time.monotonic() < deadline, "no block flushed in 60 s"
            time.sleep(0.01)
        time.sleep(1.0)
        rt.popen.send_signal(signal.SIGKILL)
        assert rt.finish(timeout=30) == -signal.SIGKILL
    finally:
        rt.stop()
    frame = read_log(log)
    assert len(frame) > 0
    np.testing.assert_array_equal(frame["seq"], np.arange(len(frame)))  # from 0, no gap
    assert np.all(np.diff(frame["time"]) > 0)
    assert np.isfinite(frame["position"]).all()
    if suffix == ".parquet":
        done = subprocess.run([*CLI, "recover-log", str(log)], capture_output=True, text=True,
                              timeout=120)  # fmt: skip
        assert done.returncode == 0, done.stdout + done.stderr
        assert f"{len(frame)} rows, seq 0..{len(frame) - 1}" in done.stdout
        pd.testing.assert_frame_equal(pd.read_parquet(log), frame)
