"""Sweeps against hostile peers and concurrent writers (docs/sweeps.md).

Spec: ``--scheduler`` pointed at a TCP service that is not a Dask scheduler
(one that answers garbage, one that accepts and says nothing) ends with
exit 2 and "not a Dask scheduler at tcp://...: <reason>" in bounded time and
memory, leaving no ``<out>.parts`` (nor lock) behind; two sweeps on one
``--out`` at once: the second is refused at once ("another sweep holds
<out> (pid N)", exit 2), and the result holds every run_id exactly once.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest
import yaml
from text import flat

from servogantry.sweeps.store import StoreError, StoreLock

CLI = [sys.executable, "-c", "from servogantry.cli.main import app; app()"]
SMALL = {"controllers": ["pd"], "duration": 0.05, "grid": {"axis.M": [0.9, 1.1]}}
# 48 runs of 0.5 s in 24 chunks: several seconds, far longer than a process start
LONG = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.5, "seed": 5,
    "samples": 8, "grid": {"friction.Fs": [1.2, 1.5, 1.8]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}}, "chunk_size": 2,
}  # fmt: skip


def _write(path, data: dict):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


class _FakeService:
    """A plain TCP server on loopback: answers garbage, or accepts and says nothing."""

    def __init__(self, garbage: bool) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.garbage = garbage
        self.conns: list[socket.socket] = []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.garbage:
                with contextlib.suppress(OSError):
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 8)

    def close(self) -> None:
        self.sock.close()
        for conn in self.conns:
            conn.close()


def _run_measured(command, env, timeout=120):
    """Run ``command``; (returncode, output, seconds, peak RSS in MB) of that child only."""
    start = time.monotonic()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    timer = threading.Timer(timeout, proc.kill)
    timer.start()
    try:
        output = proc.stdout.read().decode()
        _, status, usage = os.wait4(proc.pid, 0)
    finally:
        timer.cancel()
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, flat(output), time.monotonic() - start, usage.ru_maxrss / 1024


@pytest.mark.parametrize("garbage", [True, False], ids=["garbage", "silent"])
def test_scheduler_that_is_not_dask_is_a_clear_error(tmp_path, garbage):
    sweep = _write(tmp_path / "s.yaml", SMALL)
    out = tmp_path / "s.parquet"
    service = _FakeService(garbage)
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s", "COLUMNS": "200"}
    address = f"tcp://127.0.0.1:{service.port}"
    try:
        code, output, seconds, rss_mb = _run_measured(
            [*CLI, "sweep", str(sweep), "--out", str(out), "--scheduler", address], env
        )
    finally:
        service.close()
    assert code == 2, output
    assert f"not a Dask scheduler at {address}:" in output, output
    assert "Traceback" not in output and "MemoryError" not in output, output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]  # no .parts, no .lock
    assert seconds < 60  # 2 s of handshake timeout plus the interpreter's start
    # bound: far below the 3 EiB once asked for; a cold numba cache compiles here (~1.1 GB)
    assert rss_mb < 1500, f"peak RSS {rss_mb:.0f} MB"


def test_second_concurrent_sweep_is_refused_and_the_result_is_complete(tmp_path):
    sweep = _write(tmp_path / "long.yaml", LONG)
    out = tmp_path / "long.parquet"
    command = [*CLI, "sweep", str(sweep), "--out", str(out), "--threads", "1"]
    env = {**os.environ, "COLUMNS": "200"}
    procs = [
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
        for _ in range(2)
    ]
    outputs = []
    for proc in procs:
        stdout, _ = proc.communicate(timeout=600)
        outputs.append(flat(stdout.decode()))
    codes = [proc.returncode for proc in procs]
    assert sorted(codes) == [0, 2], outputs
    winner, loser = (0, 1) if codes[0] == 0 else (1, 0)
    assert f"another sweep holds {out} (pid {procs[winner].pid})" in outputs[loser], outputs
    assert "Traceback" not in outputs[loser]
    ids = pd.read_parquet(out, columns=["run_id"])["run_id"].tolist()
    assert ids == list(range(48))  # every run exactly once
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.parquet", "long.yaml"]


def test_lock_is_exclusive_and_released(tmp_path):
    out = tmp_path / "r.parquet"
    with StoreLock(out) as lock:
        assert lock.path.read_text().strip() == str(os.getpid())
        with pytest.raises(StoreError, match=rf"another sweep holds .* \(pid {os.getpid()}\)"):
            StoreLock(out).acquire()
    assert not lock.path.exists()
    with StoreLock(out):  # free again
        pass
