"""The runner's binary table format: its log, its reference and the replay files.

One format for every file the generated runner reads or writes
(``docs/runner.md``), little-endian:

=========  ======================================================
bytes      content
=========  ======================================================
0-7        magic ``SGRUNLOG``
8-11       version, u32 (1)
12-15      column count ``C``, u32 (1-64)
16-19      bytes per column name, u32 (32)
20-23      state, u32: 0 complete, 1 open (:data:`COMPLETE`, :data:`OPEN`)
24-...     ``C`` names of 32 bytes each (UTF-8, NUL-padded)
then       the rows: ``C`` float64 each, row after row
=========  ======================================================

A *complete* table (state 0: written whole, or a log closed at the end of
its run) has the rows its file size gives; one that ends inside a row is
refused (truncated). The runner streams its log: the header first with
state 1, *open* (the row count unknown), then the rows block by block, and at
the normal end of the run state 0. A log left open is that of a run that did
not end (``kill -9``, a crash): its complete rows are read and a partial
last row is ignored; :func:`read_runner_log` says so
(``frame.attrs``). Values are float64 throughout, so nothing is lost
(integers such as ``seq`` are exact below 2^53).

The reader trusts nothing of a file before it has checked it: the path must
be a regular file (a link to ``/dev/zero``, a FIFO or a folder is refused
before it is opened) of at most :data:`MAX_TABLE_BYTES`; the header's version,
name size and column count are checked one by one, each name must be UTF-8,
non-empty, without a NUL inside and given once; the rows the file size
implies are checked against the memory limit
(:func:`servogantry.simulation.work_limits`, ``--max-memory``) before they
are read.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError
from servogantry.models.files import check_regular_file
from servogantry.simulation.engine import check_work

#: Header state of a complete table (bytes 20-23): the file size gives the rows.
COMPLETE = 0
#: Header state of a streamed log not closed: the rows unknown, a partial last row ignored.
OPEN = 1
#: First bytes of every runner table.
MAGIC = b"SGRUNLOG"
#: Version of the format written and read here.
VERSION = 1
#: Bytes of each column name.
NAME_BYTES = 32
#: Most columns a table may have.
MAX_COLUMNS = 64
#: Largest runner table read [bytes] (1 TiB; what is read is bounded by the memory limit).
MAX_TABLE_BYTES = 2**40
#: Columns :func:`read_runner_log` returns as int64 (those of the Python loop's log,
#: ``servogantry.realtime.loop.log.INT_COLUMNS``, and of a replay output).
INT_COLUMNS = frozenset({"seq", "tick", "hw_seq", "fresh", "tripped", "trip_reason"})
_HEADER = struct.Struct("<8sIIII")


def write_runner_table(path: str | Path, columns: Sequence[str], data) -> Path:
    """Write a runner table (the format of the module docstring).

    Parameters
    ----------
    path : str or Path
        Target file.
    columns : sequence of str
        Column names (ASCII/UTF-8, at most 32 bytes each, 1-64 of them, each once).
    data : array-like, shape (rows, len(columns))
        Values, stored as little-endian float64.

    Returns
    -------
    Path
    """
    names = [str(c).encode("utf-8") for c in columns]
    if not 1 <= len(names) <= MAX_COLUMNS:
        raise ParameterError(f"runner table: {len(names)} columns: must be 1-{MAX_COLUMNS}")
    for name in names:
        if not name or len(name) > NAME_BYTES or b"\0" in name:
            raise ParameterError(f"runner table: column name {name!r}: 1-{NAME_BYTES} bytes")
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise ParameterError(f"runner table: column name {twice!r} given twice")
    values = np.ascontiguousarray(data, dtype="<f8")
    if values.ndim != 2 or values.shape[1] != len(names):
        raise ParameterError(f"runner table: data of shape {values.shape} for {len(names)} columns")
    path = Path(path)
    with open(path, "wb") as f:
        f.write(_HEADER.pack(MAGIC, VERSION, len(names), NAME_BYTES, COMPLETE))
        for name in names:
            f.write(name.ljust(NAME_BYTES, b"\0"))
        f.write(values.tobytes())
    return path


def _names(raw: bytes, path: Path) -> tuple[str, ...]:
    """The column names of a header's name block, each checked."""
    names: list[str] = []
    for i in range(len(raw) // NAME_BYTES):
        field = raw[i * NAME_BYTES : (i + 1) * NAME_BYTES].rstrip(b"\0")
        where = f"{path}: column {i + 1}"
        if not field:
            raise ParameterError(f"{where} has an empty name")
        if b"\0" in field:
            raise ParameterError(f"{where}: its name {field!r} has a NUL byte inside")
        try:
            name = field.decode("utf-8")
        except UnicodeDecodeError:
            raise ParameterError(f"{where}: its name {field!r} is not UTF-8") from None
        if name in names:
            raise ParameterError(
                f"{path}: column name {name!r} given twice (columns {names.index(name) + 1} "
                f"and {i + 1}): each column must have its own name"
            )
        names.append(name)
    return tuple(names)


def _read_table(path: str | Path, copies: int) -> tuple[tuple[str, ...], np.ndarray, int, int]:
    """:func:`read_runner_table`, the memory check counting ``copies`` of the rows; with the
    header's state and the bytes of a partial last row left out (an open log only)."""
    path = Path(path)
    size = check_regular_file(path, "runner table", MAX_TABLE_BYTES).st_size
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as err:
        raise ParameterError(f"{path}: cannot read it ({err.strerror or err})") from None
    with f:
        size = os.fstat(f.fileno()).st_size  # the file opened (replaced since the check?)
        head = f.read(_HEADER.size)
        if len(head) < _HEADER.size or head[:8] != MAGIC:
            raise ParameterError(f"{path}: not a runner table (no {MAGIC.decode()} header)")
        _, version, ncol, name_bytes, state = _HEADER.unpack(head)
        if version != VERSION:
            raise ParameterError(
                f"{path}: runner table version {version}; this reader reads version {VERSION} only"
            )
        if name_bytes != NAME_BYTES:
            raise ParameterError(
                f"{path}: the header gives column names of {name_bytes} bytes; version "
                f"{VERSION} has names of {NAME_BYTES} bytes (a damaged header)"
            )
        if not 1 <= ncol <= MAX_COLUMNS:
            raise ParameterError(f"{path}: {ncol} columns: outside 1-{MAX_COLUMNS}")
        if state not in (COMPLETE, OPEN):
            raise ParameterError(
                f"{path}: table state {state} in the header: must be {COMPLETE} (complete) or "
                f"{OPEN} (a log not closed; a damaged header)"
            )
        start = _HEADER.size + ncol * NAME_BYTES
        if size < start:
            raise ParameterError(
                f"{path}: truncated header ({size} bytes; {ncol} columns need {start})"
            )
        names = _names(f.read(ncol * NAME_BYTES), path)
        body = size - start
        partial = body % (8 * ncol)
        if partial and state == COMPLETE:
            raise ParameterError(f"{path}: ends in the middle of a row (truncated)")
        count = (body - partial) // 8  # an open log: the rows written whole
        check_work(f"runner table {path}", samples=count // ncol, values=copies * ncol)
        try:
            rows = np.fromfile(f, dtype="<f8", count=count)
        except (OSError, ValueError) as err:
            raise ParameterError(f"{path}: cannot read its rows ({err})") from None
    if rows.size != count:
        raise ParameterError(f"{path}: shorter than its size said (changed while read)")
    return names, rows.astype(np.float64, copy=False).reshape(-1, ncol), state, partial


def read_runner_table(path: str | Path) -> tuple[tuple[str, ...], np.ndarray]:
    """``(columns, rows)`` of a runner table.

    Parameters
    ----------
    path : str or Path
        A file in the runner table format.

    Returns
    -------
    (tuple of str, ndarray of shape (rows, columns))

    Raises
    ------
    ParameterError
        Not a regular file, larger than :data:`MAX_TABLE_BYTES`, not a runner
        table, another version, a damaged header (name size, column count,
        state, a name empty, not UTF-8 or given twice), a complete table
        truncated inside a row, or rows beyond the memory limit.

    Notes
    -----
    An open table (a streamed log whose run did not end) gives its complete
    rows; :func:`read_runner_log` says whether a log was closed.
    """
    names, rows, _, _ = _read_table(path, copies=1)
    return names, rows


def read_runner_log(path: str | Path) -> pd.DataFrame:
    """A runner log (or any runner table) as a DataFrame, sample for sample.

    The log of ``<name>_runner --log FILE`` has the columns of the Python
    loop's log (:data:`~servogantry.realtime.loop.log.LOG_COLUMNS`, SI
    units); the integer ones (``seq``, ``tick``, ``hw_seq``, ``fresh``,
    ``tripped``, ``trip_reason``) come back as int64.

    The log is streamed while the program runs: read during a run, or after
    one killed (``kill -9``) or crashed, it gives the rows written so far (a
    partial last row left out), and ``frame.attrs`` says so:
    ``attrs["closed"]`` is True for the log of a run that ended (any normal
    end: finished, tripped, Ctrl-C), False for one recovered;
    ``attrs["partial_row_bytes"]`` the bytes of a partial last row left out.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ParameterError
        As :func:`read_runner_table` (the memory check counts the frame too).
    """
    names, rows, state, partial = _read_table(path, copies=3)
    frame = pd.DataFrame(rows, columns=list(names))
    ints = {c: "int64" for c in names if c in INT_COLUMNS and np.isfinite(frame[c]).all()}
    frame = frame.astype(ints)
    frame.attrs.update(closed=state == COMPLETE, partial_row_bytes=partial)
    return frame


def runner_log_to_parquet(path: str | Path, out: str | Path) -> Path:
    """Convert a runner log to Parquet (``servogantry runner-log LOG --out FILE.parquet``).

    Parameters
    ----------
    path : str or Path
        The runner log.
    out : str or Path
        The Parquet file (written whole, columns as :func:`read_runner_log`).

    Returns
    -------
    Path
        ``out``.
    """
    out = Path(out)
    read_runner_log(path).to_parquet(out, index=False)
    return out
