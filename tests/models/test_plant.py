"""The sampled plant of eqs. (1)-(6) against independent references.

- LuGre plant in open loop against ``scipy.integrate.solve_ivp`` (Radau,
  rtol 1e-10) on a right-hand side written here in plain Python from
  docs/theory.md sections 1-2 (no package kernel is called).
- Friction-free plant against the closed-form step response of
  ``M y'' + C y' + K y = F0``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from servogantry import Axis, CoulombViscous, Disturbance, Integrator, LuGre, simulate
from servogantry.models.plant import lugre_sine_slopes, plant_slopes

TS = 1e-4  # control period [s] (the default), also the force sample period

# docs/scenarios.md: X axis and canonical LuGre values, beta1 = sqrt(1e5)
M, C, K = 1.0, 0.4, 100.0
SIGMA0 = BETA0 = 1e5
BETA1 = math.sqrt(1e5)
FC, FS, VS = 1.0, 1.5, 1e-3
TWO_PI = 2.0 * math.pi

# The requirement: max position difference below 1e-3 of the trace's range.
REQUIRED_REL = 1e-3
# Regression guard: RK4 with >= 10 sub-steps per sample is ~1e-10 relative here
# (benchmarks/integrators.py: about 5e-10 against Radau), and Radau at rtol 1e-10 itself scatters
# ~1e-9 relative, so 1e-7 only trips on a real loss of accuracy.
GUARD_REL = 1e-7


def piecewise_linear(t_samples: np.ndarray, f_samples: np.ndarray):
    """F(t) linear between samples on the uniform grid ``t_k = k TS`` (what the engine sees)."""
    last = len(t_samples) - 2

    def force(t: float) -> float:
        k = min(max(int(t / TS), 0), last)
        w = (t - t_samples[k]) / TS
        return f_samples[k] + (f_samples[k + 1] - f_samples[k]) * w

    return force


def lugre_rhs(force, disturbance):
    """Eqs. (1), (4)-(6) with state [y, y', z]; ``force(t)``, ``disturbance(t)`` in N."""

    def rhs(t, x):
        y, v, z = x
        g = FC + (FS - FC) * math.exp(-((v / VS) ** 2))  # (6)
        zdot = v - SIGMA0 * abs(v) / g * z  # (4)
        friction = BETA0 * z + BETA1 * zdot  # (5)
        return [v, (force(t) - C * v - K * y - friction + disturbance(t)) / M, zdot]  # (1)

    return rhs


def reference_lugre(force, disturbance, t_eval, atol):
    """Radau at rtol 1e-10; ``atol`` per state [y, y', z], chosen per case below
    rtol x each state's magnitude, so that rtol binds except near zero crossings."""
    sol = solve_ivp(
        lugre_rhs(force, disturbance),
        (0.0, t_eval[-1]),
        [0.0, 0.0, 0.0],
        method="Radau",
        rtol=1e-10,
        atol=atol,
        t_eval=t_eval,
    )
    assert sol.success, sol.message
    return sol.y


def canonical_lugre() -> LuGre:
    return LuGre(sigma0=SIGMA0, beta0=BETA0, beta1=BETA1, Fc=FC, Fs=FS, vs=VS)


def check_against_reference(result, ref_position, label):
    position = result["position"]
    span = np.ptp(ref_position)
    err = float(np.max(np.abs(position - ref_position)))
    rel = err / span
    report = f"{label}: max |dx| = {err:.3e} m over a range of {span:.3e} m, relative {rel:.3e}"
    print(report)
    assert rel < REQUIRED_REL, report
    assert rel < GUARD_REL, report
    return rel


# the anchor's scheme (the default) and Dormand-Prince 5 with located reversals,
# one step per period (about 1/6 of the right-hand-side evaluations)
SCHEMES = pytest.mark.parametrize(
    "integrator", [Integrator(), Integrator(method="dp5", substeps=1)], ids=["rk4x10", "dp5x1"]
)


@SCHEMES
def test_lugre_open_loop_sine_force_matches_radau(integrator):
    """(a) F(t) = 2 sin(2 pi 0.5 t) N, no disturbance, 2 s (one force period).

    The engine sees F only through its samples at t_k = k Ts and holds it
    linear between them, so the consistent reference is that same
    piecewise-linear F. The exact sine differs from its chords by an average
    bias of about Ts^2 (pi)^2 / 12 = 8e-9 relative, which would show up here
    as a ~1e-8 relative difference that is sampling, not integration, error.
    """
    duration = 2.0
    n = round(duration / TS)
    t_samples = np.arange(n + 1) * TS
    f_samples = 2.0 * np.sin(TWO_PI * 0.5 * t_samples)
    result = simulate(
        open_loop_force=(t_samples, f_samples),
        duration=duration,
        axis=Axis(),
        friction=canonical_lugre(),
        disturbance=Disturbance.none(),
        integrator=integrator,
    )
    assert result.success
    np.testing.assert_array_equal(result.time, t_samples[:-1])  # same grid by construction
    # y ~ 2e-2 m, y' ~ 3e-2 m/s, z ~ 1.5e-5 m
    atol = [1e-14, 1e-12, 1e-16]
    ref = reference_lugre(piecewise_linear(t_samples, f_samples), lambda t: 0.0, result.time, atol)
    # the force peaks at 2 N > Fs: the stage breaks away and slides (range ~ 3.5 cm)
    assert np.ptp(ref[0]) > 1e-2
    check_against_reference(result, ref[0], "sine force")


@SCHEMES
def test_lugre_open_loop_default_disturbance_matches_radau(integrator):
    """(b) zero force, default d(t) = 0.2 sin(2 pi t) + 0.1 sin(2 pi 5 t) N, 2 s.

    |d| <= 0.3 N < Fc: the stage stays in presliding (range ~ 6 µm) with
    many velocity reversals, the regime of the kink of eq. (4) at v = 0.
    """
    duration = 2.0
    result = simulate(
        open_loop_force=(np.array([0.0, duration]), np.zeros(2)),
        duration=duration,
        axis=Axis(),
        friction=canonical_lugre(),
        disturbance=Disturbance(),
        integrator=integrator,
    )
    assert result.success
    if integrator.method == "dp5":  # 7 evaluations per period, 13 more at a reversal
        assert result.stats["rhs_evaluations"] < 0.25 * 40 * result.time.size

    def disturbance(t):
        return 0.2 * math.sin(TWO_PI * 1.0 * t) + 0.1 * math.sin(TWO_PI * 5.0 * t)

    # y ~ 3e-6 m, y' ~ 1e-4 m/s, z ~ 3e-6 m
    ref = reference_lugre(lambda t: 0.0, disturbance, result.time, [1e-17, 1e-16, 1e-17])
    assert np.ptp(ref[0]) < 1e-5  # presliding: well below a sliding excursion
    check_against_reference(result, ref[0], "default disturbance")
    # the logged disturbance is d(t_k) exactly as specified (atol: float rounding of sin)
    np.testing.assert_allclose(
        result["disturbance"], [disturbance(t) for t in result.time], rtol=0, atol=1e-15
    )


def test_specialised_lugre_right_hand_side_equals_the_general_one_exactly():
    rng = np.random.default_rng(4)
    fp = canonical_lugre().to_array()
    dp = Disturbance(sine_phases=(0.3, -1.0)).to_array()
    ap = Axis().to_array()
    for _ in range(200):
        t, x1, x2, z, force = rng.normal(size=5) * [1.0, 1e-2, 1e-2, 1e-5, 3.0]
        assert lugre_sine_slopes(t, x1, x2, z, force, ap, fp, dp) == plant_slopes(
            t, x1, x2, z, force, ap, fp, dp
        )


def step_response(t, F0):
    """Closed-form ``y(t)`` of ``M y'' + C y' + K y = F0``, y(0) = y'(0) = 0 (underdamped)."""
    wn = math.sqrt(K / M)
    zeta = C / (2.0 * math.sqrt(K * M))
    wd = wn * math.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * wn * t)
    return F0 / K * (1.0 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))


def test_step_response_formula_matches_scipy_signal():
    # guards the closed form itself; atol: lsim's matrix-exponential rounding on 2e-2 m
    t = np.linspace(0.0, 2.0, 2001)
    _, y = signal.step(signal.lti([1.0], [M, C, K]), T=t)
    np.testing.assert_allclose(step_response(t, 1.0), y, rtol=0, atol=1e-12)


@pytest.mark.parametrize("F0", [1.0, -3.0])
def test_linear_plant_matches_lti_step_response(F0):
    """A 1e-12 N Coulomb level is friction-free to within ~1e-13 m.

    Static models carry no state z, so this is the pure LTI plant of eq. (1)
    under a force step held from t = 0 (the force table is constant).
    """
    duration = 2.0
    result = simulate(
        open_loop_force=(np.array([0.0, duration]), np.array([F0, F0])),
        duration=duration,
        axis=Axis(),
        friction=CoulombViscous(Fc=1e-12),
        disturbance=Disturbance.none(),
    )
    assert result.success
    expected = step_response(result.time, F0)
    span = np.ptp(expected)
    # atol: RK4 at h = 1e-5 s on a 10 rad/s mode errs ~(wn h)^4 ~ 1e-16 per step, and
    # Fc = 1e-12 N sheds 4 Fc / K = 4e-14 m of amplitude per cycle (~1e-13 m in 2 s)
    err = np.max(np.abs(result["position"] - expected))
    print(f"friction-free step F0={F0}: max |dx| = {err:.3e} m, relative {err / span:.3e}")
    np.testing.assert_allclose(result["position"], expected, rtol=0, atol=1e-10 * span)
    assert np.all(result["z"] == 0.0)  # static model: z is never integrated
