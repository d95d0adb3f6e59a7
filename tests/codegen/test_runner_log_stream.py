"""The C runner's log streamed to disk: what survives ``kill -9`` (docs/runner.md).

The loop puts its rows into a ring, a writer thread appends them to the file
block by block; the header says the log is open until the normal end closes it.
A runner killed with SIGKILL mid-run leaves the rows of every block written: a
prefix of the run (``seq`` from 0, consecutive) within 0.1 s of samples plus one
block of the commands the virtual stage received, which ``runner-log`` and the
program's own ``--replay`` read, saying the log was not closed. The ring's
overflow (a writer too slow) drops rows and counts them, the loop never waits.
No assertion on wall-clock speed: the kill waits for rows in the file, and a run
a loaded machine ended by itself (a trip) is tried again.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from runner_helpers import RATE, loopback_url, python_replay

from servogantry.cli.main import app
from servogantry.codegen.runner import (
    REPLAY_INPUT_COLUMNS,
    REPLAY_OUTPUT_COLUMNS,
    RUNNER_LOG_COLUMNS,
    read_runner_log,
    read_runner_table,
    write_runner_table,
)
from servogantry.codegen.runner.logformat import COMPLETE, MAGIC, NAME_BYTES, OPEN
from servogantry.models.base import ParameterError

#: The log's header [bytes] and row [bytes] (24 + 32 per column; 8 per value).
HEADER_BYTES = 24 + NAME_BYTES * len(RUNNER_LOG_COLUMNS)
ROW_BYTES = 8 * len(RUNNER_LOG_COLUMNS)
#: Samples a kill may lose: 0.1 s of them plus one block (the writer's block: 0.05 s).
LOST_MAX = RATE * 0.1 + RATE * 0.05
#: Rows in the file before the kill, and the reference [s] of the killed runs.
KILL_AFTER_ROWS = 300
LONG = 6.0


def _table(tmp_path: Path, rows: int, state: int, cut: int = 0) -> Path:
    """A log-shaped table whose header says ``state``, ``cut`` bytes cut off its end."""
    data = np.arange(rows * 3, dtype=np.float64).reshape(rows, 3)
    path = write_runner_table(tmp_path / "t.bin", ("seq", "a", "b"), data)
    raw = bytearray(path.read_bytes())
    raw[20:24] = state.to_bytes(4, "little")
    path.write_bytes(bytes(raw[: len(raw) - cut]))
    return path


def test_a_table_written_whole_is_complete(tmp_path):
    path = _table(tmp_path, 4, COMPLETE)
    assert path.read_bytes()[:8] == MAGIC
    frame = read_runner_log(path)
    assert len(frame) == 4 and frame.attrs == {"closed": True, "partial_row_bytes": 0}
    with pytest.raises(ParameterError, match="ends in the middle of a row"):
        read_runner_table(_table(tmp_path, 4, COMPLETE, cut=5))


def test_an_open_log_gives_its_complete_rows(tmp_path):
    path = _table(tmp_path, 5, OPEN, cut=9)  # the last row 15 of its 24 bytes
    names, rows = read_runner_table(path)
    assert names == ("seq", "a", "b") and rows.shape == (4, 3)
    frame = read_runner_log(path)
    np.testing.assert_array_equal(frame["seq"].to_numpy(), [0, 3, 6, 9])
    assert frame.attrs == {"closed": False, "partial_row_bytes": 15}
    header_only = _table(tmp_path, 0, OPEN)  # killed before its first block
    assert len(read_runner_log(header_only)) == 0


def test_a_table_of_an_unknown_state_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="table state 7 in the header"):
        read_runner_table(_table(tmp_path, 2, 7))


def test_runner_log_says_a_log_was_not_closed(runner, tmp_path):
    path = _table(tmp_path, 5, OPEN, cut=9)
    out = tmp_path / "t.csv"
    result = runner.invoke(app, ["runner-log", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"{out}: 4 rows, 3 columns" in result.output
    assert f"{path}: the log was not closed" in result.output
    assert "recovered 4 rows (seq 0..9); a partial last row (15 bytes) left out" in result.output
    closed = _table(tmp_path, 5, COMPLETE)
    result = runner.invoke(app, ["runner-log", str(closed), "--out", str(out)])
    assert result.exit_code == 0 and "not closed" not in result.output


# --- the ring, without timing: a harness around the program's own functions ---

_HARNESS = r"""
#define main sg_runner_main
#include "sg_runner.c"
#undef main

/* 10 rows while the writer waits for its file (4 slots: 6 dropped), then 100 more, each
 * waiting for a free slot (the ring wraps around 25 times, nothing dropped). */
int main(int argc, char **argv)
{
    log_stream s;
    double row[L_COLUMNS];
    struct timespec ms = {0, 1000000L};
    size_t i, k;
    if (argc != 2) return 2;
    memset(&s, 0, sizeof s);
    log_start(&s, 4);
    for (i = 0; i < 10; i++) {
        for (k = 0; k < L_COLUMNS; k++) row[k] = (double)i;
        log_push(&s, row);
    }
    if (s.n_slots != 4 || s.dropped != 6) return 3;
    if (log_open(&s, argv[1]) != 0) return 4;
    for (i = 10; i < 110; i++) {
        while (s.head - __atomic_load_n(&s.tail, __ATOMIC_ACQUIRE) >= s.n_slots)
            nanosleep(&ms, NULL);
        for (k = 0; k < L_COLUMNS; k++) row[k] = (double)i;
        log_push(&s, row);
    }
    if (log_finish(&s) != 0) return 5;
    printf("%lu %lu\n", (unsigned long)s.written, (unsigned long)s.dropped);
    return 0;
}
"""


def test_the_ring_drops_and_counts_what_finds_it_full_and_wraps_in_order(built, tmp_path, cc):
    code, out, _ = built("pid")
    harness = tmp_path / "harness.c"
    harness.write_text(_HARNESS)
    program = tmp_path / "harness"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-pthread"]
    make = subprocess.run([cc, *flags, "-I", str(out), "-o", str(program), str(harness),
                           str(out / "sg_supervisor.c"), str(out / f"{code.name}.c"), "-lm"],
                          capture_output=True, text=True)  # fmt: skip
    assert make.returncode == 0, make.stdout + make.stderr
    log = tmp_path / "ring.bin"
    proc = subprocess.run([str(program), str(log)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert proc.stdout.split() == ["104", "6"]  # rows written, rows dropped
    frame = read_runner_log(log)
    assert frame.attrs["closed"]
    expected = np.r_[0:4, 10:110]  # the 4 that found room, then every one
    for col in RUNNER_LOG_COLUMNS:
        np.testing.assert_array_equal(frame[col].to_numpy(), expected, err_msg=col)


# --- kill -9 mid-run against the Python virtual stage ---


def _rows_in(path: Path) -> int:
    try:
        return max(0, (path.stat().st_size - HEADER_BYTES) // ROW_BYTES)
    except FileNotFoundError:
        return 0


def _settled(stage, key: str = "commands_received", quiet: float = 0.3) -> int:
    """The stage's counter once it has not changed for ``quiet`` s (its socket drained)."""
    last, since = stage.counts[key], time.monotonic()
    deadline = since + 30.0
    while time.monotonic() < deadline:
        time.sleep(0.02)
        now = stage.counts[key]
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return now
    raise AssertionError(f"the stage's {key} still changing after 30 s")


def _killed_run(program: Path, url: str, log: Path, stage) -> tuple[int, int] | None:
    """Run, SIGKILL once the log has rows; ``(commands the stage received, rows in the file)``,
    or None if the run ended by itself first (a trip a loaded machine explains)."""
    before = _settled(stage, quiet=0.05)
    proc = subprocess.Popen([str(program), "--hw", url, "--log", str(log), "--force-platform"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        while proc.poll() is None and _rows_in(log) < KILL_AFTER_ROWS:
            time.sleep(0.005)
        time.sleep(0.011)  # not just after a block: between two writes of the writer thread
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode != -signal.SIGKILL:
        return None
    return _settled(stage) - before, _rows_in(log)


def test_a_runner_killed_mid_run_leaves_a_log_of_what_it_sent(built, virtual_stage, tmp_path,
                                                               runner):  # fmt: skip
    code, out, _ = built("pid", duration=LONG)
    url = loopback_url(*virtual_stage.address)
    for attempt in range(3):
        log = tmp_path / f"run{attempt}.bin"
        got = _killed_run(out / code.program, url, log, virtual_stage)
        if got is not None:
            break
    else:
        pytest.fail("three runs ended before the kill")
    received, in_file = got
    frame = read_runner_log(log)
    rows = len(frame)
    assert rows == in_file >= KILL_AFTER_ROWS
    assert frame.attrs["closed"] is False
    # a prefix of the run: every sample from the first, in order
    np.testing.assert_array_equal(frame["seq"].to_numpy(), np.arange(rows))
    assert (np.diff(frame["tick"]) >= 1).all() and frame["tick"].iloc[0] == 0
    # the commands of the samples (all but the enable's zero command: one per period, a stale
    # one re-sending its held command) against the rows kept
    sent = received - 1
    assert abs(sent - rows) <= LOST_MAX, (sent, rows)
    # the rows are the run's: its inputs replayed give the logged commands (up to a trip)
    healthy = int(np.argmax(frame["tripped"].to_numpy() != 0)) if frame["tripped"].any() else rows
    columns = [*REPLAY_INPUT_COLUMNS, "fresh"]
    replay_in = frame[columns].iloc[:healthy].reset_index(drop=True)
    py_out = python_replay(code, replay_in)
    for col in ("controller_command", "command", "velocity_estimate"):
        np.testing.assert_array_equal(py_out[col].to_numpy(), frame[col].to_numpy()[:healthy])
    # the program's --replay reads the open log too: its complete rows
    replayed = tmp_path / "replayed.bin"
    proc = subprocess.run([str(out / code.program), "--replay", str(log), "--out",
                           str(replayed)], capture_output=True, text=True,
                          timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    names, c_out = read_runner_table(replayed)
    assert names == REPLAY_OUTPUT_COLUMNS and len(c_out) == rows
    np.testing.assert_array_equal(c_out[:healthy, names.index("command")],
                                  frame["command"].to_numpy()[:healthy])  # fmt: skip
    # runner-log converts it and says what it recovered
    parquet = tmp_path / "killed.parquet"
    result = runner.invoke(app, ["runner-log", str(log), "--out", str(parquet)])
    assert result.exit_code == 0, result.output
    assert f"{log}: the log was not closed" in result.output
    assert f"recovered {rows} rows (seq 0..{rows - 1})" in result.output
