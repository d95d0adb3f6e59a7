"""rt-check: the bare loop's wake-up statistics, the measurement, the verdict and the command.

The measurements are short and assert only what the clock guarantees (no
wake-up before its deadline, one wake-up per period), never how fast this
machine is.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from servogantry.cli.main import app
from servogantry.realtime import platform_check
from servogantry.realtime.platform_check import (
    PlatformCheckError,
    check_platform,
    measure_wakeups,
    wakeup_statistics,
)
from servogantry.realtime.scheduling import RealtimeSetupError


def test_statistics_of_known_wakeups():
    """Deadlines at 1, 2, ... ms; wake-ups 0.1 ms late except a 2.5 ms stall at period 4,
    after which the loop catches up (periods 5 and 6 wake at once)."""
    rate, period = 1000.0, 1e-3
    deadlines = period * np.arange(1, 21)
    wake = deadlines + 1e-4
    wake[3] = deadlines[3] + 2.5e-3  # late by 2.5 periods
    wake[4] = wake[3] + 1e-6  # deadline 5 ms passed: immediate, 1.5 periods late
    wake[5] = wake[4] + 1e-6  # deadline 6 ms passed: 0.5 periods late (not late)
    stats = wakeup_statistics(0.0, wake, rate)
    assert stats.periods == 20
    assert stats.late_periods == 2
    assert stats.longest_late_run == 2
    assert stats.latency_max == pytest.approx(2.5e-3)
    assert stats.latency_p50 == pytest.approx(1e-4)
    # the longest gap: from the wake-up at 3.1 ms to the stalled one at 6.5 ms
    assert stats.longest_hold == pytest.approx(6.5e-3 - 3.1e-3)
    assert stats.extra_hold == pytest.approx(6.5e-3 - 3.1e-3 - period)


def test_too_few_wakeups_are_refused():
    with pytest.raises(PlatformCheckError, match="at least 10"):
        wakeup_statistics(0.0, np.arange(1, 5) * 1e-3, 1000.0)


def test_a_measurement_has_one_wakeup_per_period_none_early():
    stats = measure_wakeups(2000.0, 0.05)
    assert stats.periods == 100
    # clock_nanosleep to an absolute time never returns before it
    assert 0.0 <= stats.latency_p50 <= stats.latency_p99 <= stats.latency_p999
    assert stats.latency_p999 <= stats.latency_max
    assert 0 <= stats.longest_late_run <= stats.late_periods <= stats.periods
    assert stats.longest_hold >= 0.0 and stats.extra_hold >= 0.0


@pytest.mark.parametrize(
    ("rate", "duration", "match"),
    [(0.0, 1.0, "rate = 0.0"), (2e6, 1.0, "rate = 2000000.0"), (1e3, 0.0, "duration = 0.0"),
     (1e3, 1e-3, "1 periods"), (1e6, 1e3, "1000000000 periods")],
)  # fmt: skip
def test_bad_requests_name_the_field(rate, duration, match):
    with pytest.raises(PlatformCheckError, match=match):
        check_platform(rate, duration)


def test_a_refused_priority_is_reported_not_measured(monkeypatch):
    def refuse(priority, option="--priority"):
        raise RealtimeSetupError(f"{option} {priority}: the OS refused real-time priority")

    monkeypatch.setattr("servogantry.realtime.scheduling.set_priority", refuse)
    check = check_platform(1000.0, 0.02, priority=50)
    assert set(check.measurements) == {"normal"}
    assert "refused real-time priority" in check.priority_refused
    assert check.best is check.measurements["normal"]
    record = check.record()
    assert record["priority_refused"] == check.priority_refused
    assert list(record["measurements"]) == ["normal"]


def test_the_verdict_names_the_remedies_when_the_budget_is_exceeded():
    check = check_platform(1000.0, 0.02, priority=None, max_late=0.0)
    stats = check.best
    if stats.extra_hold == 0.0:  # every gap exactly one period: nothing exceeded
        assert check.holds
        return
    assert check.holds is False
    text = check.verdict()
    assert "does not hold 1000 Hz" in text
    for remedy in platform_check.REMEDIES:
        assert remedy in text


def test_command_json_is_one_line_in_seconds(runner):
    res = runner.invoke(app, ["rt-check", "--rate", "2000", "--duration", "0.02", "--json"])
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert record["rate"] == 2000.0 and record["duration"] == 0.02
    assert {"kernel", "preempt_rt", "cpus", "isolated_cpus", "load_average"} <= set(
        record["platform"]
    )
    normal = record["measurements"]["normal"]
    assert normal["periods"] == 40
    for key in ("latency_p50", "latency_p99", "latency_max", "longest_hold", "extra_hold"):
        assert 0.0 <= normal[key] < 10.0  # seconds, not microseconds
    # with priority granted or refused, it says which
    assert ("priority" in record["measurements"]) != bool(record["priority_refused"])


def test_command_exits_3_when_the_budget_is_exceeded(runner):
    res = runner.invoke(
        app, ["rt-check", "--rate", "2000", "--duration", "0.02", "--no-priority",
              "--max-late", "0", "--json"],
    )  # fmt: skip
    record = json.loads(res.output.strip().splitlines()[-1])
    assert res.exit_code == (3 if record["holds"] is False else 0)
    assert record["holds"] == (record["measurements"]["normal"]["extra_hold"] <= 0.0)


@pytest.mark.parametrize(
    ("args", "match"),
    [(["--rate", "0"], "--rate = 0.0"), (["--duration", "-1"], "--duration = -1.0"),
     (["--max-late", "-1"], "--max-late = -1.0"), (["--priority", "0"], "--priority = 0")],
)  # fmt: skip
def test_command_usage_errors(runner, args, match):
    res = runner.invoke(app, ["rt-check", *args])
    assert res.exit_code == 2
    assert match in res.output
