"""Results round-trip through Parquet, CSV, pandas (results.py)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from engine_runs import TS, positive_feedback

from servogantry import PD, SimulationResult, simulate
from servogantry.simulation import CORE_SIGNALS


@pytest.fixture(scope="module")
def short_run():
    return simulate(PD(), duration=0.2, Ts=TS, metadata={"scenario": "sine"})


@pytest.fixture(scope="module")
def diverged_run():
    return simulate(duration=1.0, Ts=TS, **positive_feedback())


def assert_same_result(a: SimulationResult, b: SimulationResult):
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.signals, b.signals)
    assert a.signal_names == b.signal_names
    assert a.status == b.status
    assert a.params == b.params
    assert a.stats == b.stats
    assert a.version == b.version


@pytest.mark.parametrize("which", ["short_run", "diverged_run"])
def test_parquet_round_trip_is_exact(which, request, tmp_path):
    result = request.getfixturevalue(which)
    path = result.to_parquet(tmp_path / "run.parquet")
    assert_same_result(SimulationResult.read_parquet(path), result)


def test_csv_round_trip_is_exact(short_run, tmp_path):
    path = short_run.to_csv(tmp_path / "run.csv")
    with path.open() as fh:
        header = fh.readline()
    assert header.strip() == ",".join(["time", *short_run.signal_names])  # one plain header
    meta = json.loads(path.with_suffix(".json").read_text())  # metadata beside the CSV
    assert {k: meta[k] for k in short_run.metadata()} == json.loads(
        json.dumps(short_run.metadata())
    )
    assert meta["params"]["metadata"]["scenario"] == "sine"
    # plain read_csv, no options; %.17g floats read back exactly
    df = pd.read_csv(path).set_index("time")
    assert tuple(df.columns) == short_run.signal_names
    np.testing.assert_array_equal(df.index.to_numpy(), short_run.time)
    np.testing.assert_array_equal(df.to_numpy(), short_run.signals)


def test_to_pandas_has_every_signal(short_run):
    df = short_run.to_pandas()
    assert tuple(df.columns) == CORE_SIGNALS  # PD logs no internal signals
    assert df.index.name == "time"
    np.testing.assert_array_equal(df.index.to_numpy(), short_run.time)
    np.testing.assert_array_equal(df["position"].to_numpy(), short_run["position"])
    assert df.attrs["params"] == short_run.params
    assert df.attrs["status"] == "OK"
    with pytest.raises(KeyError, match="no signal 'nope'"):
        short_run["nope"]
