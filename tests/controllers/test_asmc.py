"""The paper's ASMC (docs/theory.md eqs. (8)-(15)): derivation, observer, options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import servogantry as sg
from servogantry.controllers import ASMC, ASMCFixed, ControlContext, VelocityEstimator
from servogantry.controllers.asmc import LAYOUT

IDEAL = VelocityEstimator(method="ideal")
TS = 1e-4


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def run_compiled(controller, flip: str | None = None, **kwargs):
    """Simulate; optionally negate one packed gain, which flips the sign of its law."""
    compiled = controller.compile(ControlContext(Ts=TS))
    if flip is not None:
        params = compiled.params.copy()
        params[LAYOUT.index(flip)] *= -1.0
        compiled = dataclasses.replace(compiled, params=params)
    return sg.simulate(compiled, **kwargs)


# The sign test isolates each law: ideal velocity, estimates started at half the
# true values, projection wide enough that a wrong sign is not caught by it,
# faster adaptation, D_hat started mid-range with no dead zone, and an l1 large
# enough that the theta3 observer term of (11) matters.
SIGN_TEST = ASMC(
    velocity=IDEAL,
    theta_init=0.5,
    theta_min=0.0,
    theta_max=20.0,
    leakage=0.0,
    rate_theta1=50.0,
    rate_theta2=50.0,
    rate_theta3=50.0,
    rate_D=100.0,
    D_init=1.0,
    dead_zone=0.0,
    l1=1e4,
)
# packed gain whose sign is the sign of the correction term of each equation
FLIPS = {"(10)": "l0", "(11)": "l1", "(12)": "gamma1", "(13)": "gamma2", "(14)": "gamma3",
         "(15)": "gammaD"}  # fmt: skip


@pytest.fixture(scope="module")
def correct_rms():
    result = run_compiled(SIGN_TEST)
    assert result.success
    return rms(result["error"])


@pytest.mark.parametrize("equation", FLIPS)
def test_flipping_any_sign_of_the_derivation_degrades_tracking(equation, correct_rms):
    result = run_compiled(SIGN_TEST, flip=FLIPS[equation])
    flipped = rms(result["error"]) if result.success else np.inf
    # the encoder makes the loop chaotic at the 1e-3 level (benchmarks/README.md); the
    # weakest flip measured, (15), is 10 % worse, so 5 % is clearly above the floor
    assert flipped > 1.05 * correct_rms, (equation, flipped / correct_rms)


def test_matches_independent_c_anchor():
    """closed_loop.c with its listed gains (benchmarks/README.md: RMS e 0.1334 µm)."""
    anchor = ASMC(
        theta_init=0.5, leakage=0.0, adaptation="si",
        gamma1=1e14, gamma2=1e9, gamma3=1e19, gammaD=1e3,
    )  # fmt: skip
    result = sg.simulate(anchor)
    m = sg.tracking_metrics(result)
    # benchmarks/README.md: implementations agree to about 1e-3 relative (quantiser floor)
    np.testing.assert_allclose(m["rms_error"], 0.1334e-6, rtol=3e-3)
    np.testing.assert_allclose(m["rms_u"], 0.1088, rtol=3e-3)
    # closed_loop.c prints final th1/true 1.9616, th2/true 0.1538, th3/true 1.3191
    final = [result[f"theta{i}_hat"][-1] for i in (1, 2, 3)]
    true = [1e5, 316.2, 316.2e5]
    np.testing.assert_allclose(np.divide(final, true), [1.9616, 0.1538, 1.3191], rtol=2e-2)


def test_per_unit_rates_are_the_si_law():
    per_unit = ASMC(theta_init=0.5)
    gains = per_unit.si_gains(ControlContext(Ts=TS))
    si = ASMC(
        theta_init=0.5,
        adaptation="si",
        **dict(zip(("gamma1", "gamma2", "gamma3", "gammaD"), gains, strict=True)),
    )
    # closed_loop.c's SI gains 1e14, 1e9, 1e19, 1e3 are per-unit rates of about 15 1/s
    np.testing.assert_allclose(gains[:3], [1e14, 1e9, 1e19], rtol=2e-3)
    a, b = sg.simulate(per_unit, duration=1.0), sg.simulate(si, duration=1.0)
    np.testing.assert_array_equal(a.signals, b.signals)


def test_observer_follows_true_friction_with_true_parameters():
    # adaptation off, estimates at the true values, ideal velocity, no disturbance:
    # the only error left is the l0 s / l1 r s correction, small once s -> 0
    result = sg.simulate(ASMCFixed(velocity=IDEAL), disturbance=sg.Disturbance.none())
    steady = result.time >= 1.0
    diff = result["friction_estimate"][steady] - result["friction_force"][steady]
    assert rms(diff) < 0.01 * 1.0  # 1 % of Fc = 1 N; measured 0.18 %
    assert np.max(np.abs(diff)) < 0.05 * 1.0  # 5 % of Fc at reversals; measured 1.2 %


def test_observer_absorbs_the_matched_disturbance():
    # with the default disturbance d(t) the observers, driven by s, estimate F_f - d
    result = sg.simulate(ASMCFixed(velocity=IDEAL))
    steady = result.time >= 1.0
    lumped = result["friction_force"][steady] - result["disturbance"][steady]
    diff = result["friction_estimate"][steady] - lumped
    assert rms(diff) < 0.03  # [N]: 10 % of the 0.3 N disturbance; measured 0.017 N


def test_estimates_stay_in_projection_bounds_and_freeze_when_clipped():
    nominal = np.array([1e5, 316.2, 316.2e5])
    controller = ASMC(theta_init=0.5, theta_min=0.4, theta_max=1.2, D_max=0.5, rate_D=50.0)
    # a low u_max makes the command clip at the start and at every acceleration peak
    result = sg.simulate(controller, axis=sg.Axis(u_max=0.12), duration=3.0)
    for i in range(3):
        ratio = result[f"theta{i + 1}_hat"] / nominal[i]
        assert np.all(ratio >= 0.4 - 1e-12) and np.all(ratio <= 1.2 + 1e-12)
    assert np.all(result["D_hat"] >= 0.0) and np.all(result["D_hat"] <= 0.5)
    clipped = np.abs(result["command"]) >= 0.12
    assert clipped.sum() > 10
    step = np.diff(result["theta1_hat"], prepend=0.5 * nominal[0])
    # signals are logged after the update of their sample: no change where u clipped
    assert np.all(step[clipped] == 0.0)


def test_dead_zone_stops_d_hat():
    result = sg.simulate(ASMC(dead_zone=1.0, leakage=0.0, D_init=0.3), duration=1.0)
    np.testing.assert_array_equal(result["D_hat"], 0.3)


@pytest.mark.parametrize(
    "options",
    [
        {"observer": "exponential"},
        {"compensation": "desired"},
        {"surface": "integral"},
        {"velocity": VelocityEstimator(method="levant")},
        {"leakage": 0.0},
    ],
    ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()),
)
def test_every_option_tracks_better_than_pid(options):
    pid = sg.tracking_metrics(sg.simulate(sg.controllers.PID(), duration=4.0))
    asmc = sg.tracking_metrics(sg.simulate(ASMC(**options), duration=4.0))
    # every documented option must keep the defaults working (PID: 0.62 µm)
    assert asmc["rms_error"] < 0.7 * pid["rms_error"], asmc


def test_runtime_wrapper_reproduces_the_simulated_commands():
    compiled = ASMC().compile(ControlContext(Ts=TS))
    result = sg.simulate(compiled, duration=0.3)
    runtime = compiled.runtime()
    ref = np.column_stack(
        [result["reference"], result["reference_velocity"], result["reference_acceleration"]]
    )
    u = [
        runtime.step(y, t, r)
        for y, t, r in zip(result["measured_position"], result.time, ref, strict=True)
    ]
    # the simulator clips at the true u_max (10 V) after the controller's own clip: same here
    np.testing.assert_array_equal(np.clip(u, -10, 10), result["command"])
    assert runtime.signal("theta1_hat") == result["theta1_hat"][-1]


@pytest.mark.slow
def test_long_run_does_not_drift():
    result = sg.simulate(ASMC(), duration=60.0)
    nominal = np.array([1e5, 316.2, 316.2e5])
    for i in range(3):
        ratio = result[f"theta{i + 1}_hat"] / nominal[i]
        assert np.all((ratio >= 0.1 - 1e-12) & (ratio <= 3.0 + 1e-12))
    t, e = result.time, result["error"]
    early = rms(e[(t >= 1.0) & (t < 10.0)])
    late = rms(e[t >= 50.0])
    # the bound; measured 1.04 with the default leakage, 1.29 without it
    assert late <= 1.2 * early, (early, late)


def test_coupling_theta3_to_theta2_stops_the_burst_at_speed():
    # point-to-point at 50 mm/s: (13) and (14) have collinear regressors while sliding;
    # the independent estimates burst (RMS 1.2 µm, max 17 µm measured), the coupled ones not
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS

    kwargs = BUILTIN_SCENARIOS["point-to-point"].simulate_kwargs()
    free = sg.tracking_metrics(sg.simulate(ASMC(), **kwargs))
    coupled = sg.tracking_metrics(sg.simulate(ASMC(couple_theta23=True), **kwargs))
    pid = sg.tracking_metrics(sg.simulate(sg.controllers.PID(), **kwargs))
    assert coupled["max_error"] < 0.2 * free["max_error"]  # measured 0.96 vs 16.7 µm
    assert coupled["rms_error"] < 0.6 * pid["rms_error"]  # measured 0.28 vs 0.65 µm
    result = sg.simulate(ASMC(couple_theta23=True), duration=0.5)
    np.testing.assert_allclose(result["theta3_hat"], 1e5 * result["theta2_hat"], rtol=1e-15)
