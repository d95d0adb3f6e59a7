"""Model validation: ``validate_model`` and ``servogantry validate`` (docs/validation.md).

Spec (the issue): replaying a fresh plant-experiment record (another noise
seed) open loop on the model identified by the chain plant -> static ->
dynamic fits the position above 95 %; the same model with the mass x 1.5
fits at least 10 points worse. The fit is ``100 (1 - ||y - y_m|| / ||y -
mean y||)``; a log without metadata needs a named mode; ``validate.json``
has the documented keys.
"""

from __future__ import annotations

import hashlib
import json
import warnings

import numpy as np
import pytest
import typer
from identification_stages import AXIS, VISCOUS

from servogantry import Axis, LuGre, Stribeck
from servogantry.cli.validate import validate
from servogantry.identification import (
    EXPERIMENT_SENSOR,
    PlantExperiment,
    fit_dynamic,
    fit_percent,
    fit_plant,
    fit_static,
    parameter_file,
    run_plant_experiment,
    validate_model,
)
from servogantry.identification.data import ExperimentData
from servogantry.models.base import ParameterError

#: Keys of validate.json (docs/validation.md).
JSON_KEYS = {
    "source", "mode", "position_fit_percent", "command_fit_percent", "command_relative_error",
    "residual_rms_m", "samples", "caveat", "notes", "controller", "inputs", "residual_spectrum",
    "record",
}  # fmt: skip
#: A short plant experiment: a 0.3 s fade-in (dropped), then one 2 s period.
SHORT = PlantExperiment(periods=1, fade_time=0.3)


@pytest.fixture(scope="module")
def identified(viscous_plant_data, static_data, dynamic_data):
    """The parameter file of the chain plant -> static -> dynamic (guesses a factor 2 away)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plant = fit_plant(
            viscous_plant_data, axis=AXIS, initial=Axis(M=2 * AXIS.M, C=2 * AXIS.C, K=2 * AXIS.K)
        )
        guess = Stribeck(Fc=2 * VISCOUS.Fc, Fs=2 * VISCOUS.Fs, vs=2 * VISCOUS.vs)
        static = fit_static(static_data, axis=plant.axis, initial=guess)
        guess = LuGre(beta0=2 * VISCOUS.beta0, sigma0=2 * VISCOUS.beta0, beta1=0.5 * VISCOUS.beta1)
        dynamic = fit_dynamic(
            dynamic_data, axis=plant.axis, friction=static.friction, initial=guess
        )
    return parameter_file([plant, static, dynamic])


@pytest.fixture(scope="module")
def fresh():
    """A fresh plant-experiment record: another encoder noise seed than the fitted data."""
    return run_plant_experiment(
        SHORT, axis=AXIS, friction=VISCOUS, sensor=EXPERIMENT_SENSOR.replace(seed=11)
    )


@pytest.fixture(scope="module")
def fits(identified, fresh):
    true_mass = validate_model(identified, fresh)
    heavy = Axis(**identified["axis"]).replace(M=1.5 * identified["axis"]["M"])
    return true_mass, validate_model(identified, fresh, axis=heavy)


def test_identified_model_fits_a_fresh_record_above_95_percent_open_loop(fits):
    result, _ = fits
    assert result.mode == "open"  # K = 100 N/m: open-loop stable, command replayed
    assert result.command_fit_percent is None
    assert result.position_fit_percent > 95.0
    print(f"identified model: position fit {result.position_fit_percent:.3f} %")


def test_mass_times_1_5_fits_at_least_10_points_worse(fits):
    result, heavy = fits
    assert heavy.mode == "open"
    assert heavy.position_fit_percent <= result.position_fit_percent - 10.0
    print(f"mass x 1.5: position fit {heavy.position_fit_percent:.3f} %")


def test_closed_loop_replay_reports_the_command_fit_with_the_caveat(identified, fresh):
    result = validate_model(identified, fresh, mode="closed")
    assert result.mode == "closed" and "closed-loop" in result.caveat
    assert result.command_fit_percent is not None and result.command_fit_percent > 90.0
    # the caveat's point: the loop hides the position error (fit > 99 %)
    assert result.position_fit_percent > 99.0


def test_fit_formula_against_a_hand_computation():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    ym = np.array([1.0, 2.0, 3.0, 5.0])
    # ||y - ym|| = 1; mean y = 2.5, ||y - mean|| = sqrt(2.25 + 0.25 + 0.25 + 2.25) = sqrt(5)
    assert fit_percent(y, ym) == pytest.approx(100.0 * (1.0 - 1.0 / np.sqrt(5.0)), rel=1e-12)
    assert fit_percent(y, y) == pytest.approx(100.0, abs=1e-12)
    assert fit_percent(y, np.full(4, 2.5)) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ParameterError, match="same length"):
        fit_percent(y, ym[:3])


def _plain(data: ExperimentData) -> ExperimentData:
    """The record without metadata, as a log from another tool."""
    return ExperimentData(time=data.time, position=data.position, command=data.command)


def test_log_without_metadata_needs_a_mode(identified, fresh):
    with pytest.raises(ParameterError, match=r"mode: .*no replay metadata.*auto, open, closed"):
        validate_model(identified, _plain(fresh))
    with pytest.raises(ParameterError, match=r"mode: 'sideways' must be one of auto, open, closed"):
        validate_model(identified, fresh, mode="sideways")
    with pytest.raises(ParameterError, match="mode closed: the log carries no controller"):
        validate_model(identified, _plain(fresh), mode="closed")
    # named mode: the open-loop replay runs from the state estimated from the data
    assert validate_model(identified, _plain(fresh), mode="open").position_fit_percent > 95.0


@pytest.fixture(scope="module")
def cli():
    app = typer.Typer()
    app.command()(validate)

    @app.callback()
    def _root() -> None:
        """Keep ``validate`` a sub-command, as in servogantry.cli.main."""

    return app


def test_cli_writes_validate_json_with_the_documented_keys(
    cli, runner, identified, fresh, tmp_path
):
    import yaml

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(identified))
    log = fresh.write(tmp_path / "fresh.csv")
    done = runner.invoke(cli, ["validate", str(params), str(log), "--out", str(tmp_path / "v")])
    assert done.exit_code == 0, done.output
    doc = json.loads((tmp_path / "v" / "validate.json").read_text())
    assert set(doc) == JSON_KEYS
    assert doc["mode"] == "open" and doc["position_fit_percent"] > 95.0
    # how the log was read: the file, its checksum (servogantry.records)
    digest = hashlib.sha256(log.read_bytes()).hexdigest()
    assert [f["sha256"] for f in doc["record"]["files"]] == [digest]
    spectrum = doc["residual_spectrum"]
    assert set(spectrum) == {"frequency_hz", "psd_m2_per_hz", "peak_frequency_hz"}
    assert len(spectrum["frequency_hz"]) == len(spectrum["psd_m2_per_hz"]) > 10
    assert (tmp_path / "v" / "validate.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "position" in done.output and "%" in done.output


def test_cli_errors_name_the_option(cli, runner, identified, fresh, tmp_path):
    import yaml

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(identified))
    log = _plain(fresh).write(tmp_path / "plain.csv")
    cases = [
        ([], "no replay metadata"),
        (["--mode", "sideways"], "--mode 'sideways': must be one of auto, open, closed"),
        (["--mode", "closed", "--controller", "nope"], "--controller: 'nope' is not one of"),
        (["--mode", "closed", "--controller", "pd", "--gains", "[1]"], "--gains: must be a JSON"),
    ]
    for extra, message in cases:
        args = ["validate", str(params), str(log), "--out", str(tmp_path / "x"), *extra]
        done = runner.invoke(cli, args)
        assert done.exit_code == 2, (extra, done.output)
        assert message in " ".join(done.output.split()), (extra, done.output)
    assert not (tmp_path / "x").exists()


# the replay metadata: every field checked before the replay, the error naming it


def _with_replay(data: ExperimentData, **fields) -> ExperimentData:
    import dataclasses

    meta = json.loads(json.dumps(data.metadata))
    meta["replay"].update(fields)
    return dataclasses.replace(data, metadata=meta)


@pytest.fixture
def no_replay(monkeypatch):
    """Any replay (open or closed loop) fails the test: the checks come first."""
    import servogantry.identification.validation as validation

    def ran(*args, **kwargs):
        raise AssertionError("the replay ran")

    monkeypatch.setattr(validation, "simulate_open_loop", ran)
    monkeypatch.setattr(validation, "simulate", ran)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"loop": "bogus"}, "loop = 'bogus': must be one of open, closed"),
        ({"loop": 1}, "loop = 1: must be one of open, closed"),
        ({"Ts": -1}, "Ts = -1: must be a finite number > 0 s"),
        ({"Ts": 0}, "Ts = 0: must be a finite number > 0 s"),
        ({"Ts": float("inf")}, "Ts = inf: must be a finite number > 0 s"),
        ({"Ts": "1e-4"}, "Ts = '1e-4': must be a finite number > 0 s"),
        ({"Ts": True}, "Ts = True: must be a finite number > 0 s"),
        ({"Ts": 1e-3}, "Ts = 0.001 s disagrees with the log's median sample period 0.0001 s"),
        ({"Ts": 1.02e-4}, "more than 0.01"),
        ({"start_time": float("nan")}, "start_time = nan: must be a finite number [s]"),
        ({"start_time": "0"}, "start_time = '0': must be a finite number [s]"),
        ({"start_time": 99.0}, "start_time = 99 s is after the log's first sample"),
        ({"initial_state": [0.0, 0.0]}, "initial_state = [0.0, 0.0]: must be 3 finite numbers"),
        ({"initial_state": [0, "a", 0]}, "initial_state = [0, 'a', 0]: must be 3 finite"),
        ({"initial_state": [0, float("nan"), 0]}, "must be 3 finite numbers"),
        ({"sensor": "encoder"}, "sensor = 'encoder': must be a mapping of field: value"),
        ({"sensor": {"resolution": -1}}, "replay metadata sensor: invalid parameters"),
        ({"controller": [1, 2]}, "controller = [1, 2]: must be a mapping"),
        ({"controller": {"name": "nope"}}, "controller: {'name': 'nope'} must be a mapping with"),
        ({"trajectory": {"kind": "zigzag"}}, "trajectory: {'kind': 'zigzag'} must be a mapping"),
        ({"nominal_axis": {"M": -1}}, "replay metadata nominal_axis: invalid parameters"),
        ({"nominal_friction": 3}, "nominal_friction = 3: must be a mapping"),
    ],
)
def test_replay_metadata_fields_are_checked(identified, fresh, no_replay, fields, message):
    from servogantry.identification import DataError

    with pytest.raises(DataError) as err:
        validate_model(identified, _with_replay(fresh, **fields))
    text = str(err.value)
    assert text.startswith(f"{fresh.source}: replay metadata") and message in text, text


def test_replay_metadata_not_a_mapping_is_refused(identified, fresh, no_replay):
    import dataclasses

    from servogantry.identification import DataError

    bad = dataclasses.replace(fresh, metadata={**fresh.metadata, "replay": [1, 2]})
    with pytest.raises(DataError, match=r"replay metadata: \[1, 2\] must be a mapping"):
        validate_model(identified, bad)


def test_valid_replay_metadata_is_accepted(identified, fresh):
    from servogantry.identification.validation import check_replay

    assert check_replay(fresh) == fresh.metadata["replay"]
    # a Ts within the tolerance, null fields: the defaults
    assert check_replay(_with_replay(fresh, Ts=1.005e-4, sensor=None, loop=None))["Ts"] == 1.005e-4
    result = validate_model(identified, _with_replay(fresh, initial_state=None, start_time=None))
    assert result.mode == "open" and result.position_fit_percent > 95.0


def test_a_start_time_far_before_the_log_is_refused_naming_it(identified, fresh):
    from servogantry.identification import DataError

    with pytest.raises(DataError, match=r"start_time = -1e\+07 s: the closed-loop replay runs"):
        validate_model(identified, _with_replay(fresh, start_time=-1e7), mode="closed")


def test_cli_refuses_bad_replay_metadata_before_the_replay(
    cli, runner, identified, fresh, tmp_path
):
    import yaml

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(identified))
    cases = [
        ({"loop": "bogus"}, "replay metadata: loop = 'bogus': must be one of open, closed"),
        ({"Ts": -1}, "replay metadata: Ts = -1: must be a finite number > 0 s"),
        ({"Ts": 1e-3}, "Ts = 0.001 s disagrees with the log's median sample period 0.0001 s"),
        ({"start_time": float("nan")}, "replay metadata: start_time = nan: must be a finite"),
    ]
    for fields, message in cases:
        log = _with_replay(fresh, **fields).write(tmp_path / "log.csv")
        out = tmp_path / "v"
        done = runner.invoke(cli, ["validate", str(params), str(log), "--out", str(out)])
        text = " ".join(done.output.split())
        assert done.exit_code == 2, (fields, text)
        assert "Traceback" not in text and message in text, (fields, text)
        assert not out.exists() and "fit (NRMSE)" not in text
