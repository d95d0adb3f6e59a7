"""``--set SECTION.FIELD=VALUE`` on identify and validate (cli/settings.py).

Spec (docs/identification.md): any field of a parameter file's sections set on the
command line, over ``--params`` (or an empty file); values read as YAML (safe);
bad entries exit 2 naming the entry and the allowed sections; fields checked as a
parameter file's are.
"""

from __future__ import annotations

import pytest
import yaml
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.identification import run_static_experiment


@pytest.fixture(scope="module")
def static_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("settings") / "static.csv"
    run_static_experiment().write(path)
    return path


@pytest.fixture
def runner():
    return CliRunner()


def test_set_gives_the_fit_its_stage_without_a_parameter_file(runner, static_csv, tmp_path):
    out = tmp_path / "p.yaml"
    done = runner.invoke(app, ["identify", "static", str(static_csv), "--no-figures",
                               "--set", "axis.M=1.25", "--set", "axis.K_F=12",
                               "--out", str(out)])  # fmt: skip
    assert done.exit_code == 0, done.output
    assert "no --params" not in flat(done.output)  # the stage was given
    params = yaml.safe_load(out.read_text())
    assert params["axis"]["M"] == 1.25 and params["axis"]["K_F"] == 12.0
    assert params["identification"]["static"]["assumed"]["M"] == 1.25


def test_set_overrides_the_parameter_file(runner, static_csv, tmp_path):
    prior = tmp_path / "prior.yaml"
    prior.write_text("axis: {M: 2.0, C: 0.5}\n")
    out = tmp_path / "p.yaml"
    done = runner.invoke(app, ["identify", "static", str(static_csv), "--no-figures",
                               "--params", str(prior), "--set", "axis.M=1.5",
                               "--out", str(out)])  # fmt: skip
    # a usable fit (exit 0, or 3 when the mass 50 % off leaves a term flagged): file written
    assert done.exit_code in (0, 3), done.output
    params = yaml.safe_load(out.read_text())
    assert params["axis"]["M"] == 1.5 and params["axis"]["C"] == 0.5


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("axis.M", "--set 'axis.M': write SECTION.FIELD=VALUE"),
        ("M=2", "--set 'M=2': write SECTION.FIELD=VALUE"),
        ("stage.M=2", "unknown section 'stage'; the sections are axis, friction"),
        ("axis.M=-1", "Axis.M = -1.0"),
        ("axis.mass=2", "Axis.mass = 2.0: unknown key"),
        ("axis.M=[1, 2", "--set axis.M"),
    ],
)
def test_bad_set_entries_exit_2_naming_them(runner, static_csv, tmp_path, entry, message):
    done = runner.invoke(app, ["identify", "static", str(static_csv), "--no-figures",
                               "--set", entry, "--out", str(tmp_path / "p.yaml")])  # fmt: skip
    assert done.exit_code == 2
    assert message in flat(done.output), flat(done.output)
    assert not (tmp_path / "p.yaml").exists()


def test_validate_takes_set_over_the_identified_model(runner, static_csv, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("axis: {M: 1.0}\nfriction: {model: lugre}\n")
    base = runner.invoke(app, ["validate", str(params), str(static_csv), "--no-figures",
                               "--out", str(tmp_path / "a")])  # fmt: skip
    heavy = runner.invoke(app, ["validate", str(params), str(static_csv), "--no-figures",
                                "--set", "friction.Fc=3", "--set", "friction.Fs=4",
                                "--out", str(tmp_path / "b")])  # fmt: skip
    assert base.exit_code == 0, base.output
    assert heavy.exit_code == 0, heavy.output
    fit = [yaml.safe_load((tmp_path / d / "validate.json").read_text())["position_fit_percent"]
           for d in ("a", "b")]  # fmt: skip
    assert fit[1] < fit[0]  # three times the friction levels: a worse model of this stage
