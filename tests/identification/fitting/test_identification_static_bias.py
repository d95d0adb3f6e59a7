"""The static fit is unbiased at its own resolution, and says when sigma2 is not identified.

Two systematic errors of the plateau levels were removed: the command u_k acts
over [t_k, t_k + Ts), so the spring force K y_k paired with it lagged by
K v Ts / 2 (a viscous error of K Ts / 2 = 0.005 N s/m, 0.6 % of C + sigma2 on
the default stage, which also pulled Fc by +0.02 to +0.04 %); and the plateau
velocity was a least-squares slope (weighting the middle of the plateau)
paired with a plain mean of the force. The coverage over many seeds on data
of an independent simulator is benchmarks/identification_coverage.py.
"""

from __future__ import annotations

import pytest
from identification_fit_helpers import _quiet
from identification_stages import AXIS, VISCOUS

from servogantry.identification import EXPERIMENT_SENSOR, fit_static, run_static_experiment


@pytest.fixture(scope="module")
def fits(static_data):
    # seed 0 is the session's data; two more noise seeds
    data = [static_data] + [
        run_static_experiment(axis=AXIS, friction=VISCOUS, sensor=EXPERIMENT_SENSOR.replace(seed=s))
        for s in (1, 2)
    ]
    return [_quiet(fit_static, d, axis=AXIS)[0] for d in data]


def test_static_levels_are_unbiased_within_their_interval(fits):
    truth = {"Fc": VISCOUS.Fc, "vs": VISCOUS.vs, "viscous": AXIS.C + VISCOUS.sigma2}
    for report in fits:
        for name, true in truth.items():
            e = report[name]
            assert e.low <= true <= e.high, (name, e)
        assert report["Fc"].value == pytest.approx(truth["Fc"], rel=1.5e-4)
    # the half-sample lag of the spring force made this 0.6 %; one seed scatters by
    # about 0.3 % (the quantised loop is chaotic: RK4 x 40 scatters as much as
    # Dormand-Prince 5), the mean of the three seeds by less than 0.2 %
    mean = sum(report["viscous"].value for report in fits) / len(fits)
    assert mean == pytest.approx(truth["viscous"], rel=2e-3)


def test_sigma2_not_identified_is_warned(static):
    report, msgs = static
    # the plant fit's C already holds C + sigma2: the remainder's interval is wider than it
    assert not report["sigma2"].identified
    assert "sigma2" in report.not_identified()
    assert any("sigma2 is poorly identifiable" in m for m in msgs), msgs
    assert any("sigma2 is poorly identifiable" in m for m in report.warnings)


def test_sigma2_identified_is_not_warned(fits):
    report = fits[0]
    assert report["sigma2"].identified
    assert not any("sigma2" in w for w in report.warnings)
