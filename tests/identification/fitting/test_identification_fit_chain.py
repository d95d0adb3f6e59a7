"""The three fits chained on more stages and noise seeds (slow: about 3 s per case).

The issue's acceptance tolerances, from initial guesses a factor 1.2-2 away:
Fc and Fs within 3 %, vs within 10 %, the viscous coefficient within 10 %,
beta0 within 15 %; M within 2 %, C and K within 10 %; beta1 within 25 % or
a poorly-identifiable warning naming it. The reference is the true virtual
stage of each case.
"""

from __future__ import annotations

import pytest
from identification_fit_helpers import _quiet, _rel
from identification_stages import AXIS, VISCOUS

from servogantry import Axis, LuGre, Stribeck
from servogantry.identification import fit_dynamic, fit_plant, fit_static, steady_state_levels

MISMATCH_AXIS = Axis(M=1.2, C=0.8, K=50.0)
MISMATCH = LuGre(beta0=1.5e5, sigma0=1.5e5, beta1=158.0, Fc=1.5, Fs=2.25, vs=1e-3, sigma2=0.4)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(
    ("axis", "friction"), [(AXIS, VISCOUS), (MISMATCH_AXIS, MISMATCH)], ids=["default", "mismatch"]
)
def test_chain_meets_the_tolerances_on_other_stages_and_seeds(axis, friction, seed):
    from servogantry.identification import (
        EXPERIMENT_SENSOR,
        run_dynamic_experiment,
        run_plant_experiment,
        run_static_experiment,
    )

    stage = {"axis": axis, "friction": friction, "sensor": EXPERIMENT_SENSOR.replace(seed=seed)}
    # the experimenter's prior belief is the default stage, a factor 1.2-2 from these
    plant, _ = _quiet(
        fit_plant, run_plant_experiment(**stage),
        initial=Axis(M=2 * axis.M, C=2 * axis.C, K=2 * axis.K),
    )  # fmt: skip
    lv = steady_state_levels(friction)
    static, _ = _quiet(
        fit_static, run_static_experiment(**stage), axis=plant.axis,
        initial=Stribeck(Fc=2 * lv["Fc"], Fs=2 * lv["Fs"], vs=2 * lv["vs"]),
    )  # fmt: skip
    dynamic, msgs = _quiet(
        fit_dynamic, run_dynamic_experiment(**stage), axis=plant.axis, friction=static.friction,
        initial=LuGre(beta0=0.5 * friction.beta0, sigma0=0.5 * friction.beta0,
                      beta1=2 * friction.beta1),
    )  # fmt: skip
    viscous = axis.C + friction.sigma2
    # the tolerances, each with the reference of the true stage
    assert _rel(plant["M"].value, axis.M) < 0.02
    assert _rel(plant["C"].value, viscous) < 0.10  # the plant sees C + sigma2
    assert _rel(plant["K"].value, axis.K) < 0.10
    assert _rel(static["Fc"].value, lv["Fc"]) < 0.03
    assert _rel(static["Fs"].value, lv["Fs"]) < 0.03
    assert _rel(static["vs"].value, lv["vs"]) < 0.10
    assert _rel(static["viscous"].value, viscous) < 0.10
    assert _rel(dynamic["beta0"].value, friction.beta0) < 0.15
    beta1_ok = _rel(dynamic["beta1"].value, friction.beta1) < 0.25
    assert beta1_ok or any("beta1" in m for m in msgs)
