"""Work beyond the documented limits is refused up front, with the figure and the limit.

One check (``simulation.engine.check_work``) guards every run, batch run, sweep,
real-time loop and resampling: memory (2 GiB of samples by default), a time
proxy (1e10 weighted slope evaluations) and the sweep's run count (100 000);
the sub-step count a stiff friction asks for is bounded (100 000 per sample)
before the compiled loop sees it. Each refusal is a ``ParameterError`` raised
before any large allocation, so it is fast and small; the command line exits 2
with the message and no traceback, and ``servogantry run`` exits 1 when a run
diverges (after writing its results).
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml
from text import flat

import servogantry as sg
from servogantry.cli.main import app
from servogantry.controllers import PD, PID
from servogantry.identification import DataError, validate_frame
from servogantry.models.base import ParameterError
from servogantry.models.plant import MAX_SUBSTEPS, substep_count
from servogantry.realtime.loop import check_loop_work
from servogantry.simulation import work_limits
from servogantry.simulation.engine import MAX_MEMORY, check_work, work_limit
from servogantry.sweeps.spec import parse_sweep

#: Generous limit of one adversarial case on a busy machine [s].
CASE_SECONDS = 60
SINES = 200_000


def _refused(call, *match: str) -> str:
    start = time.perf_counter()
    with pytest.raises(ParameterError) as info:
        call()
    assert time.perf_counter() - start < CASE_SECONDS
    text = flat(info.value)
    for part in match:
        assert part in text, text
    return text


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 1e5}, ("1e+09 samples", "GiB of memory", "2 GiB", "duration 100000")),
        ({"Ts": 1e-10, "duration": 1.0}, ("1e+10 samples", "limit of 2 GiB", "Ts = 1e-10")),
        (
            {"integrator": sg.Integrator(substeps=100_000)},
            ("1e+05 sub-steps", "slope evaluations", "limit of 1e+10", "integrator.substeps"),
        ),
        (
            {
                "disturbance": sg.Disturbance(
                    sine_amplitudes=[0.0] * SINES, sine_frequencies=[1.0] * SINES
                )
            },
            ("200000 sines", "limit of 1e+10"),
        ),
        (
            {"friction": sg.LuGre(beta0=1e300, sigma0=1e300)},
            ("friction.beta0 = 1e+300", "sub-steps per sample", "limit of 100000"),
        ),
        ({"axis": sg.Axis(M=1e-300)}, ("axis.M = 1e-300", "limit of 100000")),
        ({"friction": sg.LuGre(beta0=1e24)}, ("2e+08 sub-steps", "limit of 100000")),
        ({"friction": sg.LuGre(sigma0=1e300)}, ("friction.sigma0 = 1e+300", "limit of 100000")),
        ({"duration": 1e200, "Ts": 1e-200}, ("duration / Ts", "1e15")),
    ],
)
def test_simulate_refuses_work_beyond_the_limits(kwargs, match):
    kwargs = {"duration": 10.0, **kwargs}
    _refused(lambda: sg.simulate(PD(), **kwargs), *match)


def test_gantry_and_batch_refuse_work_beyond_the_limits():
    circle = sg.Circle(radius=1e-3, frequency=0.5)
    _refused(lambda: sg.simulate_gantry((PD(), PD()), circle, duration=1e5), "limit of 2 GiB")
    runs = [{"controller": PD(), "duration": 0.01}, {"controller": PD(), "duration": 1e5}]
    _refused(lambda: sg.simulate_batch(runs), "runs[1]", "limit of 2 GiB")
    slow = [{"controller": PD(), "integrator": sg.Integrator(substeps=100_000)}]
    _refused(lambda: sg.simulate_batch(slow), "runs[0]", "slope evaluations", "1e+10")


def test_the_limits_can_be_raised_and_lowered():
    assert work_limit("memory") == MAX_MEMORY
    with work_limits(memory=1e5):
        assert work_limit("memory") == 1e5
        _refused(lambda: sg.simulate(PD(), duration=1.0), "limit of 97.7 KiB")
    assert work_limit("memory") == MAX_MEMORY
    with work_limits(memory=200 * 1024**3):  # the figure only: nothing is allocated
        check_work("x", samples=1e9, values=18)
    with work_limits(evaluations=1e20):
        check_work("x", samples=1e5, values=0, substeps=1e5)
    with pytest.raises(ParameterError, match="memory = -1"), work_limits(memory=-1):
        pass


def test_a_default_run_is_far_below_the_limits():
    result = sg.simulate(PID(), duration=0.05)
    assert result.success


def test_gains_that_overflow_are_refused():
    _refused(lambda: sg.simulate(PID(bandwidth_hz=1e300), duration=0.01),
             "pid", "bandwidth_hz = 1e+300")  # fmt: skip


def test_the_compiled_substep_count_is_bounded():
    fp = sg.LuGre(sigma0=1e300).to_array()
    for speed in (1.0, math.inf, math.nan):
        n = substep_count(np.array([0.0, speed, 0.0]), fp, 1e-4, 10, 0.5)
        assert 10 <= n <= MAX_SUBSTEPS


def _sweep(**data):
    base = {"scenario": "sine", "controllers": ["pid"], "duration": 0.1}
    return lambda: parse_sweep({**base, **data})


def test_sweeps_count_runs_before_expanding():
    grid = {"friction.Fs": {"linspace": [1.1, 2.0, 100_000]},
            "friction.Fc": {"linspace": [0.5, 1.0, 100_000]}}  # fmt: skip
    _refused(_sweep(grid=grid), "10,000,000,000 runs", "limit of 100,000 runs", "--max-runs")
    draws = {"friction.Fs": {"uniform": [1.6, 2.0]}}
    _refused(_sweep(random=draws, samples=10_000_000), "10,000,000 runs", "samples 10000000")
    with work_limits(runs=10):
        _refused(_sweep(grid={"friction.Fs": [1.5, 1.6] * 6}), "12 runs", "limit of 10 runs")


def test_sweeps_refuse_runs_beyond_the_limits_before_running():
    text = _refused(_sweep(duration=1e5, grid={"friction.Fs": [1.5, 2.0]}), "limit of 2 GiB")
    assert "grid.friction.Fs" not in text  # the fixed duration is at fault, not the grid


def test_realtime_refuses_unschedulable_rates_and_huge_logs():
    _refused(lambda: check_loop_work(1e9, 10, in_memory=False), "1e+09 Hz", "100000 Hz")
    _refused(lambda: check_loop_work(1e3, 10**12, in_memory=False), "1e+12 samples", "2 GiB")
    check_loop_work(1e3, 10_000, in_memory=True)


def test_resampling_is_bounded():
    t = np.append(np.arange(2000) * 1e-4, 1e5)  # one sample far from the rest
    frame = pd.DataFrame({"time": t, "command": np.zeros(t.size),
                          "position": 1e-6 * np.sin(np.arange(t.size))})  # fmt: skip
    start = time.perf_counter()
    with pytest.raises(DataError) as info:
        validate_frame(frame, source="bad.csv")
    assert time.perf_counter() - start < CASE_SECONDS
    text = flat(info.value)
    assert "bad.csv: resampling 100000 s" in text and "limit of 2 GiB" in text


# --- the command line --------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    """One command in a fresh interpreter: (exit code, output); time and memory bounded."""
    proc = subprocess.run(
        [sys.executable, "-c", "from servogantry.cli.main import main; main()", *args],
        capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "400"},
    )  # fmt: skip
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    assert peak_kib < 1.5 * 1024**2, f"peak RSS {peak_kib} KiB"
    assert "Traceback" not in proc.stdout + proc.stderr
    return proc


def test_cli_refuses_work_beyond_the_limits(tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text(yaml.safe_dump({"duration": 1e5}))
    sweep = tmp_path / "huge.yaml"
    sweep.write_text(yaml.safe_dump({"scenario": "sine", "controllers": ["pid"], "grid": {
        "friction.Fs": {"linspace": [1.1, 2.0, 100_000]},
        "friction.Fc": {"linspace": [0.5, 1.0, 100_000]}}}))  # fmt: skip
    data = tmp_path / "far.csv"
    t = np.append(np.arange(2000) * 1e-4, 1e5)
    frame = {"time": t, "command": np.zeros(t.size), "position": 1e-6 * np.sin(np.arange(t.size))}
    pd.DataFrame(frame).to_csv(data, index=False)
    cases = [
        (["run", str(scenario), "--out", str(tmp_path / "r")], ("limit of 2 GiB", "1e+09 samples")),
        (["sweep", str(sweep), "--dry-run"], ("10,000,000,000 runs", "limit of 100,000")),
        (["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--rate", "1e9"], ("--rate",)),
        (["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--duration", "1e9"],
         ("1e+13 samples", "limit of 2 GiB")),  # at the design rate, 10 kHz
        # the reading layer refuses the 1e5 s step as a gap (GAP_FACTOR) before any
        # resampling is sized; the resampling limit itself: test_resampling_is_bounded
        (["identify", "plant", str(data), "--out", str(tmp_path / "p.yaml")],
         ("far.csv: a gap of 99999.8 s", "before line 2002 at t = 100000 s")),
    ]  # fmt: skip
    for args, match in cases:
        proc = _cli(*args)
        text = flat(proc.stdout + proc.stderr)
        assert proc.returncode == 2, (args, text)
        for part in match:
            assert part in text, (args, text)


def test_cli_run_raises_the_limit_on_request(runner, tmp_path):
    out = tmp_path / "r"
    args = ["run", "sine", "--controllers", "pd", "--out", str(out), "--no-figures",
            "--traces", "none"]  # fmt: skip
    result = runner.invoke(app, [*args, "--max-memory", "1e-5"])
    assert result.exit_code == 2 and "limit of 10.5 KiB" in flat(result.output)
    assert runner.invoke(app, [*args, "--max-memory", "nan"]).exit_code == 2


def test_cli_run_exits_1_when_a_run_diverges(runner, tmp_path):
    scenario = tmp_path / "unstable.yaml"
    scenario.write_text(yaml.safe_dump({
        "name": "unstable", "duration": 0.2, "axis": {"u_max": 1e6},
        "gains": {"pd": {"bandwidth_hz": 1e4}, "pid": {"bandwidth_hz": 40.0}},
    }))  # fmt: skip
    out = tmp_path / "r"
    result = runner.invoke(app, ["run", str(scenario), "--controllers", "pd,pid", "--out",
                                 str(out), "--no-figures", "--traces", "none"])  # fmt: skip
    text = flat(result.output)
    assert result.exit_code == 1, text
    assert "diverged: pd [bandwidth]" in text and "diverged: pid" not in text
    assert (out / "metrics.json").is_file()  # what it has is written first


def _write_sweep(path, **data):
    path.write_text(yaml.safe_dump({"scenario": "sine", "controllers": ["pd"], "duration": 0.05,
                                    "fixed": {"axis.u_max": 1e6}, **data}))  # fmt: skip
    return path


def test_cli_sweep_exits_0_unless_every_run_failed(runner, tmp_path):
    mixed = _write_sweep(tmp_path / "mixed.yaml", grid={"gains.pd.bandwidth_hz": [40.0, 1e4]})
    result = runner.invoke(app, ["sweep", str(mixed), "--out", str(tmp_path / "m.parquet")])
    assert result.exit_code == 0, result.output
    assert "1 OK" in flat(result.output)
    failed = _write_sweep(tmp_path / "failed.yaml", grid={"gains.pd.bandwidth_hz": [1e4, 2e4]})
    result = runner.invoke(app, ["sweep", str(failed), "--out", str(tmp_path / "f.parquet")])
    assert result.exit_code == 1, result.output
    assert "every run failed" in flat(result.output)


def test_force_response_bounds_its_substeps_before_compiling():
    # tolerance: none, a refusal; sigma0 = 1e300 once overflowed the compiled int cast
    from servogantry.friction import LuGre, force_response

    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ParameterError, match=r"sub-steps needed .* the limit is 1e\+09"):
        force_response(LuGre(sigma0=1e300, beta0=1e300), t, np.ones_like(t))
    assert np.isfinite(force_response(LuGre(), t, 1e-3 * np.sin(t))).all()


def test_virtual_hw_refuses_a_rate_it_cannot_serve(runner):
    out = runner.invoke(app, ["virtual-hw", "--port", "0", "--rate", "1e9"])
    assert out.exit_code == 2
    assert "Traceback" not in out.output
    assert "--rate" in flat(out.output) and "100000 Hz" in flat(out.output)
