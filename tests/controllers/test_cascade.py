"""The drive cascade: its law sample by sample, its design rule, delay, anti-windup, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import servogantry as sg
from servogantry.controllers import CONTROLLERS, Cascade, ControlContext
from servogantry.controllers.cascade import LAYOUT, MAX_DELAY, STATE_LAYOUT
from servogantry.controllers.names import CONTROLLER_NAMES
from servogantry.errors import ParameterError
from servogantry.models.parameters import Axis
from servogantry.simulation.assessment import assess_result
from servogantry.simulation.metrics import tracking_metrics
from servogantry.simulation.scenario import load_scenario

CTX = ControlContext(Ts=1e-3, axis=Axis(M=95.0, K_F=50.0, K_u=2.0, u_max=10.0))
DRIVE = {"position_gain": 30.0, "velocity_gain": 40.0, "velocity_integral_time": 0.05,
         "velocity_filter_hz": 120.0, "delay_samples": 1}  # fmt: skip


def test_cascade_is_registered_last():
    assert CONTROLLER_NAMES[-1] == "cascade"
    assert CONTROLLERS["cascade"] is Cascade


def _numpy_law(gains, ctx, ys, vs, refs, n):
    """The law of the module docstring written again, sample by sample (no kernel)."""
    names = ("position_gain", "velocity_gain", "velocity_integral_time", "velocity_filter_hz")
    kp, kv, ti, fv = (gains[k] for k in names)
    a = math.exp(-2.0 * math.pi * fv * ctx.Ts)
    vf = integral = 0.0
    formed, out = [], []
    for y, v, (yd, yd1, _) in zip(ys, vs, refs, strict=True):
        vd = kp * (yd - y) + yd1
        vf = a * vf + (1.0 - a) * v
        c = kv * (vd - vf + (integral / ti if ti > 0 else 0.0))
        clipped = np.clip(c, -ctx.axis.u_max, ctx.axis.u_max)
        if clipped == c:
            integral += ctx.Ts * (vd - vf)
        formed.append(clipped)
        out.append(formed[-1 - n] if len(formed) > n else 0.0)
    return np.array(out)


@pytest.mark.parametrize("n", [0, 1, 3, MAX_DELAY])
def test_kernel_is_the_documented_law_with_its_delay(n):
    ctrl = Cascade(**{**DRIVE, "delay_samples": n})
    compiled = ctrl.compile(CTX)
    assert compiled.params.shape == (len(LAYOUT),)
    assert compiled.initial_state.shape == (len(STATE_LAYOUT),)
    rng = np.random.default_rng(1)
    ys = 1e-3 * rng.standard_normal(200)
    vs = 1e-2 * rng.standard_normal(200)
    refs = np.column_stack([2e-3 * np.ones(200), 5e-3 * np.ones(200), np.zeros(200)])
    state = compiled.initial_state.copy()
    sig = np.zeros(3)
    got = [compiled.kernel(compiled.params, state, y, v, 0.0, r, sig)
           for y, v, r in zip(ys, vs, refs, strict=True)]  # fmt: skip
    np.testing.assert_allclose(got, _numpy_law(DRIVE, CTX, ys, vs, refs, n), rtol=1e-12,
                               atol=1e-15)  # fmt: skip
    assert got[:n] == [0.0] * n  # nothing formed before the delay has passed


def test_p_only_and_explicit_settings_are_packed_as_given():
    p = Cascade(position_gain=25.0, velocity_gain=80.0).compile(CTX).params
    assert p[LAYOUT.index("Kp")] == 25.0 and p[LAYOUT.index("Kv")] == 80.0
    assert p[LAYOUT.index("Ki")] == 0.0  # a given velocity gain without Ti: P only
    p = Cascade(**DRIVE, u_max=5.0).compile(CTX).params
    assert p[LAYOUT.index("Ki")] == pytest.approx(20.0)
    assert p[LAYOUT.index("u_max")] == 5.0 and p[LAYOUT.index("n")] == 1.0


def test_default_design_rule_follows_the_axis_and_the_sample_delay():
    g = Cascade().cascade_gains(CTX)
    w = 0.3 / (2 * CTX.Ts)  # 1 kHz, one sample of delay: the phase budget rules
    assert g["velocity_gain"] == pytest.approx(w * 95.0 / 100.0)
    assert g["position_gain"] == pytest.approx(w / 4)
    assert g["velocity_integral_time"] == pytest.approx(4 / w)
    assert g["velocity_filter_hz"] == pytest.approx(5 * w / (2 * math.pi))
    fast = Cascade().cascade_gains(ControlContext(Ts=1e-4))
    assert fast["velocity_gain"] == pytest.approx(2 * math.pi * 100.0 / 10.0)  # capped at 100 Hz


def test_integrator_freezes_while_clipped():
    compiled = Cascade(**{**DRIVE, "delay_samples": 0}).compile(CTX)
    state = compiled.initial_state.copy()
    u = compiled.kernel(compiled.params, state, 0.0, 0.0, 0.0, np.array([1.0, 0.0, 0.0]),
                        np.zeros(3))  # fmt: skip
    assert u == CTX.axis.u_max
    assert state[STATE_LAYOUT.index("integral")] == 0.0


def test_default_scenario_is_stable_and_tracks_like_the_pid():
    sc = load_scenario("sine").replace(duration=3.0)
    runs = {name: sg.simulate(sc.controller(name), **sc.simulate_kwargs())
            for name in ("cascade", "pid")}  # fmt: skip
    judged = assess_result(runs["cascade"], sc.steady_after)
    assert runs["cascade"].success and judged.status == "OK", judged.reasons
    rms = {k: tracking_metrics(r, steady_after=sc.steady_after)["rms_error_steady"]
           for k, r in runs.items()}  # fmt: skip
    assert rms["cascade"] < 2.0 * rms["pid"]
    assert np.max(np.abs(runs["cascade"]["command"])) < 0.5 * sc.axis.u_max


def test_slow_drive_with_delay_is_stable_at_1khz():
    axis = Axis(M=95.0, C=0.0, K=0.0, K_F=50.0, K_u=2.0)
    friction = {"model": "coulomb_viscous", "Fc": 20.0, "sigma2": 50.0}
    run = sg.simulate(Cascade(), duration=4.0, Ts=1e-3, axis=axis, friction=friction)
    assert run.success and assess_result(run, 1.0).status == "OK"
    e = run["reference"] - run["position"]
    assert np.max(np.abs(e[run.time > 1.0])) < 2e-4  # of a 1 mm sine, against 20 N Coulomb


LE, GE, GT = ("less than or equal to", "greater than or equal to", "greater than")


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"delay_samples": 9}, f"Cascade.delay_samples = 9: input should be {LE} 8"),
        ({"delay_samples": -1}, f"Cascade.delay_samples = -1: input should be {GE} 0"),
        ({"delay_samples": 1.5}, "Cascade.delay_samples: must be a whole number of samples, "
                                 "0 to 8"),
        ({"position_gain": 0.0}, f"Cascade.position_gain = 0.0: input should be {GT} 0"),
        ({"velocity_gain": -3.0}, f"Cascade.velocity_gain = -3.0: input should be {GT} 0"),
        ({"velocity_integral_time": -1.0},
         f"Cascade.velocity_integral_time = -1.0: input should be {GE} 0"),
        ({"velocity_feedforward": 3.0},
         f"Cascade.velocity_feedforward = 3.0: input should be {LE} 2"),
        ({"u_max": 0.0}, f"Cascade.u_max = 0.0: input should be {GT} 0"),
    ],
)  # fmt: skip
def test_bad_settings_name_the_field_and_its_range(settings, message):
    with pytest.raises(ParameterError) as err:
        Cascade(**settings)
    assert message in str(err.value)


def test_a_velocity_filter_above_nyquist_is_refused_naming_it():
    with pytest.raises(ParameterError, match=r"cascade.velocity_filter_hz = 600 Hz: must be in "
                                             r"\(0, 500\) Hz"):  # fmt: skip
        Cascade(velocity_filter_hz=600.0).compile(CTX)
