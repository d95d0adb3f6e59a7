"""Random keys (sweeps/spec/distributions.py): ranges of the draws."""

from __future__ import annotations

import numpy as np
from sweep_spec_cases import BASE

from servogantry.sweeps.spec import parse_sweep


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
