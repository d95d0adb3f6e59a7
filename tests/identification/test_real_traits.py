"""The synthetic records with real-log traits (real_traits.py) check themselves here."""

from __future__ import annotations

import json
from dataclasses import replace
from functools import partial

import numpy as np
import pytest
from real_traits import (
    GANTRY_TRUTH,
    RACK_TRUTH,
    RPM_STEP,
    _advance,
    gantry_traverses,
    rack_sweep,
    traverse_reference,
)
from scipy.optimize import brentq
from scipy.signal import butter, sosfiltfilt

from servogantry.identification import ExperimentData, validate_frame

SHORT = {"duration": 0.6, "speeds": (0.05,), "plateau": 0.15, "dwell": 0.05,
         "resolution": 0.0, "position_noise": 0.0}  # fmt: skip


def test_the_regularised_map_is_the_closed_form_away_from_rest():
    v = np.array([-0.5, -0.02, -1e-3, 1e-3, 0.01, 0.3])
    for truth in (RACK_TRUTH, GANTRY_TRUTH):
        regularised = [truth.friction(x) for x in v]
        np.testing.assert_allclose(regularised, truth.static_map(v), rtol=0, atol=1e-9)
        assert truth.static_map(0.0) == truth.F0
        assert truth.static_map(1e-12) == pytest.approx(truth.Fs + truth.F0)
        assert truth.static_map(-1e-12) == pytest.approx(-truth.Fs_neg + truth.F0)


def test_the_offset_is_determined_only_with_the_levels():
    d = 2.0
    shifted = replace(GANTRY_TRUTH, Fc=GANTRY_TRUTH.Fc + d, Fs=GANTRY_TRUTH.Fs + d,
                      Fc_neg=GANTRY_TRUTH.Fc_neg - d, Fs_neg=GANTRY_TRUTH.Fs_neg - d,
                      F0=GANTRY_TRUTH.F0 - d)  # fmt: skip
    v = np.linspace(-0.5, 0.5, 1001)
    np.testing.assert_allclose(shifted.static_map(v[v != 0]), GANTRY_TRUTH.static_map(v[v != 0]))
    assert shifted.identifiable() == pytest.approx(GANTRY_TRUTH.identifiable())


@pytest.mark.parametrize("force", [60.0, -40.0])
def test_a_constant_force_settles_at_the_closed_form_speed(force):
    truth = RACK_TRUTH
    expected = brentq(lambda v: truth.static_map(v) - force, -5.0, -1e-6) if force < 0 else \
        brentq(lambda v: truth.static_map(v) - force, 1e-6, 5.0)  # fmt: skip
    x = v = 0.0
    for _ in range(3000):  # 15 s at 5 ms: 30 time constants M / viscous
        x, v = _advance(truth, x, v, force, 5e-3, "rk4", 20)
    assert v == pytest.approx(expected, rel=1e-10)


def test_the_closed_loop_force_on_a_plateau_is_the_static_map():
    speeds = (0.05, 0.2)
    _, s = gantry_traverses(3, duration=4.0, speeds=speeds, plateau=0.6, dwell=0.1,
                               return_states=True)  # fmt: skip
    _, _, v_ref = traverse_reference(speeds, 0.6, 2.0, 0.1, 4.0, 1000.0)
    for speed in speeds:
        for sign in (1.0, -1.0):
            on = np.flatnonzero(np.abs(v_ref - sign * speed) < 1e-12)
            runs = np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)
            inner = max(runs, key=len)[300:-50]  # the plateau, past the loop's transient
            assert inner.size > 200
            mean = s["force"][inner].mean()
            assert mean == pytest.approx(float(GANTRY_TRUTH.static_map(sign * speed)), abs=0.3)


def test_the_rack_velocity_is_logged_in_one_rpm_steps():
    assert pytest.approx(0.333333e-3, rel=1e-5) == RPM_STEP
    data = rack_sweep(1)
    steps = data.velocity / RPM_STEP
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    levels = np.unique(np.round(steps))
    assert np.min(np.diff(levels)) == 1.0 and levels.max() == pytest.approx(0.6 / RPM_STEP, 0.02)
    assert np.all(data.velocity >= 0.0)  # one direction


def test_the_encoder_is_quantised_to_its_resolution():
    data = gantry_traverses(2, duration=2.0, resolution=1e-6)
    counts = data.position / 1e-6
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_solve_ivp_agrees_with_the_fixed_step_integration():
    _, fine = rack_sweep(0, duration=0.1, substeps=10, return_states=True)
    _, ref = rack_sweep(0, duration=0.1, integrator="solve_ivp", return_states=True)
    np.testing.assert_allclose(fine["v"], ref["v"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(fine["x"], ref["x"], rtol=0, atol=1e-7)
    # through the reversal and at rest, where the regularised sign is stiff
    _, fine = gantry_traverses(0, substeps=40, return_states=True, **SHORT)
    _, ref = gantry_traverses(0, integrator="solve_ivp", return_states=True, **SHORT)
    _, default = gantry_traverses(0, return_states=True, **SHORT)
    assert np.ptp(ref["v"]) > 0.1  # both directions
    np.testing.assert_allclose(fine["v"], ref["v"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(default["v"], ref["v"], rtol=0, atol=5e-5)


def test_the_records_have_the_stated_shape_and_pass_the_checks():
    rack = rack_sweep(0)
    assert len(rack) == 1000 and rack.Ts == pytest.approx(5e-4)
    assert rack.command is None and rack.velocity.max() == pytest.approx(0.6, abs=0.02)
    peak = rack.time[np.argmax(rack.velocity)]
    assert 0.2 < peak < 0.3 and rack.velocity[-1] == 0.0
    gantry = gantry_traverses(0, duration=5.0, speeds=(0.02, 0.1), plateau=0.5)
    assert len(gantry) == 5000 and gantry.Ts == pytest.approx(1e-3)
    assert np.abs(gantry.command).max() <= 10.0
    assert np.std(gantry.force - 60.0 * gantry.command) == pytest.approx(0.5, rel=0.1)
    for data in (rack, gantry):
        assert isinstance(data, ExperimentData)
        assert data.metadata["true"]["M"] in (24.7, 95.0)
        json.dumps(data.metadata)  # writable as a CSV's metadata line
        validate_frame(data.to_frame(), source=data.source)


def test_a_seed_fixes_the_record_and_another_changes_it():
    a, b, c = rack_sweep(4), rack_sweep(4), rack_sweep(5)
    np.testing.assert_array_equal(a.force, b.force)
    assert not np.array_equal(a.force, c.force)


def test_pulses_push_the_plant_but_not_the_log():
    quiet, s0 = gantry_traverses(1, duration=3.0, speeds=(0.1,), plateau=0.5, return_states=True)
    hit, s1 = gantry_traverses(1, duration=3.0, speeds=(0.1,), plateau=0.5, pulses=2,
                               return_states=True)  # fmt: skip
    assert len(hit.metadata["pulses"]) == 2 and quiet.metadata["pulses"] == []
    assert np.abs(s1["x"] - s0["x"]).max() > 1e-6  # the stage felt them
    residual = hit.force - 60.0 * hit.command  # the log: noise only
    assert np.abs(residual).max() < 5 * 0.5


def _inverse_dynamics(data, velocity, vs, cutoff, mass=None, v_min=2e-3):
    """Plain least squares of F = M a + f(v): the records are consistent with their truth."""
    sos = butter(2, cutoff, fs=1.0 / data.Ts, output="sos")
    filt = partial(sosfiltfilt, sos)
    v_f = filt(velocity)
    a_f = np.gradient(v_f, data.Ts)
    pos, neg = (velocity > 0).astype(float), (velocity < 0).astype(float)
    g = np.exp(-((velocity / vs) ** 2))
    cols = [filt(c) for c in (pos, pos * g, pos * velocity, -neg, -neg * g, neg * velocity)]
    force = filt(data.force) - (0.0 if mass is None else mass * a_f)
    X = np.column_stack(cols if mass is not None else [a_f, *cols])
    moving = np.abs(v_f) > v_min
    theta, *_ = np.linalg.lstsq(X[moving], force[moving], rcond=None)
    names = ["Fc", "dFs", "viscous", "Fc_neg", "dFs_neg", "viscous_neg"]
    return dict(zip(names if mass is not None else ["M", *names], theta, strict=True))


def test_the_records_obey_their_truth_under_inverse_dynamics():
    gantry = gantry_traverses(0, duration=26.0)
    truth = gantry.metadata["identifiable"]
    fit = _inverse_dynamics(gantry, np.gradient(gantry.position, gantry.Ts), 0.01, 20.0)
    assert fit["M"] == pytest.approx(truth["M"], rel=0.01)
    assert fit["Fc"] == pytest.approx(truth["Fc+F0"], abs=0.5)
    assert fit["Fc_neg"] == pytest.approx(truth["Fc_neg-F0"], abs=0.5)
    assert fit["viscous"] == pytest.approx(truth["viscous"], rel=0.02)
    assert fit["viscous_neg"] == pytest.approx(truth["viscous_neg"], rel=0.02)
    rack = rack_sweep(0)
    fit = _inverse_dynamics(rack, rack.velocity, 0.035, 30.0, mass=RACK_TRUTH.M)
    assert fit["Fc"] == pytest.approx(rack.metadata["identifiable"]["Fc+F0"], abs=0.5)
    assert fit["viscous"] == pytest.approx(RACK_TRUTH.viscous, rel=0.02)
