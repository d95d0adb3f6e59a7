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
import struct
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError
from servogantry.realtime.loop.log import INT_COLUMNS, LOG_COLUMNS, LogSink

#: Longest span of samples [s] between two durable writes of a file log.
FLUSH_SECONDS = 0.1
#: First bytes of a Parquet log's journal.
JOURNAL_MAGIC = b"SGLOGJ1\n"
_ROW_BYTES = 8 * len(LOG_COLUMNS)
_CONVERT_ROWS = 1 << 16


def journal_path(path: str | Path) -> Path:
    """The journal of a Parquet log: ``<log>.journal`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".journal")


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


def _read_journal(path: Path) -> tuple[np.ndarray, dict]:
    """Rows (complete ones only) and metadata of a journal."""
    with open(path, "rb") as f:
        if f.read(len(JOURNAL_MAGIC)) != JOURNAL_MAGIC:
            raise ParameterError(f"{path}: not a servogantry log journal")
        raw = f.read(8)
        (size,) = struct.unpack("<Q", raw) if len(raw) == 8 else (None,)
        if size is None or size > 1 << 20:
            raise ParameterError(f"{path}: the journal's header is incomplete")
        try:
            header = json.loads(f.read(size))
        except ValueError:
            raise ParameterError(f"{path}: the journal's header is incomplete") from None
        if header.get("columns") != list(LOG_COLUMNS):
            raise ParameterError(f"{path}: journal of other log columns")
        start = f.tell()
    rows = (path.stat().st_size - start) // _ROW_BYTES  # a partial last row is dropped
    data = np.memmap(path, dtype="<f8", mode="r", offset=start, shape=(rows, len(LOG_COLUMNS)))
    return (data if rows else np.zeros((0, len(LOG_COLUMNS)))), header.get("metadata", {})


def _frame(data: np.ndarray) -> pd.DataFrame:
    frame = pd.DataFrame(np.asarray(data), columns=list(LOG_COLUMNS))
    return frame.astype({c: "int64" for c in INT_COLUMNS})


def read_log(path: str | Path) -> pd.DataFrame:
    """A loop log as a DataFrame (``LOG_COLUMNS``), also after a crash.

    Parameters
    ----------
    path : str or Path
        The ``--log`` file: a finished Parquet file, or (a run killed before
        its end) the Parquet path whose ``<log>.journal`` is read; or a CSV
        log, whose partial last line (a kill during a write) is dropped.

    Raises
    ------
    ParameterError
        No log there, or not a log.
    """
    path = Path(path)
    if path.suffix.lower() == ".csv":
        import pyarrow as pa
        import pyarrow.csv as pacsv

        try:
            data = path.read_bytes()
        except OSError as err:
            raise ParameterError(f"{path}: cannot read the log ({err})") from None
        data = data[: data.rfind(b"\n") + 1]  # whole lines only
        types = {c: pa.int64() if c in INT_COLUMNS else pa.float64() for c in LOG_COLUMNS}
        try:
            table = pacsv.read_csv(
                pa.py_buffer(data), convert_options=pacsv.ConvertOptions(column_types=types)
            )
        except (pa.ArrowInvalid, ValueError) as err:
            raise ParameterError(f"{path}: not a servogantry log ({err})") from None
        if table.column_names != list(LOG_COLUMNS):
            raise ParameterError(f"{path}: not a servogantry log (columns differ)")
        return table.to_pandas()
    journal = journal_path(path)
    if journal.exists() and not path.exists():  # killed before the end: the journal
        return _frame(_read_journal(journal)[0])
    import pyarrow as pa

    try:
        return pd.read_parquet(path)
    except (OSError, pa.ArrowException) as err:
        raise ParameterError(f"{path}: cannot read the log ({err})") from None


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
        return len(read_log(path))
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
