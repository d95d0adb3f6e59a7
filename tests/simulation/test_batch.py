"""Batch runs: equal to single runs, parallel, divergence recorded per run."""

from __future__ import annotations

import math

import numpy as np
import pytest

import servogantry as sg
from servogantry.controllers import ASMC, PID, SMC
from servogantry.simulation.batch import METRIC_NAMES, simulate_batch
from servogantry.simulation.results import Status


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


RUNS = [
    {"controller": ASMC(), "duration": 1.2, "sensor": sg.Sensor(noise_rms=2e-8, seed=3)},
    {"controller": PID(), "duration": 0.3, "friction": sg.Dahl(), "Ts": 2e-4},
    {
        "controller": SMC(),
        "duration": 0.4,
        "sensor": sg.Sensor(delay_samples=2, seed=5, noise_rms=1e-8),
        "disturbance": sg.Disturbance(step_times=(0.1,), step_forces=(0.5,)),
        "integrator": sg.Integrator(method="dp5", substeps=1),
    },
    {"controller": PID(), "duration": 0.2, "friction": sg.Stribeck(), "axis": sg.Axis(M=1.3)},
]


@pytest.fixture(scope="module")
def batch_rows():
    return simulate_batch(RUNS, trace_every=1)


@pytest.mark.parametrize("index", range(len(RUNS)))
def test_batch_run_equals_single_run_exactly(batch_rows, index):
    run = RUNS[index]
    single = sg.simulate(**run)
    row = batch_rows[index]
    metrics = sg.tracking_metrics(single)
    for name in METRIC_NAMES:
        assert _same(row[name], metrics[name]), name
    assert row["status"] == single.status.name.lower() == "ok"
    assert row["samples"] == single.time.size
    assert row["rhs_evaluations"] == single.stats["rhs_evaluations"]
    for name in ("reference", "position", "error", "command"):
        np.testing.assert_array_equal(row["trace"][name], single[name])
    np.testing.assert_array_equal(row["trace"]["time"], single.time)


def test_decimated_trace_takes_every_nth_sample():
    run = RUNS[1]
    (row,) = simulate_batch([run], trace_every=7)
    single = sg.simulate(**run)
    np.testing.assert_array_equal(row["trace"]["position"], single["position"][::7])
    np.testing.assert_allclose(row["trace"]["time"], single.time[::7], rtol=0, atol=1e-15)


def test_thread_count_and_chunking_do_not_change_results(batch_rows):
    rows = simulate_batch(RUNS, threads=1, chunk_size=3, trace_every=1)
    for a, b in zip(rows, batch_rows, strict=True):
        for name in METRIC_NAMES:
            assert _same(a[name], b[name])
        np.testing.assert_array_equal(a["trace"]["command"], b["trace"]["command"])


def test_divergence_is_reported_per_run_not_raised():
    good = {"controller": PID(), "duration": 0.2}
    runs = [
        good,
        {**good, "position_limit": 1e-4},  # the 1 mm sine leaves +-0.1 mm
        {**good, "command_limit": 1e-3},  # any real command exceeds 1 mV
        {  # bristle stiffness far beyond what one unguarded RK4 step per period can take
            **good,
            "friction": sg.LuGre(sigma0=1e10, beta0=1e10),
            "integrator": sg.Integrator(substeps=1, max_rate_step=0.0),
        },
        good,
    ]
    rows = simulate_batch(runs)
    statuses = [r["status"] for r in rows]
    assert statuses[0] == statuses[-1] == "ok"
    assert statuses[1] == Status.POSITION_LIMIT.name.lower()
    assert statuses[2] == Status.COMMAND_LIMIT.name.lower()
    assert statuses[3] in {"non_finite_state", "position_limit"}
    for row in rows[1:4]:
        assert (
            row["reason"].startswith(("diverged", "position limit")) and " at t = " in row["reason"]
        )
        assert 0 <= row["samples"] < 2000
    assert rows[0] == {**rows[-1]}  # the good runs around the bad ones are untouched
    single = sg.simulate(**runs[1])
    assert single.status == Status.POSITION_LIMIT and single.time.size == rows[1]["samples"]


@pytest.mark.parametrize(
    ("run", "match"),
    [
        ({"controller": PID(), "speed": 3}, r"runs\[0\] has unknown key\(s\) \['speed'\]"),
        ({"duration": 1.0}, r"runs\[0\] needs a 'controller'"),
        ({"controller": PID(), "duration": -1.0}, r"runs\[0\].*duration = -1.0"),
        ({"controller": PID(), "command_limit": 0.0}, r"runs\[0\].*command_limit = 0.0"),
        ({"controller": PID(), "initial_state": (0.0, 1.0)}, r"runs\[0\].*initial_state"),
    ],
)
def test_bad_runs_are_refused_before_anything_runs(run, match):
    with pytest.raises(sg.ParameterError, match=match):
        simulate_batch([run])


def test_bad_options_are_refused():
    with pytest.raises(sg.ParameterError, match="trace_every"):
        simulate_batch([RUNS[1]], trace_every=-1)
    with pytest.raises(sg.ParameterError, match="threads"):
        simulate_batch([RUNS[1]], threads=0)
    with pytest.raises(sg.ParameterError, match="steady_after"):
        simulate_batch([RUNS[1]], steady_after=float("nan"))


def test_progress_reaches_one():
    seen = []
    simulate_batch([RUNS[1]] * 3, chunk_size=2, progress=seen.append)
    assert seen == [2 / 3, 1.0]
