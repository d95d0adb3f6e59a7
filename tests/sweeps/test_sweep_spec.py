"""Sweep files (sweeps/spec.py): validation naming the key, deterministic expansion.

Spec (docs/sweeps.md): unknown keys, unknown dotted paths, bad distributions
and values out of a field's range fail before any run, with a message naming
the full key (``grid.friction.Fs[2]: ...``); runs are numbered 0..N-1 in the
order scenario, controller, grid point, sample; random draws come from
``default_rng(seed)``, one key after another, drawn up front.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from text import flat
from typer.testing import CliRunner

from servogantry.cli.main import app
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis
from servogantry.sweeps.spec import build_run, load_sweep, parse_sweep

BASE = {"scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1}


def _error(data: dict) -> str:
    with pytest.raises(ParameterError) as info:
        parse_sweep({**BASE, **data})
    return flat(str(info.value))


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


def test_combination_error_names_the_run():
    msg = _error({
        "controllers": ["pid"],
        "grid": {"friction.Fc": [1.0, 1.2]},  # each fine alone (base Fs = 1.5)
        "random": {"friction.Fs": {"uniform": [1.1, 2.0]}},  # each fine alone (base Fc = 1)
        "samples": 30, "seed": 3,
    })  # fmt: skip
    assert msg.startswith("run ")
    assert "friction.Fc = 1.2" in msg and "must be >= Fc" in msg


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


SWEEP = {
    **BASE,
    "seed": 11,
    "samples": 3,
    "grid": {"friction.Fs": [1.2, 1.8], "gains.asmc.l0": [10, 20]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}, "sensor.seed": {"integers": [0, 5]}},
}


def test_expansion_counts_and_order():
    spec = parse_sweep(SWEEP)
    runs = list(spec.iter_runs())
    # pid: 2 Fs x 3 samples; asmc: 2 Fs x 2 l0 x 3 samples (a gain axis only multiplies its own)
    assert len(spec) == len(runs) == 6 + 12
    assert [r["run_id"] for r in runs] == list(range(18))
    assert [r["controller"] for r in runs] == ["pid"] * 6 + ["asmc"] * 12
    assert "gains.asmc.l0" not in runs[0]["params"]
    assert [r["params"]["gains.asmc.l0"] for r in runs[6:12]] == [10.0] * 3 + [20.0] * 3
    assert [r["sample"] for r in runs[:6]] == [0, 1, 2] * 2
    # the same draw for sample s whatever the controller and grid point (paired comparison)
    assert runs[0]["params"]["axis.M"] == runs[3]["params"]["axis.M"] == runs[6]["params"]["axis.M"]
    assert spec.columns == ("friction.Fs", "gains.asmc.l0", "axis.M", "sensor.seed")
    assert isinstance(runs[6]["params"]["gains.asmc.l0"], float)  # YAML int -> float field
    assert all(isinstance(r["params"]["sensor.seed"], int) for r in runs)


def test_expansion_is_deterministic():
    a, b = parse_sweep(SWEEP), parse_sweep(SWEEP)
    assert list(a.iter_runs()) == list(b.iter_runs())
    assert a.digest() == b.digest()
    assert parse_sweep({**SWEEP, "chunk_size": 3}).digest() == a.digest()
    other = parse_sweep({**SWEEP, "seed": 12})
    assert other.digest() != a.digest()
    assert other.draws()["axis.M"] != a.draws()["axis.M"]
    # draws are per key in file order: a key added after leaves earlier draws alone
    more = {**SWEEP["random"], "axis.C": {"uniform": [0.1, 0.5]}}
    assert parse_sweep({**SWEEP, "random": more}).draws()["axis.M"] == a.draws()["axis.M"]
    rng = np.random.default_rng(11)
    assert a.draws()["axis.M"] == rng.uniform(0.8, 1.2, 3).tolist()


def test_distributions():
    spec = parse_sweep({
        **BASE, "samples": 200, "seed": 1,
        "random": {
            "friction.sigma0": {"log-uniform": [1e4, 1e6]},
            "sensor.seed": {"integers": [3, 5]},
            "sensor.noise_rms": {"normal": [0.0, 1e-8], "clip": [0.0, None]},
            "integrator.method": {"choice": ["rk4", "dp5"]},
        },
    })  # fmt: skip
    d = spec.draws()
    sigma0 = np.array(d["friction.sigma0"])
    assert sigma0.min() >= 1e4 and sigma0.max() <= 1e6 and np.median(sigma0) < 3e5
    assert set(d["sensor.seed"]) == {3, 4, 5}  # both ends included
    noise = np.array(d["sensor.noise_rms"])
    assert noise.min() == 0.0 and (noise == 0).sum() > 50 and noise.max() > 0
    assert set(d["integrator.method"]) == {"rk4", "dp5"}


def test_grid_helpers_and_null():
    spec = parse_sweep({**BASE, "controllers": ["asmc"],
                        "grid": {"axis.M": {"linspace": [0.5, 1.5, 3]},
                                 "gains.asmc.lam": [None, 30]}})  # fmt: skip
    assert spec.grid["axis.M"] == [0.5, 1.0, 1.5]
    assert spec.grid["gains.asmc.lam"] == [None, 30.0]
    assert len(spec) == 6


def test_build_run_applies_the_values():
    spec = parse_sweep(SWEEP)
    runs = list(spec.iter_runs())
    kwargs, steady = build_run(spec.context(), runs[-1])
    params = runs[-1]["params"]
    assert kwargs["friction"].Fs == params["friction.Fs"] == 1.8
    assert params["axis.M"] == kwargs["axis"].M
    assert kwargs["sensor"].seed == params["sensor.seed"]
    assert kwargs["controller"].l0 == 20.0 and kwargs["controller"].name == "asmc"
    assert kwargs["duration"] == 0.1 and steady == 1.0
    # controller_model: nominal (default) keeps the controllers' model at the scenario's plant
    assert kwargs["nominal_axis"] == Axis() and kwargs["nominal_friction"] == LuGre()
    true = parse_sweep({**SWEEP, "controller_model": "true"})
    kwargs, _ = build_run(true.context(), runs[-1])
    assert kwargs["nominal_axis"] is None and kwargs["nominal_friction"] is None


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


def test_the_example_sweep_file_expands_as_documented():
    example = Path(__file__).resolve().parents[2] / "examples" / "sweeps" / "robustness.yaml"
    spec = load_sweep(example)
    assert len(spec) == 48  # 2 controllers x 3 grid points x 8 draws, as its header says
    runs = list(spec.iter_runs())
    assert [r["run_id"] for r in runs] == list(range(48))
    assert {r["controller"] for r in runs} == {"pid", "asmc"}
