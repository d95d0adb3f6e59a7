"""Linear plant and controller models against independent computations.

Closed-form responses, scipy's zero-order hold, a fine ``solve_ivp`` of the
held, delayed command, the compiled PID/PD and filter kernels, and the
simulator itself in steady sliding.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

from servogantry.controllers.asmc import ASMC
from servogantry.controllers.base import ControlContext
from servogantry.controllers.filters import (
    LowPass,
    Notch,
    chain_response,
    filter_apply,
    pack_filters,
)
from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.controllers.pd import PD
from servogantry.controllers.pid import PID
from servogantry.controllers.velocity import VelocityEstimator
from servogantry.frequency.linear_control import (
    filter_chain_model,
    pid_model,
    scenario_controller_model,
)
from servogantry.frequency.linear_plant import (
    discrete_plant_model,
    plant_model,
    scenario_plant_model,
)
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Actuator, Dynamics, Mode, TwoMass
from servogantry.models.friction import CoulombViscous, Dahl, LuGre, Stribeck
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation import simulate
from servogantry.simulation.scenario import load_scenario

W = 2 * np.pi * np.logspace(-1, 4, 40)  # [rad/s]
TS = 1e-4


def response(sys, w):
    """Complex frequency response of a SISO system at ``w`` [rad/s]."""
    return np.asarray(control.frequency_response(sys, w).complex).reshape(-1)


def below_nyquist(Ts):
    """The frequencies of ``W`` below the Nyquist frequency of ``Ts`` [rad/s]."""
    w = W
    return w[w * Ts < np.pi]


def rigid(axis, a1_extra, a2_extra, w):
    """``b / (-w^2 + j w a1 + a2)`` with the friction's damping and stiffness added."""
    a1 = (axis.C + a1_extra) / axis.M
    a2 = (axis.K + a2_extra) / axis.M
    return axis.b / (-(w**2) + 1j * w * a1 + a2)


@pytest.mark.parametrize(
    "friction",
    [LuGre(sigma2=0.7), Dahl(sigma2=0.3), Stribeck(sigma2=0.2), CoulombViscous(sigma2=1.1), None],
)
def test_rigid_sliding_matches_the_closed_form(friction):
    axis = Axis(M=1.3, C=0.4, K=100.0, K_F=8.0)
    sigma2 = 0.0 if friction is None else friction.sigma2
    got = response(plant_model(axis, friction, regime="sliding"), W)
    want = rigid(axis, sigma2, 0.0, W)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


@pytest.mark.parametrize(
    "friction, beta0, beta1",
    [(LuGre(beta0=8e4, beta1=250.0, sigma2=0.5), 8e4, 250.0), (Dahl(sigma0=3e4), 3e4, 0.0)],
)
def test_rigid_presliding_matches_the_closed_form(friction, beta0, beta1):
    axis = Axis(M=0.5, C=0.3)
    got = response(plant_model(axis, friction, regime="presliding"), W)
    want = rigid(axis, beta1 + friction.sigma2, beta0, W)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


def test_pade_delay_follows_the_exact_delay_at_low_frequency():
    axis, delay = Axis(), 2.5e-4
    plain = plant_model(axis, LuGre())
    delayed = plant_model(axis, LuGre(), Dynamics(actuator=Actuator(delay=delay)), pade_order=4)
    w = W[W * delay < 0.3]
    # a 4th-order Pade of exp(-x) is off by about x^9 / 1e8: below 2e-13 here
    got = response(delayed, w) / response(plain, w)
    np.testing.assert_allclose(got, np.exp(-1j * w * delay), rtol=1e-10, atol=0)
    assert delayed.nstates == plain.nstates + 4
    # order 0 drops the delay
    none = plant_model(axis, LuGre(), Dynamics(actuator=Actuator(delay=delay)), pade_order=0)
    np.testing.assert_allclose(response(none, W), response(plain, W), rtol=1e-12)


FLEX = Dynamics(
    two_mass=TwoMass(frequency_hz=300.0, damping_ratio=0.02),
    modes=(Mode(frequency_hz=1200.0, damping_ratio=0.03, modal_mass=3.0),),
    actuator=Actuator(bandwidth_hz=2500.0),
)


def test_discrete_model_without_delay_is_scipys_zero_order_hold():
    axis = Axis()
    cont = plant_model(axis, LuGre(sigma2=0.2), FLEX)
    disc = discrete_plant_model(axis, LuGre(sigma2=0.2), FLEX, TS)
    Ad, Bd, Cd, Dd, _ = cont2discrete((cont.A, cont.B, cont.C, cont.D), TS, method="zoh")
    ref = control.ss(Ad, Bd, Cd, Dd, TS)
    w = below_nyquist(TS)
    np.testing.assert_allclose(response(disc, w), response(ref, w), rtol=1e-9, atol=0)
    assert disc.dt == TS and disc.input_labels == ["u [V]"] and disc.output_labels == ["y [m]"]
    assert np.all(disc.D == 0.0)


def _held_delayed_simulation(cont, u, Ts, delay):
    """Encoder position at ``t_k`` of ``x' = A x + B u(t - delay)``, ``u`` held per period,
    by ``solve_ivp`` on each piece where the delayed command is constant."""
    A, B, C = cont.A, cont.B, cont.C
    n = len(u)
    switches = sorted({k * Ts + delay for k in range(n)} | {k * Ts for k in range(n)})
    x = np.zeros(A.shape[0])
    out = np.zeros(n)
    t_prev = 0.0
    for t in [*switches, n * Ts]:
        if t > t_prev + 1e-15:
            j = math.floor((t_prev - delay) / Ts + 1e-9)  # command index applied in the piece
            uj = u[j] if j >= 0 else 0.0
            sol = solve_ivp(
                lambda _t, s, uj=uj: A @ s + B[:, 0] * uj,
                (t_prev, t),
                x,
                method="DOP853",
                rtol=1e-11,
                atol=1e-20,
            )
            x = sol.y[:, -1]
        k = round(t / Ts)
        if abs(t - k * Ts) < 1e-12 and k < n:
            out[k] = (C @ x)[0]
        t_prev = t
    return out


def test_fractional_delay_matches_a_fine_simulation_of_the_held_delayed_command():
    Ts, delay, n = 2e-4, 2.37 * 2e-4, 80
    axis = Axis(K=0.0)
    lagged = FLEX.replace(actuator=Actuator(bandwidth_hz=2500.0, delay=delay))
    u = np.random.default_rng(3).normal(0.0, 1.0, n)
    u[0] = 0.0
    disc = discrete_plant_model(axis, LuGre(), lagged, Ts, Sensor(delay_samples=1))
    got = control.forced_response(disc, T=np.arange(n) * Ts, U=u).outputs
    cont = plant_model(axis, LuGre(), FLEX)  # the same plant without the delay
    y = _held_delayed_simulation(cont, u, Ts, delay)
    want = np.concatenate([[0.0], y[:-1]])  # one sample of encoder delay
    scale = np.max(np.abs(want))
    assert scale > 0
    # DOP853 at rtol 1e-11: they agree to about 1e-14 of the largest reading, while a
    # delay off by 0.07 periods (2.3 Ts) is 3e-3 off
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale)


def test_discrete_model_is_what_the_simulator_sees_in_sliding():
    # open loop at steady sliding (0.05 m/s >> vs = 1 mm/s): the difference of two runs
    # with and without a small random command is the linear response to it
    Ts, n, v0 = 1e-4, 400, 0.05
    axis = Axis(K=0.0)
    friction = LuGre(sigma2=0.3)
    dyn = FLEX.replace(actuator=Actuator(bandwidth_hz=2500.0, delay=1.6e-4))
    sensor = Sensor(resolution=0.0, delay_samples=1)
    u0 = (axis.C * v0 + friction.Fc + friction.sigma2 * v0) / (axis.K_F * axis.K_u)
    du = np.random.default_rng(5).normal(0.0, 2e-3, n)

    def run(u):
        res = simulate(
            OpenLoopCommand(command=tuple(u)),
            duration=n * Ts,
            Ts=Ts,
            axis=axis,
            friction=friction,
            sensor=sensor,
            disturbance=Disturbance.none(),
            dynamics=dyn,
            initial_state=(0.0, v0, friction.Fc / friction.sigma0),
        )
        assert res.success
        return res["measured_position"]

    measured = run(u0 + du) - run(np.full(n, u0))
    disc = discrete_plant_model(axis, friction, dyn, Ts, sensor)
    model = control.forced_response(disc, T=np.arange(n) * Ts, U=du).outputs
    scale = np.max(np.abs(model))
    # they agree to about 1e-9 of the response (friction's second-order terms, the
    # integrator); a delay off by 0.1 periods is 6e-4 off
    np.testing.assert_allclose(measured, model, rtol=0, atol=1e-8 * scale)


@pytest.mark.parametrize("encoder", ["load", "motor"])
def test_two_mass_resonance_and_antiresonance(encoder):
    m1, m2, k = 0.8, 0.2, 5e5
    dyn = Dynamics(two_mass=TwoMass(motor_mass=m1, load_mass=m2, stiffness=k, encoder=encoder))
    sys = plant_model(Axis(M=m1 + m2, C=0.0, K=0.0), LuGre(), dyn)  # sigma2 = 0: no damping
    poles = control.poles(sys)
    resonance = np.max(np.abs(poles.imag)) / (2 * np.pi)
    assert resonance == pytest.approx(math.sqrt(k * (m1 + m2) / (m1 * m2)) / (2 * np.pi), rel=1e-6)
    zeros = control.zeros(sys)
    if encoder == "load":
        assert zeros.size == 0
    else:
        anti = np.max(np.abs(zeros.imag)) / (2 * np.pi)
        assert anti == pytest.approx(math.sqrt(k / m2) / (2 * np.pi), rel=1e-6)
        assert np.max(np.abs(zeros.real)) < 1e-6 * anti


def test_a_further_mode_adds_its_compliance():
    axis = Axis()
    mode = Mode(frequency_hz=800.0, damping_ratio=0.05, modal_mass=2.0)
    base = plant_model(axis, LuGre())
    both = plant_model(axis, LuGre(), Dynamics(modes=(mode,)))
    w0 = 2 * np.pi * mode.frequency_hz
    extra = axis.K_F * axis.K_u / (mode.modal_mass * (-(W**2) + 2j * 0.05 * w0 * W + w0**2))
    np.testing.assert_allclose(response(both, W), response(base, W) + extra, rtol=1e-9)


def _kernel_commands(controller, y):
    runtime = controller.compile(ControlContext(Ts=TS, axis=Axis())).runtime()
    return np.array([runtime.step(yk, k * TS, [0.0, 0.0, 0.0]) for k, yk in enumerate(y)])


@pytest.mark.parametrize(
    "controller",
    [PID(), PID(kp=2e5, ki=1e6, kd=500.0, velocity=VelocityEstimator(cutoff_hz=800.0)), PD()],
)
@pytest.mark.parametrize("signal", ["impulse", "random"])
def test_pid_model_matches_the_compiled_kernel(controller, signal):
    n = 300
    if signal == "impulse":
        y = np.zeros(n)
        y[1] = 1e-6
    else:
        y = np.random.default_rng(1).normal(0.0, 1e-6, n)
        y[0] = 0.0  # the estimator starts from its first sample (module docstring)
    u = _kernel_commands(controller, y)
    assert np.max(np.abs(u)) < 10.0  # nothing clipped
    model = pid_model(controller, ControlContext(Ts=TS, axis=Axis()))
    got = -control.forced_response(model, T=np.arange(n) * TS, U=y).outputs
    np.testing.assert_allclose(got, u, rtol=0, atol=1e-9 * np.max(np.abs(u)))


def test_pid_model_is_the_documented_transfer_function():
    controller = PID(kp=2e5, ki=1e6, kd=500.0)
    kp, ki, kd = controller.gains()
    axis = Axis(M=0.7)
    a = math.exp(-2 * np.pi * controller.velocity.cutoff_hz * TS)
    w = below_nyquist(TS)
    z = np.exp(1j * w * TS)
    want = (kp + ki * TS / (z - 1) + kd * (1 - a) / TS * (z - 1) / (z - a)) / axis.b
    got = response(pid_model(controller, ControlContext(Ts=TS, axis=axis)), w)
    np.testing.assert_allclose(got, want, rtol=1e-9)


FILTERS = [
    Notch(frequency_hz=300.0, width=0.3),
    LowPass(frequency_hz=1500.0, order=1),
    LowPass(frequency_hz=2500.0),
]


def test_filter_chain_model_matches_the_compiled_chain():
    packed, state = pack_filters(FILTERS, TS)
    x = np.random.default_rng(2).normal(0.0, 1.0, 200)
    want = np.array([filter_apply(packed, state, xi) for xi in x])
    model = filter_chain_model(FILTERS, TS)
    got = control.forced_response(model, T=np.arange(x.size) * TS, U=x).outputs
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.max(np.abs(want)))
    f = np.logspace(0, 3.6, 30)
    np.testing.assert_allclose(
        response(model, 2 * np.pi * f), chain_response(packed, f, TS), rtol=1e-9
    )
    assert model.nstates == 5  # 2 + 1 + 2: a first-order section has one state
    assert filter_chain_model([], TS).nstates == 0


def test_pid_with_its_filter_chain_is_the_product():
    ctx = ControlContext(Ts=TS, axis=Axis())
    law = pid_model(PID(), ctx)
    full = pid_model(PID(), ctx, FILTERS)
    packed, _ = pack_filters(FILTERS, TS)
    f = np.logspace(0, 3.6, 30)
    want = response(law, 2 * np.pi * f) * chain_response(packed, f, TS)
    np.testing.assert_allclose(response(full, 2 * np.pi * f), want, rtol=1e-9)
    assert full.output_labels == ["-u [V]"]


def test_scenario_models():
    scenario = load_scenario("flexible").replace(command_filters=[Notch(frequency_hz=300.0)])
    plant = scenario_plant_model(scenario)
    direct = discrete_plant_model(
        scenario.axis, scenario.friction, scenario.dynamics, scenario.Ts, scenario.sensor
    )
    w = below_nyquist(scenario.Ts)
    np.testing.assert_allclose(response(plant, w), response(direct, w), rtol=1e-12)
    cont = scenario_plant_model(scenario, discrete=False)
    assert cont.dt == 0 and cont.nstates == 4
    ctrl = scenario_controller_model(scenario, "pid")
    ctx = ControlContext(Ts=scenario.Ts, axis=scenario.axis, friction=scenario.friction)
    want = pid_model(scenario.controller("pid"), ctx, [Notch(frequency_hz=300.0)])
    np.testing.assert_allclose(response(ctrl, w), response(want, w), rtol=1e-12)


def _closed_loop_poles(plant, filters):
    ctrl = pid_model(PID(), ControlContext(Ts=TS, axis=Axis()), filters)
    return control.poles(control.feedback(plant * ctrl, 1))


def test_the_loop_model_predicts_the_simulated_coupling_mode_instability():
    # PID at 40 Hz on a 300 Hz two-mass stage read at the load: the linear loop has an
    # unstable pair near 300 Hz, which a 300 Hz notch stabilises; the simulator agrees
    dyn = Dynamics(two_mass=TwoMass(frequency_hz=300.0, damping_ratio=0.02))
    plant = discrete_plant_model(Axis(), LuGre(), dyn, TS)
    notch = [Notch(frequency_hz=300.0, width=0.5)]
    poles = _closed_loop_poles(plant, [])
    worst = poles[np.argmax(np.abs(poles))]
    predicted_hz = abs(np.angle(worst)) / (2 * np.pi * TS)
    assert abs(worst) > 1.01 and 280.0 < predicted_hz < 320.0
    assert np.max(np.abs(_closed_loop_poles(plant, notch))) < 1.0

    def run(filters):
        res = simulate(PID(), duration=0.2, Ts=TS, dynamics=dyn, command_filters=filters)
        assert res.success
        return res["command"][1000:]

    u = run([])
    assert np.max(np.abs(u)) == Axis().u_max  # grows into the clip: a limit cycle
    spectrum = np.abs(np.fft.rfft(u - u.mean()))
    peak_hz = np.fft.rfftfreq(u.size, TS)[np.argmax(spectrum)]
    assert abs(peak_hz - predicted_hz) < 15.0  # 10 Hz bins, the cycle set by the clip
    assert np.max(np.abs(run(notch))) < 1.0


@pytest.mark.parametrize(
    "call, field",
    [
        (
            lambda: pid_model(
                PID(velocity=VelocityEstimator(method="levant")), ControlContext(Ts=TS)
            ),
            "velocity.method",
        ),
        (
            lambda: pid_model(
                PID(velocity=VelocityEstimator(method="ideal")), ControlContext(Ts=TS)
            ),
            "velocity.method",
        ),
        (lambda: pid_model(ASMC(), ControlContext(Ts=TS)), "controller"),
        (lambda: pid_model(PID(), ControlContext(Ts=-1.0)), "ctx.Ts"),
        (lambda: plant_model(Axis(), LuGre(), pade_order=-1), "pade_order"),
        (lambda: plant_model(Axis(), LuGre(), pade_order=2.0), "pade_order"),
        (lambda: plant_model(Axis(), LuGre(), regime="stuck"), "regime"),
        (lambda: plant_model(Axis(), Stribeck(), regime="presliding"), "regime"),
        (
            lambda: plant_model(
                Axis(), LuGre(), Dynamics(two_mass=TwoMass(motor_mass=0.5, stiffness=1e5))
            ),
            "axis.M",
        ),
        (lambda: discrete_plant_model(Axis(), LuGre(), None, 0.0), "Ts"),
        (lambda: discrete_plant_model(Axis(), LuGre(), None, TS, sensor=3), "sensor"),
        (lambda: filter_chain_model([Notch(frequency_hz=6000.0)], TS), "frequency_hz"),
        (lambda: pid_model(PID(), ControlContext(Ts=TS), command_filters=3), "command_filters"),
    ],
)
def test_bad_input_names_the_field(call, field):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        call()


def test_asymmetric_friction_linearises_by_regime():
    """Sliding (positive traverse) takes ``sigma2``; presliding through v = 0 the mean
    of ``sigma2`` and ``sigma2_neg`` (first harmonic of ``sigma2(v) v``); the offset
    ``F0`` and the Coulomb levels are biases, outside the small-signal model."""
    axis = Axis()
    asym = LuGre(sigma2=0.4, sigma2_neg=0.8, F0=0.3, Fc_neg=0.7, Fs_neg=1.1)
    f = np.logspace(0, 3, 7)

    def response(friction, regime):
        return control.frequency_response(
            plant_model(axis, friction, regime=regime), 2 * np.pi * f
        ).complex.ravel()

    np.testing.assert_array_equal(response(asym, "sliding"), response(LuGre(sigma2=0.4), "sliding"))
    np.testing.assert_allclose(
        response(asym, "presliding"), response(LuGre(sigma2=0.6), "presliding"), rtol=1e-14
    )
    # and the presliding damping really moved: not the positive side's alone
    assert not np.allclose(
        response(asym, "presliding"), response(LuGre(sigma2=0.4), "presliding"), rtol=1e-6
    )
