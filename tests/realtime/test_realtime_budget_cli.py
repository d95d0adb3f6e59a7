"""``servogantry realtime``: the hold budget ``--max-late``, the platform pre-check, the JSON.

Spec: ``--max-late SECONDS`` replaces ``--max-consecutive-misses`` (giving it is
a usage error naming ``--max-late``); its default is the controller's
tolerated hold (``max_late_source: "simulation"``); before connecting the run
measures its wake-ups for ``--platform-check`` seconds and refuses (exit 5,
``status: "refused"``, no hardware touched) when the longest extra hold
exceeds the budget, unless ``--force-platform``; an ``OVERRUN`` says what
caused it, with the numbers. The measurement is injected where a verdict is
asserted (deterministic on any machine); runs next to a loaded machine assert
what is reported, not that they succeed.
"""

from __future__ import annotations

import json
import re
import socket

import pytest
from rt_helpers import LOOPBACK, STALL_TRIPS, Process, summary_of
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.realtime import platform_check
from servogantry.realtime.platform_check import REMEDIES, WakeupStatistics

RATE = 1000.0


@pytest.fixture(scope="module")
def runner():
    return CliRunner()


def _stats(extra_hold: float) -> WakeupStatistics:
    """A measurement at 1 kHz whose longest hold is one period plus ``extra_hold`` [s]."""
    return WakeupStatistics(rate=RATE, periods=500, latency_p50=6e-5, latency_p99=9e-4,
                            latency_p999=2e-3, latency_max=extra_hold + 1e-5, late_periods=3,
                            longest_late_run=2, longest_hold=1 / RATE + extra_hold)  # fmt: skip


@pytest.fixture
def measured(monkeypatch):
    """Inject the pre-check's measurement: ``measured(extra_hold)``; records the calls."""
    calls = []

    def inject(extra_hold: float):
        def fake(rate, duration, **kw):
            calls.append((rate, duration))
            return _stats(extra_hold)

        monkeypatch.setattr(platform_check, "measure_wakeups", fake)
        return calls

    return inject


def test_max_consecutive_misses_is_a_usage_error_naming_max_late(runner):
    res = runner.invoke(app, ["realtime", "sine", "--hw", "udp://127.0.0.1:5555",
                              "--max-consecutive-misses", "5"], terminal_width=200)  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "--max-consecutive-misses was removed" in flat(res.output)
    assert "--max-late SECONDS" in flat(res.output)


@pytest.mark.parametrize(
    ("args", "words"),
    [(["--max-late", "-1"], "--max-late = -1.0"), (["--sync", "drive"], "--sync = 'drive'"),
     (["--stale", "zero"], "--stale = 'zero'"), (["--platform-check", "-1"], "--platform-check")],
)  # fmt: skip
def test_bad_timing_options_are_named(runner, args, words):
    res = runner.invoke(app, ["realtime", "sine", "--hw", "udp://127.0.0.1:5555", *args],
                        terminal_width=200)  # fmt: skip
    assert res.exit_code == 2, res.output
    assert words in flat(res.output)


def test_the_pre_check_refuses_before_touching_the_hardware(runner, measured):
    calls = measured(5e-3)  # the platform holds a command 5 ms beyond its period
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as hw:
        hw.bind((LOOPBACK, 0))
        hw.settimeout(0.2)
        args = [
            "realtime",
            "sine",
            "--hw",
            f"udp://{LOOPBACK}:{hw.getsockname()[1]}",
            "--rate",
            "1000",
            "--max-late",
            "0.001",
            "--platform-check",
            "0.2",
            "--json",
        ]
        res = runner.invoke(app, args, terminal_width=200)
        assert res.exit_code == 5, res.output
        with pytest.raises(TimeoutError):
            hw.recv(2048)  # no HELLO: the session was never asked for
    assert calls == [(RATE, 0.2)]  # measured at the run's rate, for --platform-check
    out = json.loads([x for x in res.output.splitlines() if x.startswith("{")][-1])
    assert out["status"] == "refused" and out["max_late"] == 0.001
    assert out["max_late_source"] == "given"
    check = out["platform_check"]
    assert check["held"] is False and check["extra_hold"] == pytest.approx(5e-3)
    assert {"p50", "p99", "max", "seconds"} <= set(check)
    message = out["message"]
    assert "5000 µs" in message and "1000 µs" in message and "--force-platform" in message
    assert all(remedy in message for remedy in REMEDIES)


def test_the_default_budget_is_the_simulated_tolerated_hold(runner, measured):
    from servogantry.realtime.hold_budget import tolerated_hold
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS

    measured(10.0)  # beyond any budget: refused, after the budget was computed
    res = runner.invoke(app, ["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--rate",
                              "1000", "--json"], terminal_width=200)  # fmt: skip
    assert res.exit_code == 5, res.output
    out = json.loads([x for x in res.output.splitlines() if x.startswith("{")][-1])
    expected = tolerated_hold(BUILTIN_SCENARIOS["sine"], "pid", RATE)
    assert out["max_late_source"] == "simulation"
    assert out["max_late"] == pytest.approx(expected.max_late)


def _realtime(scenario, port: int, *extra: str) -> Process:
    return Process(["realtime", str(scenario), "--hw", f"udp://{LOOPBACK}:{port}",
                    "--rate", str(int(RATE)), "--json", *extra])  # fmt: skip


def test_force_platform_runs_and_the_json_says_so(virtual_hw, e2e_scenario, monkeypatch):
    _, port = virtual_hw("--scenario", str(e2e_scenario), "--rate", "1000")
    # the measurement injected in the CLI's process: in process, through typer's runner
    monkeypatch.setattr(platform_check, "measure_wakeups", lambda rate, d, **kw: _stats(5e-3))
    res = CliRunner().invoke(app, ["realtime", str(e2e_scenario), "--hw",
                                   f"udp://{LOOPBACK}:{port}", "--rate", "1000", "--duration",
                                   "0.3", "--max-late", "0.001", "--force-platform", "--json"],
                             terminal_width=200)  # fmt: skip
    out = json.loads([x for x in res.output.splitlines() if x.startswith("{")][-1])
    assert out["platform_check"]["forced"] is True and out["platform_check"]["held"] is False
    assert out["max_late"] == 0.001 and out["sync"] == "hardware"
    assert 0.0 <= out["stale_share"] <= 1.0
    if out["tripped"]:  # a budget of 1 ms on a loaded machine: reported and explained
        assert res.exit_code == 1 and out["trip_reason"] in STALL_TRIPS, out
        if out["trip_reason"] == "OVERRUN":
            assert "caused by" in out["trip_message"]
            assert "platform pre-check measured" in out["trip_message"]  # its figures
    else:
        assert res.exit_code == 0, res.output


def test_delayed_samples_beyond_a_tiny_budget_trip_overrun_with_the_numbers(
    virtual_hw, e2e_scenario
):
    # position packets held back 30 ms from 0.3 s on: 30 periods without a new sample
    _, port = virtual_hw("--scenario", str(e2e_scenario), "--rate", "1000",
                         "--fault", "delay:0.03@0.3-0.6")  # fmt: skip
    rt = _realtime(e2e_scenario, port, "--duration", "1.0", "--max-late", "0.005",
                   "--platform-check", "0")  # fmt: skip
    rc = rt.finish(timeout=240)
    summary = summary_of(rt)
    assert rc == 1, rt.stdout + rt.stderr
    assert summary["trip_reason"] == "OVERRUN", summary["trip_message"]
    message = summary["trip_message"]
    held = float(re.search(r"held ([0-9.]+) ms", message).group(1))
    assert held >= 6.0 - 0.5e-3  # beyond one period plus 5 ms (the message: whole µs)
    assert "1.000 + 5.000 ms" in message and summary["max_late"] == 0.005
    # the fault's packets, or (a loaded machine) a stage or a loop held up before it: named
    assert ("caused by the hardware's sample stream" in message
            or "caused by the platform" in message), message  # fmt: skip
    assert summary["stale_samples"] >= 0 and summary["platform_check"]["held"] is None


def test_an_infinite_budget_never_trips_overrun_and_prints_null(virtual_hw, e2e_scenario):
    _, port = virtual_hw("--scenario", str(e2e_scenario), "--rate", "1000")
    rt = _realtime(e2e_scenario, port, "--duration", "0.3", "--max-late", "inf",
                   "--platform-check", "0.1")  # fmt: skip
    rc = rt.finish(timeout=240)
    summary = summary_of(rt)  # printed with allow_nan=False: the budget inf is null
    assert summary["max_late"] is None and summary["max_late_source"] == "given"
    assert summary["platform_check"]["held"] is True and summary["platform_check"]["seconds"] == 0.1
    assert summary["trip_reason"] != "OVERRUN"
    if rc == 1:  # the load tripped a physical rule: reported
        assert summary["trip_reason"] in STALL_TRIPS, summary
    else:
        assert rc == 0 and summary["status"] == "finished", rt.stdout + rt.stderr
