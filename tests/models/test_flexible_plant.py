"""The extended plant (two-mass stage, further modes, actuator lag and delay)
against ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-10) on open-loop force
inputs, with the right-hand side written here in plain Python from
docs/dynamics.md (no package kernel is called); and the rigid plant through
the extended loop, bit for bit the rigid loop's.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from servogantry import Axis, Disturbance, Integrator, LuGre, simulate
from servogantry.controllers import PID
from servogantry.models.dynamics import Actuator, Dynamics, Mode, TwoMass

TS = 1e-4
M1, M2 = 0.8, 0.2
C, K = 0.4, 100.0
SIGMA0 = BETA0 = 1e5
BETA1 = math.sqrt(1e5)
FC, FS, VS = 1.0, 1.5, 1e-3
TWO_PI = 2.0 * math.pi
# relative to the trace's range: Radau at rtol 1e-10 scatters ~1e-9; the schemes are
# ~1e-10 (RK4 x10) and better (DP5) on the rigid plant; 1e-6 trips on a real error.
REQUIRED_REL = 1e-6
DURATION = 0.15  # s: the stage breaks away at 0.07 s and slides; short enough for Radau


def forcing(t):
    """A slow sine that makes the stage slide, plus a tone near the coupling mode [N]."""
    return 2.0 * np.sin(TWO_PI * 2.0 * t) + 0.3 * np.sin(TWO_PI * 280.0 * t)


def piecewise_linear(t_samples, f_samples):
    last = len(t_samples) - 2

    def force(t):
        if t < 0.0:
            return 0.0
        k = min(int(t / TS), last)
        w = (t - t_samples[k]) / TS
        return f_samples[k] + (f_samples[k + 1] - f_samples[k]) * w

    return force


def reference(dyn: Dynamics, force, t_eval):
    """Radau on the extended plant written out: motor, bristle, load, lag, modes."""
    tm = dyn.two_mass
    lag = dyn.actuator.bandwidth_hz
    delay = dyn.actuator.delay
    modes = [(TWO_PI * m.frequency_hz, m.damping_ratio, m.modal_mass) for m in dyn.modes]
    m1 = tm.motor_mass if tm else M1 + M2

    def rhs(t, s):
        x1, v1, z, xl, vl, fa = s[:6]
        f_cmd = force(t - delay)
        f = fa if lag else f_cmd
        g = FC + (FS - FC) * math.exp(-((v1 / VS) ** 2))
        zdot = v1 - SIGMA0 * abs(v1) / g * z
        ff = BETA0 * z + BETA1 * zdot
        fc = tm.stiffness * (x1 - xl) + tm.damping * (v1 - vl) if tm else 0.0
        out = [v1, (f - C * v1 - K * x1 - ff - fc) / m1, zdot]
        out += [vl, fc / tm.load_mass] if tm else [0.0, 0.0]
        out.append((f_cmd - fa) * TWO_PI * lag if lag else 0.0)
        for i, (w, zeta, mm) in enumerate(modes):
            q, qd = s[6 + 2 * i], s[7 + 2 * i]
            out += [qd, f / mm - 2 * zeta * w * qd - w * w * q]
        return out

    # atol per state, rtol x its magnitude (rtol binds except near zero crossings):
    # positions ~ 1e-3 m, velocities ~ 1e-2 m/s, z ~ 1e-5 m, force ~ 1 N
    atol = [1e-14, 1e-12, 1e-16, 1e-14, 1e-12, 1e-11] + [1e-15, 1e-12] * len(modes)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.zeros(len(atol)), method="Radau", rtol=1e-10,
                    atol=atol, t_eval=t_eval)  # fmt: skip
    assert sol.success, sol.message
    load = tm is not None and tm.encoder == "load"
    y = sol.y[3] if load else sol.y[0]
    for i in range(len(modes)):
        y = y + sol.y[6 + 2 * i]
    return y


CASES = {
    "two-mass, load encoder": Dynamics(
        two_mass=TwoMass(motor_mass=M1, load_mass=M2, frequency_hz=300.0, damping_ratio=0.02)
    ),
    "two-mass, motor encoder, mode, lag": Dynamics(
        two_mass=TwoMass(
            motor_mass=M1, load_mass=M2, frequency_hz=300.0, damping_ratio=0.02, encoder="motor"
        ),
        modes=(Mode(frequency_hz=900.0, damping_ratio=0.03, modal_mass=4.0),),
        actuator=Actuator(bandwidth_hz=1500.0),
    ),
    "rigid, fractional delay, lag": Dynamics(actuator=Actuator(bandwidth_hz=800.0, delay=2.5e-4)),
}


@functools.cache
def _reference(case: str) -> np.ndarray:
    """The Radau reference of ``case`` at the sample instants (shared by both schemes)."""
    n = round(DURATION / TS)
    t_samples = np.arange(n + 1) * TS
    return reference(CASES[case], piecewise_linear(t_samples, forcing(t_samples)), t_samples[:-1])


@pytest.mark.parametrize("method", ["dp5", "rk4"])
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.slow
def test_extended_plant_matches_radau(case, method):
    dyn = CASES[case]
    duration = DURATION
    n = round(duration / TS)
    t_samples = np.arange(n + 1) * TS
    f_samples = forcing(t_samples)
    result = simulate(
        open_loop_force=(t_samples, f_samples), duration=duration, axis=Axis(M=M1 + M2),
        friction=LuGre(sigma0=SIGMA0, beta0=BETA0, beta1=BETA1, Fc=FC, Fs=FS, vs=VS),
        disturbance=Disturbance.none(), integrator=Integrator(method=method), dynamics=dyn,
    )  # fmt: skip
    assert result.success, result.message
    ref = _reference(case)
    span = np.ptp(ref)
    assert span > 1e-3  # the stage breaks away and slides (range ~ 2 mm)
    rel = float(np.max(np.abs(result["position"] - ref))) / span
    print(f"{case} {method}: relative {rel:.3e}")
    assert rel < REQUIRED_REL


@pytest.mark.parametrize("method", ["dp5", "rk4"])
def test_the_rigid_plant_through_the_extended_loop_is_the_rigid_loop_bit_for_bit(method):
    """A zero excitation takes the extended loop; on the rigid plant it must give
    the rigid loop's numbers exactly (same stages, same order of operations)."""
    kwargs = {"duration": 0.3, "integrator": Integrator(method=method)}
    plain = simulate(PID(), **kwargs)
    extended = simulate(PID(), excitation=np.zeros(3000), **kwargs)
    assert "dynamics" in extended.params and "dynamics" not in plain.params
    np.testing.assert_array_equal(plain.signals, extended.signals)


def test_no_dynamics_is_the_old_run():
    """``Dynamics()`` and no filters: the rigid loop itself (no extended record)."""
    a = simulate(PID(), duration=0.1, dynamics=Dynamics(), command_filters=())
    assert "dynamics" not in a.params


def test_axis_mass_must_be_the_two_masses():
    with pytest.raises(ValueError, match=r"axis.M = 1.2 kg .* motor_mass \+ load_mass = 1 kg"):
        simulate(PID(), duration=0.1, axis=Axis(M=1.2),
                 dynamics={"two_mass": {"frequency_hz": 300.0}})  # fmt: skip


@pytest.mark.parametrize(
    ("two_mass", "match"),
    [
        ({"stiffness": -1.0}, "stiffness = -1"),
        ({"frequency_hz": 300.0, "damping_ratio": 1.0}, r"damping_ratio = 1.0: must be in \["),
        ({"frequency_hz": -5.0}, "frequency_hz = -5.0"),
        ({"stiffness": 1e5, "frequency_hz": 300.0}, "either stiffness and damping"),
    ],
)
def test_bad_two_mass_is_refused_naming_the_field(two_mass, match):
    with pytest.raises(ValueError, match=match):
        simulate(PID(), duration=0.1, dynamics={"two_mass": two_mass})


def test_bad_mode_and_actuator_are_refused():
    with pytest.raises(ValueError, match="damping_ratio"):
        Dynamics(modes=[{"frequency_hz": 500.0, "damping_ratio": 1.5, "modal_mass": 1.0}])
    with pytest.raises(ValueError, match="delay"):
        Dynamics(actuator={"delay": -1e-4})


def test_bad_filters_and_excitation_are_refused_naming_them():
    with pytest.raises(ValueError, match="command_filters must be a list"):
        simulate(PID(), duration=0.1, command_filters="notch")
    with pytest.raises(ValueError, match=r"(?s)command_filters\[0\].*frequency_hz"):
        simulate(PID(), duration=0.1, command_filters=[{"kind": "notch"}])
    with pytest.raises(ValueError, match="excitation must be real"):
        simulate(PID(), duration=0.1, excitation=np.zeros(1000) * 1j)
    with pytest.raises(ValueError, match="one value per sample"):
        simulate(PID(), duration=0.1, excitation=np.zeros(10))
    with pytest.raises(ValueError, match="open_loop_force prescribes the force"):
        simulate(open_loop_force=([0.0, 1.0], [0.0, 0.0]), duration=0.1,
                 command_filters=[{"kind": "low-pass", "frequency_hz": 100.0}])  # fmt: skip
    with pytest.raises(ValueError, match=r"actuator\.bandwidth_hz"):
        simulate(PID(), duration=0.1, dynamics={"actuator": {"bandwidth_hz": 1e8}})
