"""Dynamic friction fit (identification/fitting/dynamic.py) on virtual data.

Realistic noise and quantisation; the issue's acceptance tolerances, from
initial guesses a factor 2 away: beta0 within 15 %; beta1 within 25 % or a
poorly-identifiable warning naming it; Stribeck-generated data must not
report LuGre dynamic parameters as identified. The reference is the true
virtual stage (tests/identification/conftest.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from identification_fit_helpers import _quiet, _rel
from identification_stages import AXIS, LUGRE, STRIBECK, VISCOUS

from servogantry import LuGre
from servogantry.identification import IdentifiabilityWarning, fit_dynamic, parameter_file


def test_dynamic_bristle_stiffness_and_damping(dynamic):
    report, msgs = dynamic
    # the tolerance: beta0 within 15 %
    assert _rel(report["beta0"].value, VISCOUS.beta0) < 0.15
    assert report["beta0"].identified
    # beta1 within 25 %, or a warning naming it
    beta1_ok = _rel(report["beta1"].value, VISCOUS.beta1) < 0.25
    assert beta1_ok or any("beta1" in m for m in msgs)
    # sigma0 is tied to beta0 (only beta0 g / sigma0 is observable)
    assert report["sigma0"].value == report["beta0"].value
    fr = report.friction
    assert isinstance(fr, LuGre) and fr.sigma0 == fr.beta0


def test_dynamic_on_stribeck_data_reports_nothing_identified(stribeck_dynamic_data):
    with pytest.warns(IdentifiabilityWarning) as rec:
        report = fit_dynamic(stribeck_dynamic_data, axis=AXIS, friction=STRIBECK)
    messages = [str(w.message) for w in rec]
    assert any("beta0" in m for m in messages) and any("beta1" in m for m in messages)
    assert {"beta0", "beta1", "sigma0"} <= set(report.not_identified())
    for name in ("beta0", "beta1", "sigma0"):
        assert not report[name].identified
    # and no LuGre model is written
    assert report.friction_fields is None
    doc = parameter_file([report], base={"friction": {"model": "stribeck", "Fc": 1.0}})
    assert doc["friction"] == {"model": "stribeck", "Fc": 1.0}
    assert set(doc["identification"]["dynamic"]["not_identified"]) >= {"beta0", "beta1"}


def test_dynamic_flags_beta1_when_a_slow_sine_hides_it():
    from servogantry.identification import EXPERIMENT_SENSOR, ExperimentData, simulate_open_loop

    # the classic case: a slow sine well inside presliding (0.3 N at 0.5 Hz, 1 kHz logging)
    # barely excites the bristle damping (beta1 = 30 N s/m: a 0.03 % force); beta0 is clear
    true = LUGRE.replace(beta1=30.0)
    t = np.arange(1000) * 1e-3
    command = 0.3 * np.sin(2 * np.pi * 0.5 * t) / (AXIS.K_F * AXIS.K_u)
    r = simulate_open_loop(command, 1e-3, AXIS, true, sensor=EXPERIMENT_SENSOR)
    data = ExperimentData(time=r.time, position=r["measured_position"], command=r["command"])
    report, msgs = _quiet(fit_dynamic, data, axis=AXIS, friction=true)
    assert _rel(report["beta0"].value, true.beta0) < 0.15 and report["beta0"].identified
    assert any("beta1 is poorly identifiable" in m for m in msgs), msgs
    assert report.not_identified() == ["beta1"]
    # beta0 is identified, so a LuGre model is written, beta1's flag in the record
    assert report.friction_fields["model"] == "lugre"
    assert parameter_file([report])["identification"]["dynamic"]["not_identified"] == ["beta1"]
