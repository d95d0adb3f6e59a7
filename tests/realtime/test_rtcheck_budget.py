"""``servogantry rt-check --scenario``: the platform checked against the controller's budget.

Spec: with ``--scenario`` (and no ``--max-late``) the budget is the
controller's tolerated hold at ``--rate`` (``realtime.hold_budget``), the
default of ``servogantry realtime``; the verdict and the exit status follow it.
The measurement is injected (deterministic on any machine).
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.realtime import platform_check
from servogantry.realtime.hold_budget import tolerated_hold
from servogantry.realtime.platform_check import WakeupStatistics
from servogantry.simulation.scenario import BUILTIN_SCENARIOS

RATE = 1000.0


def _inject(monkeypatch, extra_hold: float) -> None:
    stats = WakeupStatistics(rate=RATE, periods=100, latency_p50=5e-5, latency_p99=1e-4,
                             latency_p999=2e-4, latency_max=extra_hold, late_periods=1,
                             longest_late_run=1, longest_hold=1 / RATE + extra_hold)  # fmt: skip
    monkeypatch.setattr(platform_check, "measure_wakeups", lambda *a, **kw: stats)


@pytest.mark.parametrize(("extra_hold", "code"), [(1e-3, 0), (0.2, 3)])
def test_the_budget_defaults_to_the_tolerated_hold(monkeypatch, extra_hold, code):
    _inject(monkeypatch, extra_hold)
    res = CliRunner().invoke(app, ["rt-check", "--rate", "1000", "--duration", "0.1",
                                   "--no-priority", "--scenario", "sine", "--json"])  # fmt: skip
    assert res.exit_code == code, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    expected = tolerated_hold(BUILTIN_SCENARIOS["sine"], "pid", RATE)
    assert out["max_late"] == pytest.approx(expected.max_late) and expected.max_late < 0.2
    assert out["max_late_source"] == "simulation"
    assert out["hold_budget"]["statement"] == expected.statement
    assert out["holds"] is (code == 0)


def test_a_given_budget_wins_and_a_bad_controller_is_named(monkeypatch):
    _inject(monkeypatch, 1e-3)
    res = CliRunner().invoke(app, ["rt-check", "--rate", "1000", "--duration", "0.1",
                                   "--no-priority", "--scenario", "sine", "--max-late", "1e-4",
                                   "--json"])  # fmt: skip
    assert res.exit_code == 3, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["max_late"] == 1e-4 and out["max_late_source"] == "given"
    res = CliRunner().invoke(app, ["rt-check", "--scenario", "sine", "--controller", "lqr"],
                             terminal_width=200)  # fmt: skip
    assert res.exit_code == 2 and "'lqr' is not one of" in res.output
