"""``servogantry sweep`` end to end: resume after kill -9, divergence, traces, refusal.

Spec (docs/sweeps.md): one row per run (inputs, metrics, status, reason);
results are committed in chunks as they finish; after ``kill -9`` mid-sweep,
rerunning the same command completes the sweep without redoing finished
runs, with no duplicate and no missing row, and the rows equal those of an
uninterrupted sweep; a diverged run is a row with a non-ok status and a
reason, never an exception; rerunning a finished sweep does nothing.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml
from text import flat

import servogantry
from servogantry.cli.main import app
from servogantry.simulation.scenario import BUILTIN_SCENARIOS
from servogantry.sweeps.runner import run_sweep
from servogantry.sweeps.spec import load_sweep

CLI = [sys.executable, "-c", "from servogantry.cli.main import app; app()"]


def _write(path, data: dict):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# 48 runs of 0.5 s in 24 chunks: a few seconds, long enough to be killed midway
KILL_SWEEP = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.5, "steady_after": 0.2,
    "seed": 5, "samples": 8, "grid": {"friction.Fs": [1.2, 1.5, 1.8]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}, "sensor.noise_rms": {"uniform": [0, 2e-8]}},
    "chunk_size": 2,
}  # fmt: skip


def test_kill_9_then_resume_completes_without_duplicates(tmp_path):
    sweep = _write(tmp_path / "kill.yaml", KILL_SWEEP)
    out = tmp_path / "killed.parquet"
    parts = tmp_path / "killed.parquet.parts"
    command = [*CLI, "sweep", str(sweep), "--out", str(out)]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    try:
        while len(list(parts.glob("part-*.parquet"))) < 2:  # at least one chunk committed
            assert proc.poll() is None, f"sweep ended early: {proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, "no chunk committed in time"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists(), "the sweep finished before it could be killed"
    committed = len(list(parts.glob("part-*.parquet")))
    assert 2 <= committed < 24

    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr + resumed.stdout
    assert "already done" in flat(resumed.stdout)
    assert not parts.exists()

    reference = tmp_path / "reference.parquet"
    run_sweep(load_sweep(sweep), reference)
    killed, whole = pd.read_parquet(out), pd.read_parquet(reference)
    assert killed["run_id"].tolist() == list(range(48))  # each run exactly once, in order
    assert (killed["status"] == "OK").all()
    pd.testing.assert_frame_equal(killed, whole)

    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "nothing to do" in flat(again.stdout)


def test_rows_match_single_simulations(tmp_path):
    """Each row's metrics are those of ``simulate`` with the swept values applied."""
    sweep = _write(tmp_path / "s.yaml", {
        "scenario": "mismatch", "controllers": ["pid", "asmc"], "duration": 0.1,
        "steady_after": 0.05, "grid": {"friction.Fs": [1.6, 2.4], "gains.asmc.l0": [5, 20]},
        "trace_every": 10,
    })  # fmt: skip
    out = tmp_path / "s.parquet"
    outcome = run_sweep(load_sweep(sweep), out)
    assert outcome.total == outcome.ran == 6 and outcome.statuses == {"OK": 6}
    frame = pd.read_parquet(out)
    base = BUILTIN_SCENARIOS["mismatch"]
    for _, row in frame.iloc[[1, 5]].iterrows():
        gains = {} if row["controller"] == "pid" else {"l0": row["gains.asmc.l0"]}
        sc = base.model_copy(update={"friction": base.friction.replace(Fs=row["friction.Fs"]),
                                     "duration": 0.1})  # fmt: skip
        kwargs = sc.simulate_kwargs()
        kwargs.pop("metadata")
        result = servogantry.simulate(servogantry.controllers.CONTROLLERS[row["controller"]](
            **gains), **kwargs)  # fmt: skip
        metrics = servogantry.tracking_metrics(result, steady_after=0.05)
        for name, value in metrics.items():
            assert row[name] == pytest.approx(value, rel=1e-12, abs=1e-18), name
        np.testing.assert_array_equal(row["trace.error"], result["error"][::10])
        np.testing.assert_array_equal(row["trace.time"], result.time[::10])
    assert len(frame["trace.command"][0]) == 100


def test_divergence_is_reported_not_raised(tmp_path, runner):
    sweep = _write(tmp_path / "div.yaml", {
        "scenario": "sine", "controllers": ["pid"], "duration": 0.1, "steady_after": 0.05,
        "fixed": {"axis.u_max": 1.0e6},  # no amplifier clipping: the command can run away
        "grid": {"gains.pid.bandwidth_hz": [40, 4000]},
        "command_limit": 1000.0,
    })  # fmt: skip
    out = tmp_path / "div.parquet"
    result = runner.invoke(app, ["sweep", str(sweep), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "1 COMMAND_LIMIT, 1 OK" in flat(result.output)
    frame = pd.read_parquet(out)
    assert frame["status"].tolist() == ["OK", "COMMAND_LIMIT"]
    assert frame["reason"][0] == ""
    assert "command_limit at t = " in frame["reason"][1]
    assert frame["samples"][1] < 1000

    limit = _write(tmp_path / "limit.yaml", {
        "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1,
        "position_limit": 1e-5,  # the 1 mm sine leaves +-10 µm within milliseconds
    })  # fmt: skip
    result = runner.invoke(app, ["sweep", str(limit), "--out", str(tmp_path / "limit.parquet")])
    assert result.exit_code == 1, result.output  # every run failed (the rows are written)
    frame = pd.read_parquet(tmp_path / "limit.parquet")
    assert (frame["status"] == "POSITION_LIMIT").all()
    assert frame["reason"].str.contains("position beyond position_limit at t = ").all()


def test_other_sweep_refused_then_overwritten(tmp_path, runner):
    first = _write(tmp_path / "a.yaml", {"controllers": ["pd"], "duration": 0.05})
    second = _write(tmp_path / "b.yaml", {"controllers": ["pd"], "duration": 0.1})
    out = str(tmp_path / "r.parquet")
    assert runner.invoke(app, ["sweep", str(first), "--out", out]).exit_code == 0
    refused = runner.invoke(app, ["sweep", str(second), "--out", out])
    assert refused.exit_code == 2
    assert "holds the results of a different sweep" in flat(refused.output)
    assert "--overwrite" in refused.output
    done = runner.invoke(app, ["sweep", str(second), "--out", out, "--overwrite"])
    assert done.exit_code == 0, done.output
    assert pd.read_parquet(out)["samples"].tolist() == [1000]


def test_usage_errors(tmp_path, runner):
    sweep = _write(tmp_path / "a.yaml", {"controllers": ["pd"], "duration": 0.05})
    both = runner.invoke(app, ["sweep", str(sweep), "--workers", "2", "--scheduler",
                               "tcp://127.0.0.1:1"])  # fmt: skip
    assert both.exit_code == 2 and "give one of them" in flat(both.output)
    csv = runner.invoke(app, ["sweep", str(sweep), "--out", str(tmp_path / "r.csv")])
    assert csv.exit_code == 2 and "must end in .parquet" in flat(csv.output)
    dry = runner.invoke(app, ["sweep", str(sweep), "--dry-run", "--out", str(tmp_path / "d.pq")])
    assert dry.exit_code == 0 and "1 runs" in flat(dry.output)
    assert not (tmp_path / "d.pq").exists()
