"""The fit chain shared by the fit tests (run once per session).

Plant, then static, then dynamic fit of the virtual data of
tests/identification/conftest.py, each from an initial guess a factor 2
away; the static fit takes the plant fit's stage, the dynamic fit the stage
and the static friction.
"""

from __future__ import annotations

import pytest
from identification_fit_helpers import _quiet
from identification_stages import AXIS, VISCOUS
from synthetic_records import SYMMETRIC, TRUTH, accelerating_sweep, closed_loop_traverses

from servogantry import Axis, LuGre, Stribeck
from servogantry.identification import fit_dynamic, fit_plant, fit_static


@pytest.fixture(scope="session")
def plant(plant_data):
    # initial guess a factor 2 away in each of M, C, K
    report, msgs = _quiet(
        fit_plant, plant_data, axis=AXIS, initial=Axis(M=2 * AXIS.M, C=2 * AXIS.C, K=2 * AXIS.K)
    )
    assert not msgs, msgs
    return report


@pytest.fixture(scope="session")
def plant_viscous(viscous_plant_data):
    return _quiet(fit_plant, viscous_plant_data, axis=AXIS)[0]


@pytest.fixture(scope="session")
def static(static_data, plant_viscous):
    guess = Stribeck(Fc=2 * VISCOUS.Fc, Fs=2 * VISCOUS.Fs, vs=2 * VISCOUS.vs, sigma2=0.0)
    report, msgs = _quiet(fit_static, static_data, axis=plant_viscous.axis, initial=guess)
    return report, msgs


@pytest.fixture(scope="session")
def dynamic(dynamic_data, plant_viscous, static):
    # the chain: plant and static fits feed the dynamic one; guess a factor 2 away
    guess = LuGre(beta0=2 * VISCOUS.beta0, sigma0=2 * VISCOUS.beta0, beta1=0.5 * VISCOUS.beta1)
    return _quiet(
        fit_dynamic, dynamic_data, axis=plant_viscous.axis, friction=static[0].friction,
        initial=guess,
    )  # fmt: skip


# records like real logs, from an independent model (synthetic_records.py)
@pytest.fixture(scope="session")
def symmetric_loop():
    return closed_loop_traverses(SYMMETRIC)


@pytest.fixture(scope="session")
def asymmetric_loop():
    return closed_loop_traverses(TRUTH, seed=1)


@pytest.fixture(scope="session")
def sweep():
    return accelerating_sweep(TRUTH)


@pytest.fixture(scope="session")
def negative_viscous_loop():
    # friction falling with speed: a fit of it must not pass for identified
    truth = {**SYMMETRIC, "viscous": -60.0, "viscous_neg": -60.0}
    return closed_loop_traverses(truth, speeds=(0.03, 0.06, 0.1))
