"""Loop quantities and margins measured on the simulator.

Reference: the analytic discrete loop of the PID on a linear stage (Coulomb
friction of 1 uN, constant while sliding; viscous 0.5 N s/m; ideal encoder
with one sample of delay), written out here from the laws of
``controllers/pid.py`` and ``controllers/velocity.py``: ``u = (Kp e + Ki I +
Kd (yd' - v)) / b`` with ``I_k = Ts sum_{j<k} e_j`` and ``v`` the backward
difference low-passed by ``(1 - a) / (1 - a z^-1)``, times the zero-order-hold
plant and ``z^-1``; margins by python-control's ``margin()``.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import pytest

from servogantry.controllers import CONTROLLERS, PID
from servogantry.frequency.frf import FrfResult, measure_loop
from servogantry.models.base import ParameterError
from servogantry.simulation import BUILTIN_SCENARIOS

SINE = BUILTIN_SCENARIOS["sine"]
LINEAR = SINE.replace(
    sensor=SINE.sensor.replace(resolution=0.0, delay_samples=1),
    friction={"model": "coulomb_viscous", "Fc": 1e-6, "sigma2": 0.5},
)


def _analytic_loop(sc, pid: PID):
    a, Ts = sc.axis, sc.Ts
    kp, ki, kd = pid.gains()
    plant = control.tf([a.K_F * a.K_u], [a.M, a.C + sc.friction.sigma2, a.K])
    P = control.c2d(plant, Ts, "zoh") * control.tf([1.0], [1.0, 0.0], Ts)
    av = math.exp(-2 * math.pi * pid.velocity.cutoff_hz * Ts)
    zi = control.tf([1.0], [1.0, 0.0], Ts)
    C = (kp + ki * Ts * zi / (1 - zi) + kd * (1 - av) * (1 - zi) / (Ts * (1 - av * zi))) / a.b
    return control.minreal(C * P, verbose=False)


@pytest.fixture(scope="module")
def linear_loop():
    return measure_loop(LINEAR, "pid"), _analytic_loop(LINEAR, PID())


def test_margins_of_a_linear_loop_equal_the_analytic_ones(linear_loop):
    # tolerance: 0.5 dB and 1 degree (as asked; the run agrees far closer)
    res, L = linear_loop
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control's note on its 'frd' fallback
        gm, pm, _, _ = control.margin(L)
        _, _, sm, _, _, _ = control.stability_margins(L)
    assert res.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=0.5)
    assert res.phase_margin_deg == pytest.approx(pm, abs=1.0)
    assert res.modulus_margin == pytest.approx(sm, rel=0.01)
    assert res.sensitivity_peak_db == pytest.approx(-20 * math.log10(sm), abs=0.1)


def test_the_measured_loop_is_the_analytic_one(linear_loop):
    # tolerance: 0.05 dB, 0.3 degree over the whole band (a linear, noise-free loop)
    res, L = linear_loop
    ratio = res.open_loop / L(np.exp(2j * np.pi * res.frequencies_hz * res.Ts))
    assert np.abs(20 * np.log10(np.abs(ratio))).max() < 0.05
    assert np.abs(np.degrees(np.angle(ratio))).max() < 0.3
    # S, T, L are one measurement: S (1 + L) = 1, S + T = 1 (to rounding)
    np.testing.assert_allclose(res.sensitivity * (1 + res.open_loop), 1.0, rtol=1e-9)
    np.testing.assert_allclose(res.sensitivity + res.complementary, 1.0, atol=1e-12)


def test_python_control_objects(linear_loop):
    res, _ = linear_loop
    for frd, data in (
        (res.P, res.plant),
        (res.L, res.open_loop),
        (res.S, res.sensitivity),
        (res.T, res.complementary),
    ):
        assert isinstance(frd, control.FrequencyResponseData) and frd.dt == res.Ts
        np.testing.assert_allclose(frd.omega, 2 * np.pi * res.frequencies_hz)
        np.testing.assert_allclose(np.squeeze(frd.frdata), data)
    m = control.stability_margins(res.L)
    assert m[2] == pytest.approx(res.modulus_margin, rel=1e-9)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_has_a_measured_loop(name):
    # a nonlinear law (ASMC, SMC) has the margins of its small-signal response
    res = measure_loop("sine", name)
    assert isinstance(res, FrfResult) and res.context["controller"] == name
    assert math.isfinite(res.sensitivity_peak_db) and res.sensitivity_peak_db > -0.5
    assert 5.0 < res.crossover_hz < 2000.0
    assert 0.0 < res.phase_margin_deg < 120.0
    assert res.context["checks"]["min_velocity"] > 0


def test_a_controller_is_required():
    with pytest.raises(ParameterError, match="give the controller"):
        measure_loop("sine", None)
    with pytest.raises(ParameterError, match="not one of"):
        measure_loop("sine", "nope")
