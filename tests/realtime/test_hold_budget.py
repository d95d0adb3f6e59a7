"""The tolerated hold (``realtime.hold_budget``): the default ``--max-late``.

Spec: the controller simulated with its command held (zero-order, the
controller not stepped: the stale policy) from the worst instants of the
reference; the longest hold whose error stays within the following-error
limit, found by bisection to one period; ``max_late = H - T``, 0 when the
bound breaks anyway. Checked against the deployed loop (``simulate_supervised``
with a ``stale`` fault) and against an explicit hand loop (the stage, the
controller runtime's step, the supervisor's clamp and rate limit written out
in numpy), on 1 kHz runs of the built-in sine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from servogantry.models.base import ParameterError
from servogantry.realtime import FaultSchedule, SupervisorConfig, parse_fault, simulate_supervised
from servogantry.realtime.hold_budget import RECOVERY, _HeldLoop, tolerated_hold
from servogantry.realtime.simulate import compile_for
from servogantry.realtime.virtual_hw.stage import VirtualStage
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

T = 1e-3
SINE = BUILTIN_SCENARIOS["sine"].model_copy(update={"duration": 1.6})
REC = int(np.ceil(RECOVERY / T))
#: Limits no run here reaches: only the error is judged (rule 6 off in effect).
UNREACHED = SupervisorConfig(position_min=-1.0, position_max=1.0, following_error_max=1.0,
                             stale_timeout=100.0, max_speed=100.0,
                             amplifier_tolerance=None)  # fmt: skip


def hand_error(sc, start: int, k: int) -> float:
    """Largest |true position - reference| over samples ``start .. start + k + REC`` of
    the PID at 1 kHz whose samples ``start .. start + k - 1`` are stale (not stepped); the
    first fresh sample after them has its velocity difference span the gap, as the loop's."""
    stage = VirtualStage(sc, step=T)
    rt = compile_for(sc, "pid", T).runtime()
    n = int(round(sc.duration / T))
    ref = sc.trajectory.sample(np.arange(n) * T)
    u_max, du = sc.axis.u_max, SupervisorConfig().rate_max * T  # the clamp, the rate limit
    u_prev = uc = worst = 0.0
    stage.apply(0.0)
    for j in range(min(start + k + REC, n)):
        stage.advance(j * T)
        if j >= start:
            worst = max(worst, abs(stage.x[0] - ref[j, 0]))
        if not start <= j < start + k:
            y = stage.measure()
            if k and j == start + k:  # after the hold: the difference spans its k + 1 periods
                vs = rt.velocity_state
                vs[0] = y - (y - vs[0]) / (k + 1)
            uc = rt.step(y, j * T, ref[j])
        u = float(np.clip(np.clip(uc, -u_max, u_max), u_prev - du, u_prev + du))
        stage.apply(u)
        u_prev = u
    return worst


def held_loop_error(sc, start: int, k: int) -> float:
    loop = _HeldLoop(sc, "pid", T, SupervisorConfig(), "x")
    loop.run(start)
    return loop.run(start + k + REC, stale=k)


@pytest.mark.parametrize(("start", "k"), [(500, 0), (500, 30), (1300, 12)])
def test_held_loop_is_the_deployed_loop_with_stale_samples(start, k):
    # the deployed loop in simulated time: the stage's sample frozen for k periods
    faults = ()
    if k:
        faults = (parse_fault(f"stale@{(start - 0.5) * T}-{(start + k - 0.5) * T}"),)
    r = simulate_supervised(SINE, "pid", Ts=T, supervisor=UNREACHED,
                            faults=FaultSchedule(faults=faults), max_late=math.inf)  # fmt: skip
    assert r.stale_samples == k and not r.supervisor.tripped
    log = r.log
    stale_rows = log.index[log["fresh"] == 0]
    assert list(stale_rows) == list(range(start, start + k))
    # never fed to the controller: its output stays that of the last fresh sample
    held = log["controller_command"].to_numpy()
    assert (held[start : start + k] == held[start - 1]).all()
    window = slice(start, start + k + REC)
    truth = r.truth["position"].to_numpy()[window]
    deployed = np.abs(truth - log["reference"].to_numpy()[window]).max()
    assert held_loop_error(SINE, start, k) == pytest.approx(deployed, abs=1e-12)
    assert hand_error(SINE, start, k) == pytest.approx(deployed, abs=1e-12)


def test_tolerated_hold_matches_a_linear_scan_of_the_hand_loop():
    fe = 20e-6
    budget = tolerated_hold(SINE, "pid", 1 / T, following_error_max=fe)
    starts = [round(t / T) for t in budget.instants]
    # the worst instants: the largest |acceleration| and the reversals of the sine (0.5, 1.5 s)
    assert starts[0] == pytest.approx(500, abs=2) and starts[-1] == pytest.approx(1500, abs=2)
    tolerated = []
    for start in starts:  # the longest run of held periods that keeps the bound, one by one
        k = 0
        while hand_error(SINE, start, k + 1) <= fe:
            k += 1
        tolerated.append(k)
    k_hand = min(tolerated)
    assert k_hand > 0
    # bisection to one period: the same count (the error grows with the hold here)
    assert budget.held_periods == k_hand
    assert budget.max_late == pytest.approx(k_hand * T) and budget.hold == pytest.approx(
        (k_hand + 1) * T
    )
    assert budget.worst_error <= fe
    assert f"{k_hand} held period(s)" in budget.statement and "max_late" in budget.statement
    record = budget.record()
    assert record["max_late"] == budget.max_late and record["instants"] == list(budget.instants)


def test_no_hold_tolerated_gives_zero_and_says_so():
    budget = tolerated_hold(SINE, "pid", 1 / T, following_error_max=1e-7)  # below the PID's error
    assert budget.max_late == 0.0 and budget.held_periods == 0
    assert budget.hold == pytest.approx(T)
    assert "even without a hold" in budget.statement and "max_late = 0" in budget.statement


def test_default_limit_is_the_supervisors_and_results_are_cached():
    a = tolerated_hold(SINE, "pid", 1 / T)
    assert a.following_error_max == SupervisorConfig().following_error_max
    assert tolerated_hold(SINE, "pid", 1 / T) is a  # cached per process
    tighter = tolerated_hold(SINE, "pid", 1 / T, following_error_max=50e-6)
    assert tighter.max_late <= a.max_late  # a tighter bound tolerates no longer a hold


def test_a_gantry_axis_has_its_own_budget():
    circle = BUILTIN_SCENARIOS["circle"].model_copy(update={"duration": 1.2})
    budget = tolerated_hold(circle, "pid", 1 / T, axis="y")
    assert budget.max_late >= 0.0 and budget.hold == pytest.approx(budget.max_late + T)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [({"rate": 0.0}, "rate = 0.0"), ({"following_error_max": -1.0}, "following_error_max"),
     ({"axis": "z"}, "axis = 'z'"), ({"axis": "y"}, "axis = 'y'")],
)  # fmt: skip
def test_bad_input_is_refused_naming_the_field(kwargs, words):
    with pytest.raises(ParameterError, match=words):
        tolerated_hold(SINE, "pid", **kwargs)
