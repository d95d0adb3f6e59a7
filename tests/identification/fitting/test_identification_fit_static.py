"""Static friction fit (identification/fitting/static.py) on virtual data.

Realistic noise and quantisation; the issue's acceptance tolerances, from
initial guesses a factor 2 away: Fc and Fs within 3 %, vs within 10 %, the
viscous coefficient within 10 %. The reference is the true virtual stage
(tests/identification/conftest.py). The achieved errors are far smaller
(docs/identification.md); the tolerances are the issue's.
"""

from __future__ import annotations

import pytest
from identification_fit_helpers import _quiet, _rel
from identification_stages import AXIS, STRIBECK, VISCOUS

from servogantry import LuGre, Stribeck
from servogantry.identification import fit_static, steady_state_levels


def test_static_stribeck_curve(static):
    report, _ = static
    # the tolerances: Fc and Fs 3 %, vs 10 %, viscous 10 %
    assert _rel(report["Fc"].value, VISCOUS.Fc) < 0.03
    assert _rel(report["Fs"].value, VISCOUS.Fs) < 0.03
    assert _rel(report["vs"].value, VISCOUS.vs) < 0.10
    assert _rel(report["viscous"].value, AXIS.C + VISCOUS.sigma2) < 0.10
    for name in ("Fc", "Fs", "vs", "viscous"):
        assert report[name].identified, report[name]
    assert report.n_used == 2 * 14  # every plateau of the default design is usable


def test_static_from_a_guess_half_the_truth(static_data):
    guess = Stribeck(Fc=0.5 * VISCOUS.Fc, Fs=0.5 * VISCOUS.Fs, vs=0.5 * VISCOUS.vs)
    report, _ = _quiet(fit_static, static_data, axis=AXIS, initial=guess)
    # the tolerances
    assert _rel(report["Fs"].value, VISCOUS.Fs) < 0.03
    assert _rel(report["vs"].value, VISCOUS.vs) < 0.10


def test_static_splits_viscous_with_the_axis_C(static):
    report, _ = static
    # the plant fit already holds C + sigma2 in its C: the remainder is ~0 (0.02 N s/m:
    # 5 % of sigma2, the two viscous estimates' combined error)
    assert report["sigma2"].value == pytest.approx(0.0, abs=0.02)
    assert report.friction_fields["model"] == "stribeck"
    assert report.friction_fields["sigma2"] >= 0.0


def test_static_with_the_datasheet_C_recovers_sigma2(static_data):
    report, _ = _quiet(fit_static, static_data, axis=AXIS)
    # c - C with the true C = 0.4: sigma2 = 0.4 N s/m within 10 % (the viscous tolerance)
    assert _rel(report["sigma2"].value, VISCOUS.sigma2) < 0.10
    assert report.friction_fields["sigma2"] == pytest.approx(report["sigma2"].value)


def test_static_on_stribeck_data(stribeck_static_data):
    report, _ = _quiet(fit_static, stribeck_static_data, axis=AXIS)
    # a static model has the same steady state: the same tolerances hold
    assert _rel(report["Fc"].value, STRIBECK.Fc) < 0.03
    assert _rel(report["Fs"].value, STRIBECK.Fs) < 0.03
    assert _rel(report["vs"].value, STRIBECK.vs) < 0.10
    # and no dynamic parameter is reported at all
    assert not {"beta0", "beta1", "sigma0"} & set(report.estimates)
    assert report.friction_fields["model"] == "stribeck"


def test_static_levels_of_a_split_stiffness_lugre():
    lv = steady_state_levels(LuGre(sigma0=1e5, beta0=2e5, Fc=1.0, Fs=1.5))
    # docs/theory.md section 2: F_ss = beta0/sigma0 g(v)
    assert lv["Fc"] == pytest.approx(2.0) and lv["Fs"] == pytest.approx(3.0)
