"""Grid axes (sweeps/spec/grid.py): helpers, null values, run count."""

from __future__ import annotations

from sweep_spec_cases import BASE

from servogantry.sweeps.spec import parse_sweep


def test_grid_helpers_and_null():
    spec = parse_sweep({**BASE, "controllers": ["asmc"],
                        "grid": {"axis.M": {"linspace": [0.5, 1.5, 3]},
                                 "gains.asmc.lam": [None, 30]}})  # fmt: skip
    assert spec.grid["axis.M"] == [0.5, 1.0, 1.5]
    assert spec.grid["gains.asmc.lam"] == [None, 30.0]
    assert len(spec) == 6
