"""The loop's log: the ring never blocks, the writer streams every row to the file."""

from __future__ import annotations

import json
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from servogantry.models.base import ParameterError
from servogantry.realtime import LOG_COLUMNS
from servogantry.realtime.loop import FileSink, LogWriter, RingLog

# --- ring buffer and writer ---------------------------------------------------------------------


def test_ring_wraps_and_drops_instead_of_blocking():
    ring = RingLog(4, columns=2)
    for i in range(3):
        assert ring.push((i, 10 * i))
    np.testing.assert_array_equal(ring.take(2), [[0, 0], [1, 10]])
    for i in range(3, 6):
        assert ring.push((i, 10 * i))  # wraps around the end
    assert not ring.push((6, 60))  # full: dropped and counted, never waits
    assert ring.dropped == 1
    np.testing.assert_array_equal(ring.take(10)[:, 0], [2, 3, 4, 5])
    assert ring.take(10) is None


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_writer_streams_every_row_to_the_file(tmp_path, suffix):
    ring = RingLog(1000)
    path = tmp_path / f"log{suffix}"
    writer = LogWriter(ring, FileSink(path, {"scenario": "x"}), flush_rows=100, period=0.01)
    writer.start()
    n = 2345
    rows = np.arange(n, dtype=float)[:, None] * np.ones(len(LOG_COLUMNS))
    for i in range(n):
        while not ring.push(rows[i]):
            time.sleep(0.001)  # the test's producer may wait; the loop never does
    writer.close()
    frame = pd.read_parquet(path) if suffix == ".parquet" else pd.read_csv(path)
    assert list(frame.columns) == list(LOG_COLUMNS)
    np.testing.assert_array_equal(frame["seq"], np.arange(n))
    assert frame["seq"].dtype == np.int64
    np.testing.assert_array_equal(frame["command"], np.arange(n, dtype=float))
    if suffix == ".parquet":
        meta = pq.read_schema(path).metadata[b"servogantry"]
        assert json.loads(meta) == {"scenario": "x"}


def test_log_suffix_is_checked():
    with pytest.raises(ParameterError, match=r"\.parquet or \.csv"):
        FileSink("log.txt")
