"""Resumable, lossless result store of a sweep: atomic Parquet parts, then one merged file.

While a sweep runs, each finished chunk of rows is one Parquet part file in
``<out>.parts/`` (``<out>`` is the output, e.g. ``results.parquet``), written
to a temporary name in that folder, flushed, fsync'ed and renamed into place
(``os.replace``): a part either exists whole or not at all, whatever kills
the process. ``manifest.json`` in the folder holds the sweep's digest
(:meth:`SweepSpec.digest`): a different sweep against the same ``--out`` is
refused unless overwriting. On start, the run_ids of the parts already there
are skipped; when every run is done the parts are merged, sorted by run_id,
into ``<out>`` (atomically again, digest in the file's metadata) and the
folder is removed. The merge checks that every run_id 0..N-1 is there once.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import uuid
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from servogantry.simulation.batch import METRIC_NAMES, TRACE_SIGNALS
from servogantry.simulation.results import package_version
from servogantry.sweeps.spec import SweepSpec

#: Key of the sweep record in the Parquet schema metadata.
METADATA_KEY = b"servogantry.sweep"
MANIFEST = "manifest.json"
_TMP_PREFIX = ".tmp-"
#: Trace columns (list of float64 each) when ``trace_every > 0``.
TRACE_COLUMNS = tuple(f"trace.{name}" for name in ("time", *TRACE_SIGNALS))


class StoreError(RuntimeError):
    """The output cannot be used for this sweep (e.g. it holds another sweep's rows)."""


def _value_type(values: Iterable, column: str) -> pa.DataType:
    """Arrow type of a swept column from its possible values (None: null)."""
    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return pa.float64()
    if kinds == {bool}:
        return pa.bool_()
    if kinds == {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    if kinds == {str}:
        return pa.string()
    names = ", ".join(sorted(k.__name__ for k in kinds))
    raise StoreError(f"{column}: swept values of mixed types ({names}); give one type")


def schema_for(spec: SweepSpec) -> pa.Schema:
    """The row schema: ids, swept parameters, metrics, status, counters, traces."""
    fields = [
        pa.field("run_id", pa.int64(), nullable=False),
        pa.field("scenario", pa.string()),
        pa.field("controller", pa.string()),
        pa.field("sample", pa.int64()),
    ]
    draws = spec.draws()
    for column in spec.columns:
        values = spec.grid[column] if column in spec.grid else draws[column]
        fields.append(pa.field(column, _value_type(values, column)))
    fields += [pa.field(name, pa.float64()) for name in METRIC_NAMES]
    fields += [
        pa.field("status", pa.string()),
        pa.field("reason", pa.string()),
        pa.field("samples", pa.int64()),
        pa.field("rhs_evaluations", pa.int64()),
    ]
    if spec.trace_every > 0:
        fields += [pa.field(name, pa.list_(pa.float64())) for name in TRACE_COLUMNS]
    return pa.schema(fields)


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system lets a folder be fsync'ed
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_write(path: Path, write) -> None:
    """``write(file)`` into a temporary name next to ``path``, fsync, rename into place."""
    tmp = path.with_name(f"{_TMP_PREFIX}{uuid.uuid4().hex}-{path.name}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def _write_table(table: pa.Table, path: Path) -> None:
    _atomic_write(path, lambda f: pq.write_table(table, f))


def read_record(path: Path) -> dict | None:
    """The sweep record stored in a results file's metadata (None: not a sweep file)."""
    try:
        meta = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid):
        return None
    raw = meta.get(METADATA_KEY)
    return json.loads(raw) if raw else None


class StoreLock:
    """Exclusive lock of a sweep output: ``fcntl.flock`` on ``<out>.lock`` beside it.

    Held for a whole sweep (:func:`~servogantry.sweeps.runner.run_sweep`), so
    that two sweeps never write, merge or delete the same ``<out>.parts``.
    Non-blocking: a second process is refused at once (:class:`StoreError`
    "another sweep holds <out> (pid N)"). The kernel releases the lock when
    its holder dies, even by ``kill -9``; the file (holding the pid) is removed
    on release.

    Parameters
    ----------
    out : Path
        The sweep's results file.
    """

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.path = self.out.with_name(self.out.name + ".lock")
        self._fd: int | None = None

    def _holder(self) -> str:
        try:
            pid = self.path.read_text().strip()
        except OSError:
            pid = ""
        return f"pid {pid}" if pid.isdigit() else "pid unknown"

    def acquire(self) -> None:
        """Take the lock or raise :class:`StoreError` at once."""
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(100):  # the holder may remove the file between our open and flock
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise StoreError(
                    f"another sweep holds {self.out} ({self._holder()}); wait for it to "
                    "finish, or use another --out"
                ) from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._fd = fd
                return
            os.close(fd)  # locked a file already removed by its last holder: retry
        raise StoreError(f"{self.path}: cannot take the lock")  # pragma: no cover

    def release(self) -> None:
        """Remove the lock file and release the lock."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> StoreLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


class ResultStore:
    """The parts folder of one sweep output (see the module docstring).

    Parameters
    ----------
    out : Path
        The merged results file (``.parquet``).
    spec : SweepSpec
        The sweep (its digest, run count and row schema).
    overwrite : bool
        Discard rows of a different sweep (or a finished file) at ``out``
        instead of refusing.
    """

    def __init__(self, out: Path, spec: SweepSpec, *, overwrite: bool = False) -> None:
        self.out = Path(out)
        self.parts = self.out.with_name(self.out.name + ".parts")
        self.total = len(spec)
        self.digest = spec.digest()
        self.schema = schema_for(spec)
        self.record = {
            "digest": self.digest,
            "runs": self.total,
            "name": spec.name,
            "columns": list(spec.columns),
            "trace_every": spec.trace_every,
            "servogantry_version": package_version(),
        }
        self.done: set[int] = set()
        self.finished = False
        self._open(overwrite)

    def _refuse(self, what: str) -> None:
        raise StoreError(
            f"{what} holds the results of a different sweep (or of an edited sweep file); "
            "use another --out, or --overwrite to discard them"
        )

    def _open(self, overwrite: bool) -> None:
        if self.out.exists():
            record = read_record(self.out)
            if record is not None and record.get("digest") == self.digest:
                self.finished = True  # done earlier (maybe killed before removing the parts)
                shutil.rmtree(self.parts, ignore_errors=True)
                return
            if not overwrite:
                self._refuse(f"{self.out}")
            self.out.unlink()
        if self.parts.is_dir() and not any(self.parts.iterdir()):
            self.parts.rmdir()  # killed between creating the folder and its manifest
        if self.parts.exists():
            manifest = self._read_manifest()
            if manifest.get("digest") != self.digest:
                if not overwrite:
                    self._refuse(f"{self.parts}")
                shutil.rmtree(self.parts)
        if self.parts.exists():
            self._scan()

    def begin(self) -> None:
        """Create the parts folder and its manifest (done by the first :meth:`write`).

        Nothing is created before: a sweep that fails before its first run
        (e.g. an unreachable scheduler) leaves no ``<out>.parts`` behind.
        """
        self.parts.mkdir(parents=True, exist_ok=True)
        if not (self.parts / MANIFEST).exists():
            text = json.dumps(self.record, indent=2).encode()
            _atomic_write(self.parts / MANIFEST, lambda f: f.write(text))

    def _read_manifest(self) -> dict:
        try:
            return json.loads((self.parts / MANIFEST).read_text())
        except (OSError, ValueError):
            return {}

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def _scan(self) -> None:
        """Collect the finished run_ids; drop leftovers of interrupted writes."""
        for tmp in self.parts.glob(f"{_TMP_PREFIX}*"):
            tmp.unlink()
        for part in self._part_files():
            try:
                ids = pq.read_table(part, columns=["run_id"]).column(0).to_pylist()
                if pq.read_schema(part).names != self.schema.names:
                    raise ValueError("columns differ")
            except (OSError, ValueError, pa.ArrowException):
                part.unlink()  # unreadable (cannot happen with atomic writes): redo its runs
                continue
            self.done.update(ids)

    @property
    def remaining(self) -> int:
        return 0 if self.finished else self.total - len(self.done)

    def write(self, rows: list[dict]) -> None:
        """Commit one chunk of finished rows as a part file (atomic)."""
        if not rows:
            return
        table = pa.Table.from_pylist(rows, schema=self.schema)
        self.begin()
        first = rows[0]["run_id"]
        name = f"part-{first:09d}-{uuid.uuid4().hex[:8]}.parquet"
        _write_table(table, self.parts / name)
        self.done.update(r["run_id"] for r in rows)

    def finish(self) -> pa.Table:
        """Merge the parts into ``out`` (sorted by run_id, each once) and remove the folder."""
        if self.finished:
            return pq.read_table(self.out)
        parts = self._part_files() if self.parts.exists() else []
        tables = [pq.read_table(p, schema=self.schema) for p in parts]
        table = pa.concat_tables(tables) if tables else self.schema.empty_table()
        table = table.sort_by("run_id")
        ids = table.column("run_id").to_numpy()
        first = np.ones(len(ids), dtype=bool)
        first[1:] = ids[1:] != ids[:-1]
        if not first.all():  # a chunk committed twice (identical rows): keep one
            table, ids = table.filter(pa.array(first)), ids[first]
        if len(ids) != self.total or (ids != np.arange(self.total)).any():
            missing = sorted(set(range(self.total)) - set(ids.tolist()))
            raise StoreError(
                f"{self.parts}: {len(ids)} rows for {self.total} runs "
                f"(missing run_ids {missing[:10]}{'...' if len(missing) > 10 else ''}); "
                "rerun the sweep to complete it"
            )
        meta = {METADATA_KEY: json.dumps(self.record).encode()}
        table = table.replace_schema_metadata(meta)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        _write_table(table, self.out)
        shutil.rmtree(self.parts, ignore_errors=True)
        self.finished = True
        return table
