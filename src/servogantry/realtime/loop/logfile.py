"""The loop's log file, written so that it survives any kill; and its reader.

:class:`FileSink` is the sink of a ``.parquet`` or ``.csv`` log. The writer
thread hands it a block of rows at least every :data:`FLUSH_SECONDS` of
samples (``RealtimeLoop`` sizes the blocks); each block is appended to a
stream with ``os.write`` and made durable with ``os.fsync``, all from the
writer thread, without the GIL, while the loop sleeps:

- CSV: the stream is the CSV file itself (header first, then the rows);
- Parquet: the stream is a journal ``<log>.journal`` (a short header with
  the columns and the run's metadata, then raw little-endian float64 rows
  of fixed size); at the normal end (:meth:`FileSink.close`) it is converted
  into the Parquet file (written to a temporary name, fsync'ed, renamed into
  place) and removed.

So after ``kill -9`` (or a power cut) every row of every block written so
far is there: at most the last :data:`FLUSH_SECONDS` of samples are lost,
plus the rows of a block being written at that instant. :func:`read_log`
reads a log back whatever happened (a finished Parquet file, the journal
of a killed run, a CSV log cut in the middle of a line: the partial last
line is dropped); :func:`recover_log` (``servogantry recover-log LOG``)
turns the journal of a killed run into the Parquet file.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import stat
import struct
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError, describe_value
from servogantry.models.files import check_regular_file
from servogantry.realtime.loop.log import INT_COLUMNS, LOG_COLUMNS, LogSink
from servogantry.simulation.engine import check_work

#: Longest span of samples [s] between two durable writes of a file log.
FLUSH_SECONDS = 0.1
#: First bytes of a Parquet log's journal.
JOURNAL_MAGIC = b"SGLOGJ1\n"
#: Largest JSON header of a journal [bytes].
MAX_JOURNAL_HEADER = 1 << 20
#: Largest log file (or journal) read [bytes]; what is loaded is bounded by the memory limit.
MAX_LOG_BYTES = 2**40
_ROW_BYTES = 8 * len(LOG_COLUMNS)
_CONVERT_ROWS = 1 << 16


def journal_path(path: str | Path) -> Path:
    """The journal of a Parquet log: ``<log>.journal`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".journal")


def check_log_path(path: str | Path) -> None:
    """Refuse a ``--log`` path (or its journal) that exists and is not a regular file.

    A FIFO would block the writer, a device or a folder cannot hold the log;
    checked before the run (and by :class:`FileSink`).

    Parameters
    ----------
    path : str or Path
        The ``--log`` file.

    Raises
    ------
    ParameterError
        Naming ``--log`` and what is there.
    """
    path = Path(path)
    for target in (path, journal_path(path)) if path.suffix.lower() == ".parquet" else (path,):
        try:
            mode = os.stat(target).st_mode
        except (OSError, ValueError):  # missing (created), or not statable: open() says why
            continue
        if not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a FIFO or device)"
            raise ParameterError(f"--log {str(path)!r}: {target} exists and is {kind}")


def _write_all(fd: int, data) -> None:
    view = memoryview(data).cast("B")
    while view:
        view = view[os.write(fd, view) :]


def _schema(metadata: dict | None):
    import pyarrow as pa

    fields = [(c, pa.int64() if c in INT_COLUMNS else pa.float64()) for c in LOG_COLUMNS]
    return pa.schema(fields, metadata={b"servogantry": json.dumps(metadata or {}).encode()})


def _batch(block: np.ndarray):
    import pyarrow as pa

    arrays = [
        pa.array(block[:, j].astype(np.int64) if c in INT_COLUMNS else block[:, j])
        for j, c in enumerate(LOG_COLUMNS)
    ]
    return pa.RecordBatch.from_arrays(arrays, names=list(LOG_COLUMNS))


class FileSink(LogSink):
    """Streams the rows to Parquet (``.parquet``) or CSV (``.csv``), crash-safe.

    See the module docstring: every :meth:`write` is appended and fsync'ed.

    Parameters
    ----------
    path : str or Path
        Output file; the suffix chooses the format. An existing file there
        is replaced (removed at once, so that a crash cannot leave it to be
        mistaken for this run's log).
    metadata : dict, optional
        JSON-ready run description stored in the Parquet schema metadata
        (key ``servogantry``); CSV files do not carry it.
    """

    SUFFIXES = (".parquet", ".csv")

    def __init__(self, path: str | Path, metadata: dict | None = None) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in self.SUFFIXES:
            raise ParameterError(f"--log {str(path)!r}: the file must end in .parquet or .csv")
        self.parquet = suffix == ".parquet"
        self.metadata = metadata or {}
        self.rows = 0
        self._fd: int | None = None
        check_log_path(self.path)
        try:
            if self.parquet:
                self.stream = journal_path(self.path)
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
                header = json.dumps({"columns": list(LOG_COLUMNS), "metadata": self.metadata})
                head = header.encode()
                first = JOURNAL_MAGIC + struct.pack("<Q", len(head)) + head
            else:
                import pyarrow as pa
                import pyarrow.csv as pacsv

                self.stream = self.path
                sink = io.BytesIO()
                empty = _schema(None).remove_metadata().empty_table()
                pacsv.write_csv(empty, sink)  # the header line only
                first = sink.getvalue()
                self._csv = (pa, pacsv)
            self._fd = os.open(self.stream, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            _write_all(self._fd, first)
            os.fsync(self._fd)
        except OSError as err:
            if self._fd is not None:
                os.close(self._fd)
            raise ParameterError(f"--log {str(path)!r}: cannot write ({err})") from None

    def write(self, block: np.ndarray) -> None:
        """Append ``block`` to the stream and fsync it (called by the writer thread).

        Parameters
        ----------
        block : ndarray
            Rows in ``LOG_COLUMNS`` order.
        """
        if self.parquet:
            _write_all(self._fd, np.ascontiguousarray(block, dtype="<f8"))
        else:
            pa, pacsv = self._csv
            sink = pa.BufferOutputStream()
            options = pacsv.WriteOptions(include_header=False)
            pacsv.write_csv(pa.Table.from_batches([_batch(block)]), sink, options)
            _write_all(self._fd, sink.getvalue())
        os.fsync(self._fd)
        self.rows += block.shape[0]

    def close(self) -> None:
        """Close the stream; for Parquet, convert the journal into the file."""
        if self._fd is None:
            return
        os.close(self._fd)
        self._fd = None
        if self.parquet:
            recover_log(self.path)


def _check_file(path: Path, what: str) -> int:
    """The size of ``path`` if it is a regular file of at most :data:`MAX_LOG_BYTES`."""
    return check_regular_file(path, what, MAX_LOG_BYTES).st_size


def _check_columns(columns, path: Path, what: str) -> None:
    """Refuse a column list that is not :data:`LOG_COLUMNS` (duplicates, other names, types)."""
    if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
        raise ParameterError(f"{path}: the {what}'s columns are {describe_value(columns)}: "
                             "a list of column names is wanted")  # fmt: skip
    twice = sorted({c for c in columns if columns.count(c) > 1})
    if twice:
        raise ParameterError(f"{path}: the {what} names the column(s) {', '.join(twice)} twice")
    if columns != list(LOG_COLUMNS):
        missing = [c for c in LOG_COLUMNS if c not in columns]
        extra = [c for c in columns if c not in LOG_COLUMNS]
        why = [f"missing {', '.join(missing)}"] if missing else []
        why += [f"unknown {', '.join(extra)}"] if extra else []
        raise ParameterError(f"{path}: not a servogantry log: the {what}'s columns differ from "
                             f"the loop log's ({'; '.join(why) or 'another order'})")  # fmt: skip


def _journal_header(f, path: Path, size: int) -> dict:
    """The checked JSON header of a journal open at its length field."""
    raw = f.read(8)
    if len(raw) < 8:
        raise ParameterError(f"{path}: the journal's header is incomplete (a run killed at once?)")
    (length,) = struct.unpack("<Q", raw)
    if length > MAX_JOURNAL_HEADER:
        raise ParameterError(f"{path}: the journal's header declares {length} bytes, more than "
                             f"the limit of {MAX_JOURNAL_HEADER} (a damaged journal)")  # fmt: skip
    if length > size - len(JOURNAL_MAGIC) - 8:
        raise ParameterError(f"{path}: the journal's header is incomplete ({length} bytes "
                             f"declared, the file holds fewer)")  # fmt: skip
    try:
        header = json.loads(f.read(length).decode("utf-8"))
    except (ValueError, RecursionError):  # UnicodeDecodeError is a ValueError
        raise ParameterError(f"{path}: the journal's header is not UTF-8 JSON") from None
    if not isinstance(header, dict):
        raise ParameterError(f"{path}: the journal's header is {describe_value(header)}: "
                             "a JSON object {columns, metadata} is wanted")  # fmt: skip
    _check_columns(header.get("columns"), path, "journal")
    metadata = header.get("metadata", {})
    if not isinstance(metadata, dict):
        raise ParameterError(f"{path}: the journal's metadata is {describe_value(metadata)}: "
                             "a JSON object is wanted")  # fmt: skip
    return header


def _read_journal(path: Path) -> tuple[np.ndarray, dict]:
    """Rows (complete ones only, memory-mapped) and metadata of a journal."""
    size = _check_file(path, "log journal")
    try:
        with open(path, "rb") as f:
            if f.read(len(JOURNAL_MAGIC)) != JOURNAL_MAGIC:
                raise ParameterError(f"{path}: not a servogantry log journal")
            header = _journal_header(f, path, size)
            start = f.tell()
            size = os.fstat(f.fileno()).st_size
    except OSError as err:
        raise ParameterError(f"{path}: cannot read the journal ({err.strerror or err})") from None
    rows = max(size - start, 0) // _ROW_BYTES  # a partial last row is dropped
    if not rows:
        return np.zeros((0, len(LOG_COLUMNS))), header.get("metadata", {})
    data = np.memmap(path, dtype="<f8", mode="r", offset=start, shape=(rows, len(LOG_COLUMNS)))
    return data, header.get("metadata", {})


def _frame(data: np.ndarray, columns: list[str]) -> pd.DataFrame:
    index = [LOG_COLUMNS.index(c) for c in columns]
    frame = pd.DataFrame(np.asarray(data)[:, index], columns=columns)
    return frame.astype({c: "int64" for c in columns if c in INT_COLUMNS})


def _check_rows(path: Path, rows: int, columns: int) -> None:
    """The memory limit, before ``rows`` of ``columns`` are read (twice: table and frame)."""
    check_work(f"log {path}", samples=rows, values=2 * columns)


def _whole_lines(f, size: int) -> int:
    """Bytes of ``f`` up to its last newline (0: none), read from the end in blocks."""
    end = size
    while end > 0:
        step = min(1 << 16, end)
        f.seek(end - step)
        i = f.read(step).rfind(b"\n")
        if i >= 0:
            return end - step + i + 1
        end -= step
    return 0


def _read_csv(path: Path, columns: list[str]) -> pd.DataFrame:
    """A CSV log's whole lines, streamed in blocks, the memory checked as they come."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    size = _check_file(path, "log")
    types = {c: pa.int64() if c in INT_COLUMNS else pa.float64() for c in LOG_COLUMNS}
    options = pacsv.ConvertOptions(column_types=types, include_columns=columns)
    batches = []
    try:
        with open(path, "rb") as f:
            end = _whole_lines(f, size)
        with pa.memory_map(str(path)) as source:
            lines = source.read_buffer(end)  # mapped, not read: the batches are counted
            names = pacsv.open_csv(pa.BufferReader(lines)).schema.names
            _check_columns(names, path, "CSV header")
            reader = pacsv.open_csv(pa.BufferReader(lines), convert_options=options)
            rows = 0
            for batch in reader:
                rows += batch.num_rows
                _check_rows(path, rows, len(columns))
                batches.append(batch)
            table = pa.Table.from_batches(batches, schema=reader.schema)
    except ParameterError:
        raise
    except OSError as err:
        raise ParameterError(f"{path}: cannot read the log ({err.strerror or err})") from None
    except (pa.ArrowInvalid, ValueError) as err:
        raise ParameterError(f"{path}: not a servogantry log ({err})") from None
    return table.to_pandas()


def _read_parquet(path: Path, columns: list[str]) -> pd.DataFrame:
    import pyarrow as pa
    import pyarrow.parquet as pq

    _check_file(path, "log")
    try:
        meta = pq.ParquetFile(path).metadata
        _check_columns(meta.schema.to_arrow_schema().names, path, "Parquet file")
        _check_rows(path, meta.num_rows, len(columns))
        return pd.read_parquet(path, columns=columns)
    except (OSError, pa.ArrowException) as err:
        raise ParameterError(f"{path}: cannot read the log ({err})") from None


def read_log(path: str | Path, columns=None) -> pd.DataFrame:
    """A loop log as a DataFrame (``LOG_COLUMNS``), also after a crash.

    The file must be a regular file of at most :data:`MAX_LOG_BYTES`, with
    exactly the loop log's columns, and its rows within the memory limit
    (:func:`servogantry.simulation.work_limits`), all checked before the rows
    are read.

    Parameters
    ----------
    path : str or Path
        The ``--log`` file: a finished Parquet file, or (a run killed before
        its end) the Parquet path whose ``<log>.journal`` is read; or a CSV
        log, whose partial last line (a kill during a write) is dropped.
    columns : sequence of str, optional
        Only these of ``LOG_COLUMNS`` (default all).

    Raises
    ------
    ParameterError
        No log there, not a regular file, not a log (its header or columns),
        or rows beyond the memory limit.
    """
    path = Path(path)
    wanted = list(LOG_COLUMNS) if columns is None else list(columns)
    unknown = [c for c in wanted if c not in LOG_COLUMNS]
    if unknown or not wanted:
        raise ParameterError(f"read_log: columns = {describe_value(columns)}: must be some of "
                             f"{', '.join(LOG_COLUMNS)}")  # fmt: skip
    if path.suffix.lower() == ".csv":
        return _read_csv(path, wanted)
    journal = journal_path(path)
    if journal.exists() and not path.exists():  # killed before the end: the journal
        data = _read_journal(journal)[0]
        _check_rows(journal, len(data), len(wanted))
        return _frame(data, wanted)
    return _read_parquet(path, wanted)


def recover_log(path: str | Path) -> int:
    """Turn the journal of a Parquet log into the Parquet file; returns its rows.

    Done by :meth:`FileSink.close` at the normal end of a run; after a kill,
    call it (``servogantry recover-log LOG``) to finish the file. The Parquet
    file is written to a temporary name, fsync'ed and renamed into place,
    then the journal is removed. Without a journal, the rows of the existing
    file are counted.

    Parameters
    ----------
    path : str or Path
        The ``--log`` path (``.parquet``).
    """
    import pyarrow.parquet as pq

    path = Path(path)
    journal = journal_path(path)
    if not journal.exists():
        return len(read_log(path, columns=("seq",)))
    data, metadata = _read_journal(journal)
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    try:
        with open(tmp, "wb") as f:
            with pq.ParquetWriter(f, _schema(metadata)) as writer:
                for i in range(0, max(len(data), 1), _CONVERT_ROWS):
                    writer.write_batch(_batch(np.asarray(data[i : i + _CONVERT_ROWS])))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    rows = len(data)
    del data
    journal.unlink()
    return rows
