"""Friction models against closed forms, an independent ODE reference and the LuGre
reference behaviours of docs/scenarios.md.

Canonical LuGre parameters: C. Canudas de Wit, H. Olsson, K. J. Astrom and
P. Lischinsky, "A new model for control of systems with friction", IEEE Trans.
Automatic Control 40(3), 419-425, 1995: m = 1 kg, sigma0 = beta0 = 1e5 N/m,
beta1 = sqrt(1e5) N s/m, sigma2 = 0.4 N s/m, Fc = 1 N, Fs = 1.5 N, vs = 1e-3 m/s.

Every reference quantity (Stribeck curve, steady state, the z ODE of eq. (4))
is written out again here in numpy; nothing below calls the package's kernels
except through the public API under test.
"""

from __future__ import annotations

import itertools
import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from servogantry.models import (
    Axis,
    CoulombViscous,
    Dahl,
    Disturbance,
    LuGre,
    Sensor,
    Stribeck,
    force_response,
)
from servogantry.simulation import Integrator, Status, simulate

# canonical values (Canudas de Wit et al. 1995)
M = 1.0  # [kg]
SIGMA0 = 1e5  # [N/m]
BETA0 = 1e5  # [N/m]
BETA1 = math.sqrt(1e5)  # [N s/m]
SIGMA2 = 0.4  # [N s/m]
FC = 1.0  # [N]
FS = 1.5  # [N]
VS = 1e-3  # [m/s]

CANONICAL = {
    "sigma0": SIGMA0,
    "beta0": BETA0,
    "beta1": BETA1,
    "sigma2": SIGMA2,
    "Fc": FC,
    "Fs": FS,
    "vs": VS,
}

HYPOTHESIS_EXAMPLES = int(os.environ.get("SERVOGANTRY_HYPOTHESIS_EXAMPLES", "50"))


@pytest.fixture(scope="module")
def lugre() -> LuGre:
    return LuGre(**CANONICAL)


def free_mass(K: float = 0.0) -> Axis:
    """Unit mass, no viscous term, actuator gain 1 (force in N = command in V)."""
    return Axis(M=M, C=0.0, K=K, K_F=1.0, K_u=1.0)


def open_loop(friction, force_t, force_F, *, duration, Ts, K=0.0, integrator=None):
    """Open-loop run of the free mass with the prescribed force and nothing else."""
    return simulate(
        duration=duration,
        Ts=Ts,
        axis=free_mass(K),
        friction=friction,
        sensor=Sensor(resolution=0.0),
        disturbance=Disturbance.none(),
        integrator=integrator,
        open_loop_force=(np.asarray(force_t, float), np.asarray(force_F, float)),
        position_limit=100.0,
    )


# ---------------------------------------------------------------- references


def g_ref(v, Fc=FC, Fs=FS, vs=VS):
    """Stribeck curve, eq. (6), written independently of the package."""
    v = np.asarray(v, dtype=float)
    return Fc + (Fs - Fc) * np.exp(-np.square(v / vs))


def z_rate_ref(v, z):
    """Eq. (4): z' = v - sigma0 |v| / g(v) z (canonical parameters)."""
    return v - SIGMA0 * np.abs(v) / g_ref(v) * z


def lugre_force_ref(v, z):
    """Eq. (5) plus viscous term: F = beta0 z + beta1 z' + sigma2 v."""
    return BETA0 * z + BETA1 * z_rate_ref(v, z) + SIGMA2 * v


def _g_scalar(v):
    """Eq. (6) for one float (math, not numpy: the Radau right-hand side is called ~1e5 times)."""
    return FC + (FS - FC) * math.exp(-((v / VS) ** 2))


def z_reference_radau(t, v, z0):
    """z at the samples t for v linear between samples: Radau, rtol 1e-10.

    Integrated sample interval by sample interval, each split at the zero of
    v if it changes sign, so that the solver never steps across a kink of the
    right-hand side (a kink in v(t) at every sample and |v| at v = 0); the
    split only saves work (a single solve over a whole 2 s history agreed to 5e-14 m).
    """
    z = np.empty_like(t)
    z[0] = z0
    zc = z0
    for i in range(t.size - 1):
        ta, tb, va, vb = t[i], t[i + 1], v[i], v[i + 1]
        slope = (vb - va) / (tb - ta)
        knots = [ta]
        if va * vb < 0.0:
            knots.append(ta - va / slope)
        knots.append(tb)

        def rhs(s, y, ta=ta, va=va, slope=slope):
            vel = va + slope * (s - ta)
            return [vel - SIGMA0 * abs(vel) / _g_scalar(vel) * y[0]]

        def jac(s, y, ta=ta, va=va, slope=slope):
            vel = va + slope * (s - ta)
            return [[-SIGMA0 * abs(vel) / _g_scalar(vel)]]

        for a, b in itertools.pairwise(knots):
            sol = solve_ivp(rhs, (a, b), [zc], method="Radau", rtol=1e-10, atol=1e-20, jac=jac)
            assert sol.success, sol.message
            zc = sol.y[0, -1]
        z[i + 1] = zc
    return z


# ------------------------------------------------------- 1. steady state

VELOCITIES = np.array(
    [-0.5, -1e-2, -2e-3, -1e-3, -3e-4, -1e-5, 0.0, 1e-5, 3e-4, 1e-3, 2e-3, 1e-2, 0.5]
)


@pytest.mark.parametrize(
    ("model", "Fc", "Fs", "vs", "sigma2", "scale"),
    [
        pytest.param(LuGre(**CANONICAL), FC, FS, VS, SIGMA2, 1.0, id="lugre"),
        # split stiffness: F_ss = beta0/sigma0 g(v) sign(v) + sigma2 v (docs/theory.md section 2)
        pytest.param(LuGre(**{**CANONICAL, "beta0": 2e5}), FC, FS, VS, SIGMA2, 2.0, id="lugre-b0"),
        pytest.param(Stribeck(Fc=FC, Fs=FS, vs=VS, sigma2=SIGMA2), FC, FS, VS, SIGMA2, 1.0),
        # Dahl and Coulomb + viscous: g(v) = Fc, so F_ss = Fc sign(v) + sigma2 v
        pytest.param(Dahl(sigma0=SIGMA0, Fc=FC, sigma2=SIGMA2), FC, FC, VS, SIGMA2, 1.0),
        pytest.param(CoulombViscous(Fc=FC, sigma2=SIGMA2), FC, FC, VS, SIGMA2, 1.0),
    ],
)
def test_steady_state_force_matches_closed_form(model, Fc, Fs, vs, sigma2, scale):
    expected = scale * g_ref(VELOCITIES, Fc, Fs, vs) * np.sign(VELOCITIES) + sigma2 * VELOCITIES
    # same closed form evaluated by other code: only round-off may differ
    assert_allclose(model.steady_state_force(VELOCITIES), expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize(
    "model",
    [
        LuGre(**CANONICAL),
        LuGre(**{**CANONICAL, "beta0": 2e5}),
        Dahl(sigma0=SIGMA0, Fc=FC, sigma2=SIGMA2),
    ],
    ids=["lugre", "lugre-b0", "dahl"],
)
@pytest.mark.parametrize("v", [-0.1, -1e-3, 1e-4, 1e-3, 1e-2, 0.1])
def test_constant_velocity_force_response_converges_to_steady_state(model, v):
    # eq. (4) at constant v is linear in z with rate a = sigma0 |v| / g(v): run 40 time
    # constants from z = 0 (transient e^-40 ~ 4e-18 of the steady state)
    g_v = float(model.g(v))
    T = 40.0 * g_v / (model.sigma0 * abs(v))
    t = np.linspace(0.0, T, 201)
    F, z = force_response(model, t, np.full_like(t, v), return_state=True)
    # RK4 keeps the fixed point z = v/a of an affine ODE exactly: round-off is all that is left
    assert_allclose(F[-1], model.steady_state_force(v), rtol=1e-10)
    assert_allclose(z[-1], model.steady_state_z(v), rtol=1e-10)
    # and the transient approaches it monotonically (first-order linear ODE, z0 = 0);
    # 1e-12 |z_ss| allows round-off jitter once at the fixed point
    assert np.all(np.diff(np.abs(z)) >= -1e-12 * np.abs(model.steady_state_z(v)))


@pytest.mark.parametrize(
    "model",
    [Stribeck(Fc=FC, Fs=FS, vs=VS, sigma2=SIGMA2), CoulombViscous(Fc=FC, sigma2=SIGMA2)],
    ids=["stribeck", "coulomb_viscous"],
)
def test_static_models_force_response_is_the_static_map(model):
    t = np.linspace(0.0, 1.0, 101)
    v = 3e-3 * np.sin(2 * np.pi * 1.5 * t)
    # a memoryless map: F(t) is the closed form at v(t), up to round-off
    assert_allclose(
        force_response(model, t, v), model.steady_state_force(v), rtol=1e-13, atol=1e-15
    )


# ------------------------------------------- 2. force_response vs solve_ivp


def test_force_response_matches_radau_reference(lugre):
    # 1.5 periods of 2 mm/s at 1 Hz, phase so that zero crossings fall inside intervals,
    # sampled at 100 Hz: force_response must resolve the linear v between samples itself
    t = np.linspace(0.0, 1.5, 151)
    v = 2e-3 * np.sin(2 * np.pi * 1.0 * t + 0.3)
    z0 = -0.5 * FS / SIGMA0
    F, z = force_response(lugre, t, v, z0=z0, return_state=True)

    z_ref = z_reference_radau(t, v, z0)
    F_ref = lugre_force_ref(v, z_ref)

    # Radau at rtol 1e-10 on |z| <= 1.5e-5 m is good to ~1e-15 m; RK4 with rate*h <= 0.05
    # (default max_rate_step) measured 1.4e-13 m. 1e-11 m = 1e-6 Fs/sigma0 leaves a wide margin
    assert_allclose(z, z_ref, rtol=0, atol=1e-11)
    # F = beta0 z + beta1 z' scales dz by ~1e5 N/m: 1e-6 Fs = 1.5e-6 N bounds it (measured 1.3e-8)
    assert_allclose(F, F_ref, rtol=0, atol=1e-6 * FS)
    # the comparison is not vacuous: the force really swings between the Stribeck levels
    assert F.max() > FC and F.min() < -FC


# ------------------------------------------------------------ 3. presliding


def test_presliding_constant_force_below_coulomb(lugre):
    F_applied = 0.5  # [N], well below Fc = 1 N
    res = open_loop(lugre, [0.0, 1.0], [F_applied, F_applied], duration=1.0, Ts=1e-4)
    assert res.status == Status.OK
    x, v, z, t = res["position"], res["velocity"], res["z"], res.time
    elastic = F_applied / SIGMA0  # 5 µm

    # no gross sliding: the whole 1 s stays within 10 µm (2 F/sigma0)
    assert np.max(np.abs(x)) < 1e-5
    # displacement after settling is of order F/sigma0: within a factor 2 (measured 1.47:
    # while moving z' = v (1 - sigma0 z / g) < v, so x exceeds z = F/beta0 a little)
    ratio = x[-1] / elastic
    assert 0.5 < ratio < 2.0, ratio
    # at rest the bristles carry the whole force, F = beta0 z (round-off only)
    assert_allclose(z[-1], F_applied / BETA0, rtol=1e-9)
    # settled and no creep over the last half second (damping ratio ~0.5 at 316 rad/s,
    # settles in ~30 ms); 1e-12 m is 2e-7 of the elastic displacement
    late = t >= 0.5
    assert np.ptp(x[late]) < 1e-12
    assert np.max(np.abs(v[late])) < 1e-9


# ------------------------------------------------ 4. frictional lag / hysteresis


def _branch_forces(model, A, f, v_query):
    """Force on the rising and the falling branch at velocities v_query.

    v = A sin(2 pi f t) over three periods; the third (steady) period is read at
    the exact instants where v equals each query value on either branch.
    """
    phase = np.arcsin(np.asarray(v_query) / A) / (2 * np.pi)
    t_rise = (2.0 + phase) / f
    t_fall = (2.5 - phase) / f
    t = np.unique(np.concatenate([np.linspace(0.0, 3.0 / f, 30001), t_rise, t_fall]))
    v = A * np.sin(2 * np.pi * f * t)
    F = force_response(model, t, v)
    rise = F[np.searchsorted(t, t_rise)]
    fall = F[np.searchsorted(t, t_fall)]
    last = t >= 2.0 / f
    vl, Fl = v[last], F[last]
    area = 0.5 * np.sum(vl[:-1] * Fl[1:] - vl[1:] * Fl[:-1])  # shoelace, counter-clockwise > 0
    return rise, fall, area


def test_hysteresis_loop_through_zero_velocity(lugre):
    A = 2e-3  # [m/s], 2 vs
    v_query = np.array([-5e-4, 0.0, 5e-4])
    rise, fall, area = _branch_forces(lugre, A, 1.0, v_query)
    # at v = 0 the rising branch still carries the negative stiction, the falling the positive
    # (measured -1.373 / +1.373 N): both beyond Fc, far from the steady-state value 0
    assert rise[1] < -FC and fall[1] > FC
    # at |v| <= vs/2 the falling branch lies > 0.5 N above the rising one (measured 1.11 N)
    assert np.all(fall - rise > 0.5)
    # odd symmetry of the loop (v -> -v, F -> -F); 1e-9 N: round-off of 3e4 RK4 intervals
    assert_allclose(fall[::-1], -rise, atol=1e-9)
    # enclosed area (N m/s) clearly positive, counter-clockwise: measured 2.45e-3
    assert area > 1e-3


def test_frictional_lag_in_stribeck_region_grows_with_frequency(lugre):
    """v = vs (1 + 0.5 sin(2 pi f t)) never reverses: force is higher while velocity
    increases than while it decreases (frictional lag), the more so the faster."""
    gaps = []
    for f in (0.1, 1.0, 10.0):
        t = np.linspace(0.0, 3.0 / f, 30001)
        v = VS * (1.0 + 0.5 * np.sin(2 * np.pi * f * t))
        F = force_response(lugre, t, v, z0=float(lugre.steady_state_z(VS)))
        # in the third period, v = vs at t = 2/f (rising) and t = 2.5/f (falling)
        i_rise = np.searchsorted(t, 2.0 / f)
        i_fall = np.searchsorted(t, 2.5 / f)
        gaps.append(F[i_rise] - F[i_fall])
    # measured 0.0020, 0.020, 0.113 N: positive and increasing about x10 per decade
    assert gaps[0] > 0.0
    assert gaps[0] < gaps[1] < gaps[2]
    assert gaps[2] > 0.05
    # quasi-static at 0.1 Hz: on the Stribeck curve within 5 mN (measured gap 2 mN)
    assert gaps[0] < 5e-3


# --------------------------------------------------- 5. varying break-away force

RATES = (1.0, 5.0, 25.0)  # [N/s]


def _ramp(model, r, F_end):
    T = F_end / r
    return open_loop(model, [0.0, T], [0.0, F_end], duration=T, Ts=min(1e-4, T / 20000))


def test_breakaway_peak_friction_decreases_with_force_rate(lugre):
    """Break-away force := the largest friction force F_f the contact delivers before
    gross sliding (its maximum over the ramp). This is the LuGre break-away force that
    *falls* as the applied force rises faster, the rate dependence reported since
    Canudas de Wit et al. 1995: at a fast ramp the velocity passes vs (and g drops
    towards Fc) while the bristles are still deflecting."""
    peaks = []
    for r in RATES:
        res = _ramp(lugre, r, F_end=2.0)
        assert res.status == Status.OK
        peaks.append(res["friction_force"].max())
    # measured 1.432, 1.313, 1.056 N
    assert peaks[0] > peaks[1] > peaks[2]
    assert peaks[0] - peaks[2] > 0.2
    # each peak lies between the Coulomb and the stiction level (beta0 z <= Fs by the z bound)
    assert all(FC <= p <= FS for p in peaks)


def test_applied_force_at_gross_sliding_increases_with_force_rate(lugre):
    """Applied force at the instant the displacement first reaches 1 mm (gross sliding:
    70x the largest presliding deflection Fs/sigma0) rises with the rate: the mass
    needs time to accelerate, during which the force keeps climbing."""
    threshold = 1e-3  # [m]
    forces = []
    for r in RATES:
        res = _ramp(lugre, r, F_end=3.0)
        assert res.status == Status.OK
        x = res["position"]
        assert x.max() >= threshold
        forces.append(r * res.time[np.argmax(x >= threshold)])
    # measured 1.523, 1.695, 2.537 N: strictly increasing, all beyond Fs
    assert forces[0] < forces[1] < forces[2]
    assert forces[0] > FS


# ------------------------------------------------------------- 6. stick-slip


def _runs(mask):
    """(start, stop) index pairs of the runs of True in mask (stop exclusive)."""
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def test_stick_slip_spring_driven_mass(lugre):
    # spring k = 2 N/m whose far end moves at 0.1 m/s: applied force k * 0.1 t, the
    # plant's K term supplies -k y
    k, v_drive, T = 2.0, 0.1, 30.0
    res = open_loop(
        lugre,
        [0.0, T],
        [0.0, k * v_drive * T],
        duration=T,
        Ts=1e-3,
        K=k,
        integrator=Integrator(substeps=10),
    )
    assert res.status == Status.OK
    t, v = res.time, res["velocity"]

    # stick: |v| < vs for at least 1 s (the re-stick overshoot is < 0.35 mm/s)
    sticks = [(a, b) for a, b in _runs(np.abs(v) < VS) if t[b - 1] - t[a] >= 1.0]
    slip_onsets = np.array([t[b] for a, b in sticks if b < t.size])
    # at least three complete cycles in 30 s (measured: onsets 7.44, 13.80, 20.16, 26.53 s)
    assert slip_onsets.size >= 4
    # every slip between two sticks is a real slide, faster than the drive (measured 0.37 m/s)
    for (_, b), (a2, _) in itertools.pairwise(sticks):
        assert v[b:a2].max() > v_drive
    periods = np.diff(slip_onsets)
    # steady limit cycle after the first one; a few percent allowed (measured spread < 1e-3 s)
    assert_allclose(periods, periods[0], rtol=0.02)
    # first slip starts when the spring force reaches about Fs (k v_drive t = 1.49 N at 7.44 s)
    assert_allclose(k * v_drive * slip_onsets[0], FS, rtol=0.05)


# ---------------------------------------------------------- 7. |z| bound (property)

BOUND = FS / SIGMA0


@st.composite
def velocity_histories(draw):
    n = draw(st.integers(min_value=2, max_value=60))
    dts = draw(st.lists(st.floats(1e-5, 1e-2), min_size=n - 1, max_size=n - 1))
    vs = draw(st.lists(st.floats(-0.5, 0.5), min_size=n, max_size=n))
    z0 = draw(st.floats(-BOUND, BOUND))
    t = np.r_[0.0, np.cumsum(dts)]
    return t, np.array(vs), z0


@settings(max_examples=HYPOTHESIS_EXAMPLES, deadline=None)
@given(velocity_histories())
def test_bristle_deflection_stays_within_stiction_bound(lugre, history):
    t, v, z0 = history
    _, z = force_response(lugre, t, v, z0=z0, return_state=True)
    # |z(0)| <= Fs/sigma0 implies |z(t)| <= Fs/sigma0 (docs/theory.md section 2); 1e-9 relative
    # allows round-off only
    assert np.all(np.isfinite(z))
    assert np.max(np.abs(z)) <= BOUND * (1.0 + 1e-9)
