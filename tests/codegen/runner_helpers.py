"""Helpers of the C runner's tests (test_runner*.py): the rate, loopback addresses, the
Python loop's replay of the runner's inputs. The fixtures they share are in conftest.py."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.codegen.runner import REPLAY_OUTPUT_COLUMNS
from servogantry.controllers.velocity import bridge_gap, gap_periods
from servogantry.realtime.loop.runner import control_sample
from servogantry.realtime.supervisor import initial_state, supervisor_step, supervisor_trip

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import LOOPBACK

#: The runners' loop rate in these tests [Hz].
RATE = 1000.0


def loopback_url(host: str, port: int) -> str:
    """``udp://host:port`` for the tests, which talk to loopback only."""
    if host != LOOPBACK:
        raise AssertionError(f"the tests use {LOOPBACK} only, not {host!r}")
    return f"udp://{host}:{port}"


def python_replay(code, frame: pd.DataFrame) -> pd.DataFrame:
    """What ``RealtimeLoop`` computes on these inputs: ``control_sample`` per row; a row whose
    ``fresh`` is 0 (a stale period, ``--stale hold``) steps the supervisor alone with the
    controller's held output, and the first fresh row after a gap in sample time has the
    velocity estimator span it, as the loop does."""
    c = code.controller.compiled
    rt = c.runtime()
    sp = code.supervisor_params.copy()
    ss = initial_state()
    out = np.zeros(2)
    out[1] = rt.velocity  # the velocity estimate before the first step
    rows = []
    req = frame["trip_request"] if "trip_request" in frame else np.zeros(len(frame))
    req_t = frame["trip_request_time"] if "trip_request_time" in frame else frame["time"]
    fresh = frame["fresh"].to_numpy() if "fresh" in frame else np.ones(len(frame))
    T = 1.0 / code.rate
    last_ty = -math.inf  # the last fresh row's sample time [s]
    for i, r in enumerate(frame.itertuples(index=False)):
        if req[i] > 0:
            supervisor_trip(sp, ss, int(req[i]), float(req_t[i]))
        if fresh[i] == 0.0:  # stale: out keeps the last step's controller output, velocity
            u = supervisor_step(sp, ss, r.time, r.position, r.sample_time, r.reference, out[0],
                                r.applied_command)  # fmt: skip
            tripped = ss[0] != 0.0
            rows.append((out[0], out[1], u, ss[0], ss[1], ss[2] if tripped else math.nan, ss[11]))
            continue
        if r.sample_time - last_ty > 1.5 * T:  # after a gap: the estimator spans it
            bridge_gap(c.velocity_params, rt.velocity_state, r.position,
                       gap_periods(r.sample_time, last_ty, T))  # fmt: skip
        last_ty = r.sample_time
        ref = np.array([r.reference, r.reference_velocity, r.reference_acceleration])
        u = control_sample(c.kind, c.params, rt.state, c.velocity_params, rt.velocity_state,
                           rt.signals, sp, ss, r.position, 0.0, ref, r.time, r.sample_time,
                           out, r.applied_command)  # fmt: skip
        tripped = ss[0] != 0.0
        rows.append((out[0], out[1], u, ss[0], ss[1], ss[2] if tripped else math.nan, ss[11]))
    return pd.DataFrame(rows, columns=list(REPLAY_OUTPUT_COLUMNS))
