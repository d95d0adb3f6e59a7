"""Sweep expansion (sweeps/spec/expansion.py): deterministic runs.

Spec (docs/sweeps.md): runs are numbered 0..N-1 in the order scenario,
controller, grid point, sample; random draws come from ``default_rng(seed)``,
one key after another, drawn up front; an error of a combination of values
names the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sweep_spec_cases import BASE, _error

from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis
from servogantry.sweeps.spec import build_run, load_sweep, parse_sweep


def test_combination_error_names_the_run():
    msg = _error({
        "controllers": ["pid"],
        "grid": {"friction.Fc": [1.0, 1.2]},  # each fine alone (base Fs = 1.5)
        "random": {"friction.Fs": {"uniform": [1.1, 2.0]}},  # each fine alone (base Fc = 1)
        "samples": 30, "seed": 3,
    })  # fmt: skip
    assert msg.startswith("run ")
    assert "friction.Fc = 1.2" in msg and "must be >= Fc" in msg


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


def test_the_example_sweep_file_expands_as_documented():
    example = Path(__file__).resolve().parents[2] / "examples" / "sweeps" / "robustness.yaml"
    spec = load_sweep(example)
    assert len(spec) == 48  # 2 controllers x 3 grid points x 8 draws, as its header says
    runs = list(spec.iter_runs())
    assert [r["run_id"] for r in runs] == list(range(48))
    assert {r["controller"] for r in runs} == {"pid", "asmc"}


def test_a_filter_and_a_mode_are_swept_by_index():
    """``command_filters.<i>.<field>`` and ``dynamics.modes.<i>.<field>`` reach the run."""
    from servogantry.models.base import ParameterError

    base = {"scenario": "flexible-notch", "controllers": ["pid"], "duration": 0.1}
    spec = parse_sweep({**base, "grid": {"command_filters.0.frequency_hz": [280.0, 320.0],
                                         "command_filters.0.width": [0.4]}})  # fmt: skip
    runs = list(spec.iter_runs())
    assert len(runs) == 2
    kwargs, _ = build_run(spec.context(), runs[1])
    (notch,) = kwargs["command_filters"]
    assert notch.frequency_hz == 320.0 and notch.width == 0.4 and notch.depth_db == -40.0
    assert kwargs["dynamics"].two_mass.resonance_hz == pytest.approx(300.0)
    with_mode = {"fixed": {"dynamics.modes": [{"frequency_hz": 900.0, "modal_mass": 3.0}]}}
    spec = parse_sweep({**BASE, "controllers": ["pid"], **with_mode,
                        "grid": {"dynamics.modes.0.damping_ratio": [0.01, 0.05]}})  # fmt: skip
    kwargs, _ = build_run(spec.context(), list(spec.iter_runs())[1])
    assert kwargs["dynamics"].modes[0].damping_ratio == 0.05
    cases = (("command_filters.1.width", "1 entries; index 1"),
             ("command_filters.frequency_hz", "command_filters.<index>.<field>"))  # fmt: skip
    for bad, match in cases:
        with pytest.raises(ParameterError, match=match):
            parse_sweep({**base, "grid": {bad: [0.3]}})
