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
20-23      reserved, u32 (0)
24-...     ``C`` names of 32 bytes each (UTF-8, NUL-padded)
then       the rows: ``C`` float64 each, row after row
=========  ======================================================

The row count is what the file size gives; a file that ends inside a row
is refused (truncated). Values are float64 throughout, so nothing is lost
(integers such as ``seq`` are exact below 2^53).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError

#: First bytes of every runner table.
MAGIC = b"SGRUNLOG"
#: Version of the format written and read here.
VERSION = 1
#: Bytes of each column name.
NAME_BYTES = 32
#: Most columns a table may have.
MAX_COLUMNS = 64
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
        Column names (ASCII/UTF-8, at most 32 bytes each, 1-64 of them).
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
    values = np.ascontiguousarray(data, dtype="<f8")
    if values.ndim != 2 or values.shape[1] != len(names):
        raise ParameterError(f"runner table: data of shape {values.shape} for {len(names)} columns")
    path = Path(path)
    with open(path, "wb") as f:
        f.write(_HEADER.pack(MAGIC, VERSION, len(names), NAME_BYTES, 0))
        for name in names:
            f.write(name.ljust(NAME_BYTES, b"\0"))
        f.write(values.tobytes())
    return path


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
        Not a runner table, another version, or truncated inside a row.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ParameterError(f"{path}: cannot read it ({err.strerror})") from None
    if len(raw) < _HEADER.size or raw[:8] != MAGIC:
        raise ParameterError(f"{path}: not a runner table (no {MAGIC.decode()} header)")
    _, version, ncol, name_bytes, _ = _HEADER.unpack_from(raw)
    if version != VERSION or name_bytes != NAME_BYTES:
        raise ParameterError(
            f"{path}: runner table version {version}; this reader reads version {VERSION}"
        )
    if not 1 <= ncol <= MAX_COLUMNS:
        raise ParameterError(f"{path}: {ncol} columns: outside 1-{MAX_COLUMNS}")
    start = _HEADER.size + ncol * NAME_BYTES
    if len(raw) < start:
        raise ParameterError(f"{path}: truncated header")
    names = tuple(
        raw[_HEADER.size + i * NAME_BYTES : _HEADER.size + (i + 1) * NAME_BYTES]
        .rstrip(b"\0")
        .decode("utf-8")
        for i in range(ncol)
    )
    body = len(raw) - start
    if body % (8 * ncol):
        raise ParameterError(f"{path}: ends in the middle of a row (truncated)")
    rows = np.frombuffer(raw, dtype="<f8", offset=start).reshape(-1, ncol).astype(np.float64)
    return names, rows


def read_runner_log(path: str | Path) -> pd.DataFrame:
    """A runner log (or any runner table) as a DataFrame, sample for sample.

    The log of ``<name>_runner --log FILE`` has the columns of the Python
    loop's log (:data:`~servogantry.realtime.loop.log.LOG_COLUMNS`, SI
    units); the integer ones (``seq``, ``tick``, ``hw_seq``, ``fresh``,
    ``tripped``, ``trip_reason``) come back as int64.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    pandas.DataFrame
    """
    names, rows = read_runner_table(path)
    frame = pd.DataFrame(rows, columns=list(names))
    ints = {c: "int64" for c in names if c in INT_COLUMNS and np.isfinite(frame[c]).all()}
    return frame.astype(ints)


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
