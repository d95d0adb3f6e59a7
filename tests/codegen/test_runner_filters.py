"""The C real-time runner with a scenario's command filter chain.

``servogantry codegen --runner`` generates the chain into the controller's step
(discretised for the runner's rate); its replay of recorded-like inputs commands
and trips exactly as the Python loop's filtered kernel
(``realtime.loop.filtered_control_sample``) does, bit for bit.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from servogantry.cli.codegen import build_runner
from servogantry.codegen.runner import (
    REPLAY_OUTPUT_COLUMNS,
    read_runner_table,
    write_runner_table,
)
from servogantry.controllers.filters import pack_filters
from servogantry.realtime.loop import control_sample, filtered_control_sample
from servogantry.realtime.supervisor import initial_state

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import E2E_SCENARIO

RATE = 1000.0
FILTERS = "command_filters: [{kind: notch, frequency_hz: 150.0, width: 0.3}, " \
          "{kind: low-pass, frequency_hz: 350.0}]\n"  # fmt: skip


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Runner folders generated and built with the chain, by controller."""
    scenario = tmp_path_factory.mktemp("scenario") / "notched.yaml"
    scenario.write_text(E2E_SCENARIO + FILTERS)
    cache = {}

    def get(controller: str):
        if controller not in cache:
            out = tmp_path_factory.mktemp(f"runner-filters-{controller}")
            code = build_runner(
                controller, scenario, rate=RATE, duration=1.0, force_rate=True
            )  # the replay compared at RATE, however it tracks
            code.write(out)
            make = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
            assert make.returncode == 0, make.stdout + make.stderr
            cache[controller] = (code, out)
        return cache[controller]

    return get


def _inputs(code, drift: bool) -> pd.DataFrame:
    """The reference tracked within encoder noise (then drifting away: a trip)."""
    n = 600
    k = np.arange(n)
    ref = code.reference[:n]
    rng = np.random.default_rng(3)
    y = np.round((ref[:, 0] + rng.normal(0.0, 2e-6, n)) / 1e-7) * 1e-7
    if drift:
        y[300:] += 2e-5 * (k[300:] - 300)
    t = k / RATE + rng.uniform(0.0, 5e-5, n)
    return pd.DataFrame({"time": t, "position": y, "sample_time": k / RATE - 2e-4,
                         "reference": ref[:, 0], "reference_velocity": ref[:, 1],
                         "reference_acceleration": ref[:, 2],
                         "applied_command": np.full(n, math.nan)})  # fmt: skip


def _python(code, frame: pd.DataFrame, filtered: bool = True) -> pd.DataFrame:
    """What the Python loop computes on these inputs, with or without the chain."""
    c = code.controller.compiled
    rt = c.runtime()
    fp, fs = pack_filters(code.controller.command_filters, 1.0 / RATE)
    sp = code.supervisor_params.copy()
    ss = initial_state()
    out = np.zeros(2)
    rows = []
    for r in frame.itertuples(index=False):
        ref = np.array([r.reference, r.reference_velocity, r.reference_acceleration])
        args = (r.position, 0.0, ref, r.time, r.sample_time, out, r.applied_command)
        if filtered:
            u = filtered_control_sample(c.kind, c.params, rt.state, c.window_index,
                                        float(c.initial_state[c.window_index + 1]), fp, fs,
                                        c.velocity_params, rt.velocity_state, rt.signals, sp,
                                        ss, *args)  # fmt: skip
        else:
            u = control_sample(c.kind, c.params, rt.state, c.velocity_params, rt.velocity_state,
                               rt.signals, sp, ss, *args)  # fmt: skip
        rows.append((out[0], out[1], u, ss[0], ss[1], ss[2] if ss[0] else math.nan, ss[11]))
    return pd.DataFrame(rows, columns=list(REPLAY_OUTPUT_COLUMNS))


def _c(out: Path, program: str, frame: pd.DataFrame, tmp: Path) -> pd.DataFrame:
    inp, res = tmp / "in.bin", tmp / "out.bin"
    write_runner_table(inp, tuple(frame.columns), frame.to_numpy(dtype=np.float64))
    proc = subprocess.run([str(out / program), "--replay", str(inp), "--out", str(res)],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    names, rows = read_runner_table(res)
    return pd.DataFrame(rows, columns=list(names))


@pytest.mark.parametrize("controller", ["pid", "asmc"])
@pytest.mark.parametrize("drift", [False, True])
def test_the_runner_replays_the_python_loops_filtered_commands(built, controller, drift,
                                                               tmp_path):  # fmt: skip
    code, out = built(controller)
    assert [f["kind"] for f in code.record["command_filters"]] == ["notch", "low-pass"]
    assert "#define SG_CTRL_FILTERED 1" in code.files["sg_runner_config.h"]
    assert "filter_apply" in code.controller.source
    frame = _inputs(code, drift)
    py, c = _python(code, frame), _c(out, code.program, frame, tmp_path)
    for col in REPLAY_OUTPUT_COLUMNS:  # bit for bit (NaN where NaN)
        np.testing.assert_array_equal(c[col].to_numpy(), py[col].to_numpy(), err_msg=col)
    assert (c["tripped"].to_numpy() != 0).any() == drift  # the drift trips it
    # the chain is in the step: without it the same inputs give other commands
    plain = _python(code, frame, filtered=False)
    assert np.max(np.abs(plain["command"].to_numpy() - c["command"].to_numpy())) > 1e-3
