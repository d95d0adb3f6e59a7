"""The loop rate of a deployed controller: the design rate by default, another one only after
its simulation (servogantry.realtime.rate_plan), in the runner and in the Python loop."""

from __future__ import annotations

import json

import pytest

from servogantry.cli.main import app
from servogantry.errors import ParameterError
from servogantry.realtime.rate_plan import design_rate, plan_rate
from servogantry.simulation.scenario import load_scenario


@pytest.fixture(scope="module")
def sine():
    return load_scenario("sine")


def test_the_default_is_the_design_rate(sine):
    plan = plan_rate(sine, "asmc")
    assert plan.rate == design_rate(sine) == pytest.approx(1.0 / sine.Ts)
    assert not plan.rediscretised and not plan.forced and plan.simulated == {}
    assert "design rate 10000 Hz" in plan.statement
    # the design rate asked for explicitly is the same plan
    assert plan_rate(sine, "asmc", 1.0 / sine.Ts) == plan


def test_another_rate_is_simulated_and_stated(sine):
    plan = plan_rate(sine, "pid", 5000.0, following_error_max=5e-4)
    assert plan.rate == 5000.0 and plan.rediscretised and not plan.forced
    at_rate, at_design = plan.simulated["at_rate"], plan.simulated["at_design_rate"]
    assert at_rate["Ts"] == pytest.approx(2e-4) and at_design["Ts"] == pytest.approx(1e-4)
    assert at_rate["status"] == "OK"
    assert 0 < at_rate["max_error"] < 5e-4
    assert "re-discretised for --rate 5000 Hz" in plan.statement
    record = plan.record()
    assert record["design_rate"] == 10000.0 and record["rate"] == 5000.0
    assert json.loads(json.dumps(record)) == record


def test_a_rate_the_controller_fails_at_is_refused_with_the_numbers(sine):
    with pytest.raises(ParameterError) as caught:
        plan_rate(sine, "asmc", 1000.0, following_error_max=5e-4)
    text = str(caught.value)
    assert "asmc was designed for Ts = 0.0001 s (10000 Hz)" in text
    assert "--rate 1000 Hz" in text and "--force-rate" in text
    assert "beyond the supervisor's following-error limit 500 µm" in text
    forced = plan_rate(sine, "asmc", 1000.0, following_error_max=5e-4, force=True)
    assert forced.forced and forced.rate == 1000.0
    assert forced.simulated["at_rate"]["status"] != "OK"
    assert "run anyway (forced)" in forced.statement


def test_the_following_error_limit_alone_refuses(sine):
    with pytest.raises(ParameterError, match=r"following-error limit 0\.001 µm"):
        plan_rate(sine, "pid", 5000.0, following_error_max=1e-9)


def test_codegen_runner_records_the_design_rate(runner, tmp_path):
    out = tmp_path / "asmc"
    res = runner.invoke(app, ["codegen", "asmc", "--runner", "--duration", "0.1", "--out",
                              str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    record = json.loads((out / "runner.json").read_text())
    assert record["rate"] == record["design_rate"] == 10000.0
    assert record["rate_plan"]["rediscretised"] is False
    assert "at its design rate 10000 Hz" in res.output


def test_codegen_runner_refuses_or_forces_another_rate(runner, tmp_path):
    out = tmp_path / "asmc"
    args = ["codegen", "asmc", "--runner", "--rate", "1000", "--duration", "0.1", "--out",
            str(out)]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert "designed for Ts = 0.0001 s" in " ".join(res.output.split())
    assert not out.exists()
    res = runner.invoke(app, [*args, "--force-rate"])
    assert res.exit_code == 0, res.output
    record = json.loads((out / "runner.json").read_text())
    assert record["rate"] == 1000.0 and record["design_rate"] == 10000.0
    assert record["rate_plan"]["forced"] is True


def test_realtime_refuses_a_failing_rate_before_connecting(runner):
    res = runner.invoke(app, ["realtime", "sine", "--controller", "asmc", "--rate", "1000",
                              "--hw", "udp://127.0.0.1:9"])  # fmt: skip
    assert res.exit_code == 2
    assert "designed for Ts = 0.0001 s" in " ".join(res.output.split())


def test_force_rate_belongs_to_the_runner(runner, tmp_path):
    res = runner.invoke(app, ["codegen", "pid", "--force-rate", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "--force-rate: an option of the runner" in res.output
