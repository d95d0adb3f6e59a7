"""Run a sweep: chunk by chunk in this process, or one task per chunk on a Dask cluster.

Locally (the default) each chunk runs through :func:`simulate_batch`, its
runs in parallel across the cores (numba threads). With Dask
(``scheduler="tcp://HOST:PORT"`` or ``workers=N`` for a
``distributed.LocalCluster`` on loopback) each chunk is one task whose
arguments are plain data (:meth:`SweepSpec.context` and the chunk's run
dicts); the worker rebuilds the pydantic objects (:func:`build_run`), and
the rows are committed as the tasks finish (``distributed.as_completed``).
Either way the rows are the same, value for value: every run is
deterministic and independent of the others. Finished runs found in the
store are skipped, so a killed sweep resumes where it stopped.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from servogantry.models.base import ParameterError
from servogantry.simulation.batch import METRIC_NAMES, simulate_batch
from servogantry.sweeps.spec import SweepSpec, build_run
from servogantry.sweeps.store import ResultStore, StoreLock

#: ``progress(runs_done, runs_total)``; ``runs_done`` may be fractional within a chunk.
Progress = Callable[[float, int], None]


class ClusterError(RuntimeError):
    """The Dask cluster could not be reached or started."""


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out : Path
        The merged results file.
    total : int
        Runs of the sweep.
    skipped : int
        Runs already in the store (resumed), not run again.
    ran : int
        Runs simulated by this call.
    statuses : dict
        Status -> number of runs, over the whole sweep.
    seconds : float
        Wall time of this call [s].
    """

    out: Path
    total: int
    skipped: int
    ran: int
    statuses: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def nothing_to_do(self) -> bool:
        return self.ran == 0 and self.skipped == self.total


def _row(run: dict, result: dict) -> dict:
    row = {
        "run_id": run["run_id"],
        "scenario": run["scenario"],
        "controller": run["controller"],
        "sample": run["sample"],
        **run["params"],
        **{name: result[name] for name in METRIC_NAMES},
        "status": str(result["status"]).upper(),  # the Status name, as in metrics.json
        "reason": result["reason"],
        "samples": result["samples"],
        "rhs_evaluations": result["rhs_evaluations"],
    }
    for name, values in result.get("trace", {}).items():
        row[f"trace.{name}"] = values.tolist()
    return row


def run_chunk(
    context: dict,
    runs: list[dict],
    threads: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[dict]:
    """Simulate one chunk; one row per run (inputs, metrics, status), in order.

    Parameters
    ----------
    context : dict
        :meth:`SweepSpec.context` (plain data, as sent to a Dask worker).
    runs : list of dict
        Runs of :meth:`SweepSpec.iter_runs`.
    threads : int, optional
        numba threads of :func:`simulate_batch` (default: all cores).
    progress : callable, optional
        Called with the finished fraction of the chunk.

    Returns
    -------
    list of dict
        Rows of the store's schema (a diverged run is a row with its status
        and reason, never an exception).
    """
    built = [build_run(context, run) for run in runs]
    groups: dict[float, list[int]] = {}
    for i, (_, steady_after) in enumerate(built):  # one batch call per steady window
        groups.setdefault(steady_after, []).append(i)
    results: list[dict] = [{}] * len(runs)
    finished = 0
    for steady_after, index in groups.items():
        size = len(index)

        def report(fraction: float, base=finished, size=size) -> None:
            if progress is not None:
                progress((base + fraction * size) / len(runs))

        rows = simulate_batch(
            [built[i][0] for i in index],
            steady_after=steady_after,
            command_limit=context["command_limit"],
            trace_every=context["trace_every"],
            threads=threads,
            progress=report,
        )
        for i, row in zip(index, rows, strict=True):
            results[i] = row
        finished += len(index)
    return [_row(run, result) for run, result in zip(runs, results, strict=True)]


def _chunks(spec: SweepSpec, done: set[int]) -> Iterator[list[dict]]:
    """The runs not in ``done``, ``spec.chunk_size`` at a time (expanded lazily)."""
    chunk: list[dict] = []
    for run in spec.iter_runs():
        if run["run_id"] in done:
            continue
        chunk.append(run)
        if len(chunk) == spec.chunk_size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def _run_local(spec, store, threads, progress) -> None:
    context = spec.context()
    total = store.total
    for chunk in _chunks(spec, store.done):
        base, size = len(store.done), len(chunk)

        def report(fraction: float, base=base, size=size) -> None:
            if progress is not None:
                progress(base + fraction * size, total)

        rows = run_chunk(context, chunk, threads, report)
        store.write(rows)
        if progress is not None:
            progress(len(store.done), total)


def _connect_timeout() -> float:
    """Dask's ``distributed.comm.timeouts.connect`` [s] (default 30 s)."""
    import dask
    from dask.utils import parse_timedelta

    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), "s"))


def _check_scheduler(address: str, timeout: float) -> None:
    """Check, on a raw socket, that ``address`` answers like a Dask scheduler.

    A Dask listener sends its handshake first: an 8-byte little-endian
    length, then a short message holding ``pickle-protocol``. A peer that
    says nothing within ``timeout`` [s], sends an implausible length (what
    makes ``distributed`` try to allocate exabytes) or anything else is
    refused before ``distributed`` talks to it. Raises ``ValueError``.
    """
    import socket
    import struct

    from distributed.comm import parse_address, parse_host_port
    from distributed.protocol import loads
    from distributed.protocol.utils import unpack_frames

    scheme, location = parse_address(address)
    if scheme != "tcp":
        return  # tls://, ws://, ...: left to distributed and its timeout
    host, port = parse_host_port(location)
    deadline = time.monotonic() + timeout
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as err:
        raise ValueError(f"cannot connect: {err}") from None
    with sock:

        def recv(n: int) -> bytes:
            data = b""
            while len(data) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ValueError(f"no Dask handshake within {timeout:g} s")
                sock.settimeout(left)
                try:
                    got = sock.recv(n - len(data))
                except TimeoutError:
                    raise ValueError(f"no Dask handshake within {timeout:g} s") from None
                except OSError as err:
                    raise ValueError(f"connection failed: {err}") from None
                if not got:
                    raise ValueError("the peer closed the connection without a Dask handshake")
                data += got
            return data

        (size,) = struct.unpack("<Q", recv(8))
        if not 8 <= size <= 1 << 16:
            raise ValueError(f"the peer's first message announces {size} bytes, not a handshake")
        body = recv(size)
        try:
            message = loads(unpack_frames(body), deserialize=False)
        except Exception as err:
            raise ValueError(f"unreadable handshake ({type(err).__name__}: {err})") from None
        if not (isinstance(message, dict) and "pickle-protocol" in message):
            raise ValueError("the peer's handshake is not Dask's")


def _client(scheduler: str | None, workers: int | None):
    """A ``distributed.Client`` (and the LocalCluster it owns, or None)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - a dependency; guards a broken install
        raise ClusterError(
            "--scheduler/--workers need dask.distributed: pip install 'distributed'"
        ) from None
    if workers is not None:
        try:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                host="127.0.0.1",
                processes=True,
                dashboard_address="127.0.0.1:0",  # loopback, any free port: never clashes
            )
        except Exception as err:  # any start-up failure means the same to the user
            raise ClusterError(
                f"--workers {workers}: cannot start a local cluster: {err}"
            ) from None
        return Client(cluster), cluster
    try:
        timeout = _connect_timeout()
        _check_scheduler(scheduler, timeout)
        return Client(scheduler, timeout=timeout), None
    except Exception as err:  # MemoryError and protocol errors included: one message
        reason = str(err) or type(err).__name__
        raise ClusterError(f"not a Dask scheduler at {scheduler}: {reason}") from None


def _run_dask(spec, store, client, threads, progress) -> None:
    from distributed import as_completed

    context = spec.context()
    slots = max(2, 2 * sum(client.nthreads().values()))  # tasks in flight: bounded memory
    pending = _chunks(spec, store.done)
    tasks = as_completed()

    def submit() -> None:
        chunk = next(pending, None)
        if chunk is not None:
            tasks.add(client.submit(run_chunk, context, chunk, threads, pure=False))

    for _ in range(slots):
        submit()
    for future in tasks:
        rows = future.result()
        store.write(rows)
        if progress is not None:
            progress(len(store.done), store.total)
        submit()


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    overwrite: bool = False,
    progress: Progress | None = None,
) -> SweepOutcome:
    """Run (or resume) a sweep into ``out`` (Parquet, one row per run).

    Parameters
    ----------
    spec : SweepSpec
        The sweep (:func:`load_sweep`).
    out : str or Path
        Results file; chunks are committed in ``<out>.parts/`` meanwhile.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler.
    workers : int, optional
        Start a ``distributed.LocalCluster`` of that many worker processes.
    threads : int, optional
        numba threads per process (default: all cores locally and on a
        remote worker; cores / ``workers`` on a local cluster).
    overwrite : bool
        Discard results of a different sweep at ``out`` instead of refusing.
    progress : callable, optional
        ``progress(runs_done, runs_total)``, called as chunks finish.

    Returns
    -------
    SweepOutcome

    Raises
    ------
    ParameterError
        Both ``scheduler`` and ``workers``, or a bad count.
    StoreError
        ``out`` holds another sweep's results (without ``overwrite``), or
        another process is running a sweep into ``out`` (``<out>.lock``).
    ClusterError
        The cluster cannot be reached or started.
    """
    if scheduler is not None and workers is not None:
        raise ParameterError("--scheduler and --workers: give one of them, not both")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ParameterError(f"--workers = {workers!r}: must be an integer >= 1")
    if threads is not None and not (isinstance(threads, int) and threads >= 1):
        raise ParameterError(f"--threads = {threads!r}: must be an integer >= 1")
    if workers is not None and threads is None:
        threads = max(1, (os.cpu_count() or 1) // workers)
    start = time.perf_counter()
    with StoreLock(Path(out)):  # StoreError at once if another sweep holds out
        store = ResultStore(Path(out), spec, overwrite=overwrite)
        skipped = store.total - store.remaining
        if progress is not None:
            progress(skipped, store.total)
        if store.remaining:
            if scheduler is None and workers is None:
                _run_local(spec, store, threads, progress)
            else:
                client, cluster = _client(scheduler, workers)  # before anything is written
                try:
                    _run_dask(spec, store, client, threads, progress)
                finally:
                    client.close()
                    if cluster is not None:
                        cluster.close()
        table = store.finish()
    statuses: dict[str, int] = {}
    for status in table.column("status").to_pylist():
        statuses[status] = statuses.get(status, 0) + 1
    return SweepOutcome(
        out=store.out,
        total=store.total,
        skipped=skipped,
        ran=store.total - skipped,
        statuses=statuses,
        seconds=time.perf_counter() - start,
    )
