"""Plant fit (identification/fitting/plant.py) on virtual data.

Realistic noise and quantisation; the issue's acceptance tolerances, from
initial guesses a factor 2 away: M within 2 %, C and K within 10 %. The
reference is the true virtual stage (tests/identification/conftest.py). The
achieved errors are far smaller (docs/identification.md); the tolerances are
the issue's.
"""

from __future__ import annotations

import pytest
from identification_fit_helpers import _quiet, _rel
from identification_stages import AXIS, LUGRE, VISCOUS

from servogantry import Axis, LuGre
from servogantry.identification import IdentifiabilityWarning, fit_plant


def test_plant_mass_damping_stiffness(plant):
    # the tolerances: M 2 %, C and K 10 %
    assert _rel(plant["M"].value, AXIS.M) < 0.02
    assert _rel(plant["C"].value, AXIS.C) < 0.10
    assert _rel(plant["K"].value, AXIS.K) < 0.10
    assert plant.success and plant.not_identified() == []


def test_plant_ratios_of_eq_2(plant):
    # b, a1, a2 are what the data determine; 1 % is 50 x the error achieved
    assert _rel(plant["b"].value, AXIS.b) < 0.01
    assert _rel(plant["a1"].value, AXIS.a1) < 0.01
    assert _rel(plant["a2"].value, AXIS.a2) < 0.01
    # derived consistently: b = K_F K_u / M, a1 = C / M (to rounding)
    assert plant["b"].value == pytest.approx(AXIS.K_F * AXIS.K_u / plant["M"].value, rel=1e-12)
    assert plant["a1"].value == pytest.approx(plant["C"].value / plant["M"].value, rel=1e-12)


def test_plant_intervals_contain_the_truth(plant):
    # noise-only 95 % intervals; the virtual data has no other error source
    for name, true in (("M", AXIS.M), ("C", AXIS.C), ("K", AXIS.K), ("Fc", LUGRE.Fc)):
        e = plant[name]
        assert e.low <= true <= e.high, (name, e)


def test_plant_sees_the_total_viscous_coefficient(viscous_plant_data):
    # C and sigma2 act alike: the plant fit measures C + sigma2 (10 %: the C tolerance)
    report, _ = _quiet(fit_plant, viscous_plant_data, axis=AXIS)
    assert _rel(report["C"].value, AXIS.C + VISCOUS.sigma2) < 0.10


def test_plant_mass_scales_with_the_assumed_force_constant(plant_data):
    # command-only data determine b: a K_F 10 % high gives M 10 % high (to the fit's 1e-4)
    wrong, _ = _quiet(fit_plant, plant_data, axis=AXIS.replace(K_F=11.0))
    good, _ = _quiet(fit_plant, plant_data, axis=AXIS)
    assert wrong["M"].value / good["M"].value == pytest.approx(1.1, rel=1e-9)
    assert wrong["b"].value == pytest.approx(good["b"].value, rel=1e-9)
    assert wrong.assumed == {"K_F": 11.0, "K_u": 1.0}


def test_plant_with_a_force_column_estimates_the_force_constant(plant_data):
    from dataclasses import replace

    data = replace(plant_data, force=AXIS.K_F * AXIS.K_u * plant_data.command)
    # the axis's K_F is wrong on purpose: the measured force overrides it
    report, _ = _quiet(fit_plant, data, axis=AXIS.replace(K_F=20.0))
    assert report["K_FKu"].value == pytest.approx(10.0, rel=1e-12)  # force / command exactly
    # the force column is a sample, not a hold: half a sample less smoothing lag;
    # the 2 % still holds
    assert _rel(report["M"].value, AXIS.M) < 0.02
    assert report.axis_fields["K_F"] == pytest.approx(10.0, rel=1e-12)


def test_plant_without_spring_flags_K():
    from servogantry.identification import run_plant_experiment

    data = run_plant_experiment(axis=Axis(M=0.5, C=0.3, K=0.0), friction=LuGre(Fc=0.5, Fs=0.8))
    with pytest.warns(IdentifiabilityWarning, match="plant fit: K is poorly identifiable"):
        report = fit_plant(data, axis=Axis(M=0.5))
    assert report.not_identified() == ["K", "a2"]
    assert _rel(report["M"].value, 0.5) < 0.02  # the M tolerance
    assert report.axis_fields["K"] >= 0.0
