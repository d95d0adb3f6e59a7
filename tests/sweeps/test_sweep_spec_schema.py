"""Sweep files (sweeps/spec/schema.py): validation naming the key.

Spec (docs/sweeps.md): unknown keys, unknown dotted paths, bad distributions
and values out of a field's range fail before any run, with a message naming
the full key (``grid.friction.Fs[2]: ...``).
"""

from __future__ import annotations

import pytest
import yaml
from sweep_spec_cases import BASE, _error
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.models.base import ParameterError
from servogantry.sweeps.spec import load_sweep, parse_sweep


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"grd": {"friction.Fs": [1.0]}}, "grd: unknown key (did you mean 'grid'?)"),
        ({"grid": {"friction.Fss": [1.2]}}, "grid.friction.Fss: unknown parameter 'Fss' of LuGre"),
        ({"grid": {"fricton.Fs": [1.2]}}, "grid.fricton.Fs: unknown parameter 'fricton'"),
        ({"grid": {"gains.pid.kpp": [1.0]}}, "grid.gains.pid.kpp: unknown parameter 'kpp' of PID"),
        ({"grid": {"friction": [1.0]}}, "grid.friction: friction is a parameter set"),
        ({"grid": {"friction.Fs": [1.2, 1.5, 0.5]}}, "grid.friction.Fs[2]: "),
        ({"grid": {"axis.M": [1.0, -2.0]}}, "grid.axis.M[1]: Scenario.axis: Axis.M = -2.0"),
        ({"grid": {"gains.asmc.l0": [1.0, -1.0]}}, "grid.gains.asmc.l0[1]: ASMC.l0 = -1.0"),
        ({"grid": {"friction.Fs": []}}, "grid.friction.Fs = []: must be a non-empty list"),
        ({"grid": {"friction.model": ["dahl"]}}, "grid.friction.model: friction.model cannot"),
        ({"random": {"axis.M": {"uniformly": [1, 2]}}, "samples": 2},
         "random.axis.M: unknown distribution 'uniformly'"),
        ({"random": {"axis.M": {"uniform": [2.0, 1.0]}}, "samples": 2},
         "random.axis.M.uniform = [2.0, 1.0]: need low < high"),
        ({"random": {"axis.M": {"normal": [1.0]}}, "samples": 2},
         "random.axis.M.normal = [1.0]: must be a list of two numbers [mean, std]"),
        ({"random": {"friction.sigma0": {"log-uniform": [0.0, 1e5]}}, "samples": 2},
         "random.friction.sigma0.log-uniform[0] = 0.0: log-uniform bounds must be > 0"),
        ({"random": {"sensor.noise_rms": {"normal": [0.0, 1e-8]}}, "samples": 20},
         "random.sensor.noise_rms (sample"),
        ({"random": {"sensor.seed": {"uniform": [0, 9]}}, "samples": 2},
         "random.sensor.seed: uniform draws real numbers but sensor.seed is an integer"),
        ({"random": {"axis.M": {"uniform": [0.5, 1.5]}}}, "samples: required with random"),
        ({"samples": 3}, "samples: needs a random section"),
        ({"controllers": ["pid", "lqr"]}, "controllers[1] = 'lqr': must be one of"),
        ({"controllers": ["pid"], "grid": {"gains.asmc.l0": [1.0]}},
         "grid.gains.asmc.l0: controller 'asmc' is not in this sweep"),
        ({"grid": {"gains.lqr.q": [1.0]}}, "grid.gains.lqr.q: controller 'lqr' is not one of"),
        ({"scenario": "circle"}, "scenario: scenario 'circle' has a 2-D trajectory"),
        ({"scenario": "nowhere"}, "scenario: scenario 'nowhere': not a built-in"),
        ({"duration": 0.00015}, "duration: simulate: duration = 0.00015 must be a whole number"),
        ({"fixed": {"axis.M": 0.0}}, "fixed.axis.M: Scenario.axis: Axis.M = 0.0"),
        ({"chunk_size": 0}, "chunk_size = 0: must be in [1, 100000]"),
        ({"command_limit": -1}, "command_limit = -1: must be > 0"),
        ({"controller_model": "ideal"}, "controller_model = 'ideal': must be one of"),
        ({"grid": {"axis.M": [1.0]}, "random": {"axis.M": {"uniform": [1, 2]}}, "samples": 2},
         "random.axis.M: also swept in grid"),
    ],
)  # fmt: skip
def test_errors_name_the_key(data, expected):
    assert expected in _error(data)


def test_sweep_file_errors_name_file_and_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("scenario: sine\ngrid:\n  friction.Fs: [1.2, 1.5, 0.4]\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml.*grid\.friction\.Fs\[2\]"):
        load_sweep(path)
    path.write_text("grid: [unclosed\n")
    with pytest.raises(ParameterError, match="invalid YAML"):
        load_sweep(path)


def test_cli_rejects_a_bad_file_before_running(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**BASE, "random": {"axis.M": {"uniform": [1, 2]}}}))
    out = tmp_path / "r.parquet"
    result = CliRunner(env={"COLUMNS": "400"}).invoke(app, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 2
    assert "samples: required with random" in flat(result.output)
    assert not out.exists() and not (tmp_path / "r.parquet.parts").exists()


def test_scenario_files_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "short.yaml").write_text("duration: 0.05\nsteady_after: 0.02\n")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"scenarios": ["scen/short.yaml", "mismatch"],
                                    "controllers": ["pd"], "duration": 0.1}))  # fmt: skip
    spec = load_sweep(path)
    assert list(spec.scenarios) == ["short", "mismatch"]
    assert [r["scenario"] for r in spec.iter_runs()] == ["short", "mismatch"]
    assert spec.name == "s"


def test_fixed_overrides_apply_together():
    spec = parse_sweep({**BASE, "fixed": {"disturbance.sine_amplitudes": [0.5],
                                          "disturbance.sine_frequencies": [2.0],
                                          "gains.asmc.l1": 20}})  # fmt: skip
    sc = spec.scenarios["sine"]
    assert sc.disturbance.sine_amplitudes == (0.5,) and sc.gains["asmc"] == {"l1": 20.0}
    assert "fixed.disturbance.sine_frequencies: Scenario.disturbance" in _error(
        {"fixed": {"disturbance.sine_frequencies": [2.0]}}
    )
