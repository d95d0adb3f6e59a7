"""Sweeps on Dask (sweeps/runner.py): a real ``distributed.LocalCluster`` on loopback.

Spec: ``--scheduler tcp://HOST:PORT`` runs each chunk as one task on the
cluster and ``--workers N`` starts a local cluster of N processes; the rows
equal those of the local run, row for row and value for value (traces too).
"""

from __future__ import annotations

import dask
import distributed
import numpy as np
import pandas as pd
import pytest
import yaml
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.sweeps.runner import run_sweep
from servogantry.sweeps.spec import load_sweep

SWEEP = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1, "steady_after": 0.05,
    "seed": 3, "samples": 3, "grid": {"friction.Fs": [1.2, 1.8], "gains.asmc.l0": [10, 20]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}, "sensor.noise_rms": {"uniform": [0, 2e-8]},
               "sensor.seed": {"integers": [0, 100]}},
    "trace_every": 50, "chunk_size": 2,
}  # fmt: skip
TRACES = ["trace.time", "trace.reference", "trace.position", "trace.error", "trace.command"]


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("dask") / "sweep.yaml"
    path.write_text(yaml.safe_dump(SWEEP, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def local(sweep_file):
    out = sweep_file.with_name("local.parquet")
    run_sweep(load_sweep(sweep_file), out)
    return pd.read_parquet(out)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
        dashboard_address=None,
    ) as c:  # fmt: skip
        yield c


def _assert_same(frame: pd.DataFrame, local: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(frame.drop(columns=TRACES), local.drop(columns=TRACES))
    for column in TRACES:
        for a, b in zip(frame[column], local[column], strict=True):
            np.testing.assert_array_equal(a, b)


def test_dask_scheduler_equals_local(sweep_file, local, cluster):
    out = sweep_file.with_name("dask.parquet")
    result = CliRunner(env={"COLUMNS": "400"}).invoke(
        app, ["sweep", str(sweep_file), "--out", str(out), "--scheduler", cluster.scheduler_address]
    )
    assert result.exit_code == 0, result.output
    assert "18 runs" in flat(result.output)
    frame = pd.read_parquet(out)
    assert frame["run_id"].tolist() == list(range(18))
    assert len(local) == 18 and (local["status"] == "OK").all()
    _assert_same(frame, local)


def test_dask_resumes_a_local_sweep(sweep_file, local, cluster):
    """Parts written locally are skipped on the cluster: the stores are one format."""
    spec = load_sweep(sweep_file)
    out = sweep_file.with_name("mixed.parquet")
    from servogantry.sweeps.runner import _chunks, run_chunk
    from servogantry.sweeps.store import ResultStore

    store = ResultStore(out, spec)
    first = next(_chunks(spec, set()))
    store.write(run_chunk(spec.context(), first))
    outcome = run_sweep(spec, out, scheduler=cluster.scheduler_address)
    assert (outcome.skipped, outcome.ran) == (2, 16)
    _assert_same(pd.read_parquet(out), local)


def test_dask_local_cluster_with_workers(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({"controllers": ["pd", "pid"], "duration": 0.05,
                                    "grid": {"axis.M": [0.9, 1.1]}}))  # fmt: skip
    out = tmp_path / "w.parquet"
    outcome = run_sweep(load_sweep(path), out, workers=1)
    assert outcome.ran == 4 and outcome.statuses == {"OK": 4}
    reference = tmp_path / "ref.parquet"
    run_sweep(load_sweep(path), reference)
    pd.testing.assert_frame_equal(pd.read_parquet(out), pd.read_parquet(reference))


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    path = tmp_path / "u.yaml"
    path.write_text(yaml.safe_dump({"controllers": ["pd"], "duration": 0.05}))
    from servogantry.sweeps.runner import ClusterError

    with (
        dask.config.set({"distributed.comm.timeouts.connect": "1s"}),
        pytest.raises(ClusterError, match="cannot connect"),
    ):
        run_sweep(load_sweep(path), tmp_path / "u.parquet", scheduler="tcp://127.0.0.1:9")
