"""Plant FRFs measured on the simulator against independent analytic references.

- sliding regime on the rigid ``sine`` stage: ``b / (-w^2 + j w a1 + a2)`` with
  ``a1 = (C + sigma2) / M``, discretised with the zero-order hold
  (``control.c2d``) and the encoder delay ``z^-d``;
- presliding: the linearisation of eqs. (1), (4), (5) about ``z = 0, v = 0``,
  spring ``beta0`` and damper ``beta1 + sigma2`` on top of ``K`` and ``C``;
- the ``flexible`` stage: its coupling resonance (load encoder) and
  anti-resonance (motor encoder) from the two-mass formulas.

Each run simulates 2 to 4 s (about a tenth of a second of wall time).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from servogantry.frequency.frf import measure_frf
from servogantry.models.base import ParameterError
from servogantry.simulation import BUILTIN_SCENARIOS

SINE = BUILTIN_SCENARIOS["sine"]


def _zoh(num: float, den: list[float], f_hz: np.ndarray, Ts: float, delay: int = 0):
    P = control.c2d(control.tf([num], den), Ts, "zoh")
    z = np.exp(2j * np.pi * f_hz * Ts)
    return P(z) * z ** (-delay)


def _compare(result, reference, band):
    f = result.frequencies_hz
    sel = (f >= band[0]) & (f <= band[1])
    ratio = result.plant[sel] / reference[sel]
    return (
        np.abs(20 * np.log10(np.abs(ratio))).max(),
        np.abs(np.degrees(np.angle(ratio))).max(),
        result.coherence[sel].min(),
    )


@pytest.mark.parametrize("delay", [0, 2])
def test_sliding_plant_of_the_sine_stage(delay):
    # tolerance: 0.5 dB and 2 degrees from 20 to 500 Hz (the 0.1 um encoder's
    # quantisation is the noise); coherence above 0.99
    sc = SINE if delay == 0 else SINE.replace(sensor=SINE.sensor.replace(delay_samples=delay))
    res = measure_frf(sc)
    a, fr = sc.axis, sc.friction
    ref = _zoh(a.K_F * a.K_u, [a.M, a.C + fr.sigma2, a.K], res.frequencies_hz, sc.Ts, delay)
    mag, phase, coherence = _compare(res, ref, (20, 500))
    assert mag < 0.5 and phase < 2.0 and coherence > 0.99
    # the default traverse: 20 vs = 0.02 m/s, raised by less than one encoder step per period
    assert res.context["regime"] == "sliding"
    assert 0.02 <= res.context["v0"] < 0.02 + sc.sensor.resolution / res.context["period"]
    assert res.context["checks"]["min_velocity"] > 0
    assert res.frequencies_hz[-1] >= 0.45 / sc.Ts * (1 - 1e-9)
    assert not res.context["report_loop"]


def test_presliding_plant_is_the_linearised_friction_spring():
    # tolerance: 1 dB from 5 to 200 Hz, ideal encoder, no disturbance; the logged |z|
    # stays below Fc / sigma0 / 10
    sc = SINE.replace(sensor=SINE.sensor.replace(resolution=0.0))
    res = measure_frf(sc, regime="presliding", disturbance=False)
    a, fr = sc.axis, sc.friction
    den = [a.M, a.C + fr.beta1 + fr.sigma2, a.K + fr.beta0]
    ref = _zoh(a.K_F * a.K_u, den, res.frequencies_hz, sc.Ts)
    mag, _, _ = _compare(res, ref, (5, 200))
    assert mag < 1.0
    assert res.context["checks"]["max_abs_z"] < fr.Fc / fr.sigma0 / 10
    # the sliding model is far off here: the test sees the regime
    sliding = _zoh(a.K_F * a.K_u, [a.M, a.C, a.K], res.frequencies_hz, sc.Ts)
    assert _compare(res, sliding, (5, 200))[0] > 10


def _peak_hz(f: np.ndarray, level_db: np.ndarray, band, lowest: bool = False) -> float:
    """Extremum of ``level_db`` in ``band``: a parabola through it and its neighbours in
    log frequency."""
    idx = np.flatnonzero((f > band[0]) & (f < band[1]))
    i = idx[np.argmin(level_db[idx]) if lowest else np.argmax(level_db[idx])]
    x, y = np.log(f[i - 1 : i + 2]), level_db[i - 1 : i + 2]
    c2, c1, _ = np.polyfit(x, y, 2)
    return float(np.exp(-c1 / (2 * c2)))


@pytest.fixture(scope="module")
def flexible():
    return BUILTIN_SCENARIOS["flexible"]


def test_flexible_stage_resonance(flexible):
    # tolerance: 2 % on the 300 Hz coupling mode (peak of |P| w^2, the rigid body's
    # roll-off removed); the phase falls by 180 +- 30 degrees across it
    res = measure_frf(flexible)
    f = res.frequencies_hz
    level = 20 * np.log10(np.abs(res.plant) * (2 * np.pi * f) ** 2)
    tm = flexible.dynamics.two_mass
    assert tm.resonance_hz == pytest.approx(300.0)
    assert _peak_hz(f, level, (150, 600)) == pytest.approx(300.0, rel=0.02)
    phase = np.degrees(np.unwrap(np.angle(res.plant)))
    below = phase[np.argmin(np.abs(f - 150))]
    above = phase[np.argmin(np.abs(f - 600))]
    # the rigid body's own phase (ZOH and the loop-free plant) changes little in between
    rigid = np.degrees(np.angle(_zoh(10.0, [1.0, 0.4, 100.0], np.array([150.0, 600.0]), 1e-4)))
    assert below - above - (rigid[0] - rigid[1]) == pytest.approx(180.0, abs=30.0)


def test_collocated_flexible_stage_antiresonance(flexible):
    # tolerance: 2 % on sqrt(k / m2) / 2 pi = 268.3 Hz (minimum of |P| w^2)
    tm = flexible.dynamics.two_mass.replace(encoder="motor")
    sc = flexible.replace(dynamics=flexible.dynamics.replace(two_mass=tm))
    res = measure_frf(sc)
    f = res.frequencies_hz
    level = 20 * np.log10(np.abs(res.plant) * (2 * np.pi * f) ** 2)
    assert tm.antiresonance_hz == pytest.approx(268.33, abs=0.01)
    assert _peak_hz(f, level, (150, 290), lowest=True) == pytest.approx(268.33, rel=0.02)


def test_grid_beyond_nyquist_is_refused():
    with pytest.raises(ParameterError, match=r"f_max = 6000 Hz.*Nyquist.*--f-max"):
        measure_frf(SINE, f_max=6000.0)


def test_a_reversing_velocity_is_refused():
    # 8 V of tones below 20 Hz swings the 0.02 m/s traverse through zero
    with pytest.raises(ParameterError, match=r"left the sliding regime.*--amplitude.*--velocity"):
        measure_frf(SINE, amplitude=8.0, f_max=20.0)


def test_the_sliding_check_watches_the_mass_that_carries_the_friction():
    """A light motor under a heavy load: the load (where the encoder reads) keeps moving
    forward while the motor, which carries the friction, would stall or reverse. The
    check is on the motor's bristle state, so a returned FRF really slid."""
    light = BUILTIN_SCENARIOS["flexible"].replace(
        dynamics={
            "two_mass": {
                "motor_mass": 0.2,
                "load_mass": 0.8,
                "frequency_hz": 300.0,
                "damping_ratio": 0.02,
            }
        }
    )
    fr = light.friction
    try:
        res = measure_frf(light)
    except ParameterError as err:
        assert "left the sliding regime" in str(err) or "clip" in str(err)
        return
    assert res.context["checks"]["min_z"] >= 0.9 * min(fr.Fc, fr.Fs) / fr.sigma0


def test_a_stable_loop_at_the_clip_is_refused():
    """A stable loop driven to the clip by the excitation (not oscillating on its own) is
    an error naming --amplitude: the loop is not linear in the excitation."""
    with pytest.raises(ParameterError, match=r"clip.*--amplitude"):
        measure_frf(SINE, "pd", amplitude=9.9, f_min=500.0, n_tones=20)


def test_a_slip_out_of_presliding_is_refused():
    # the sine scenario's 0.2 N disturbance alone moves the bristles past Fc / sigma0 / 10
    with pytest.raises(ParameterError, match=r"bristles slipped.*--no-disturbance"):
        measure_frf(SINE, regime="presliding")


def test_settings_are_checked():
    with pytest.raises(ParameterError, match="20 Stribeck velocities"):
        measure_frf(SINE, velocity=0.005)
    static = SINE.replace(friction={"model": "coulomb_viscous"})
    with pytest.raises(ParameterError, match="no presliding"):
        measure_frf(static, regime="presliding")
    with pytest.raises(ParameterError, match=r"position limit.*--velocity"):
        measure_frf(SINE, velocity=0.5)
    with pytest.raises(ParameterError, match="periods"):
        measure_frf(SINE, periods=1)
    with pytest.raises(ParameterError, match="u_max"):
        measure_frf(SINE, amplitude=12.0)
    with pytest.raises(ParameterError, match="gantry"):
        measure_frf("circle")
