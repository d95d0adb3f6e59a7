"""Direction-dependent friction levels and the constant offset (``F0``, ``Fc_neg``,
``Fs_neg``, ``sigma2_neg``) against closed forms and an independent ODE reference.

Every reference (the Stribeck curve of each direction, the steady state, the
plant of eqs. (1), (4)-(6)) is written out again here in plain Python and numpy;
the package is only called through its public API.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp

from servogantry import Axis, Disturbance, Integrator, simulate
from servogantry.models import CoulombViscous, Dahl, LuGre, ParameterError, Stribeck
from servogantry.models import friction as friction_module
from servogantry.models.friction import PACKED_SIZE, force_response
from servogantry.simulation.scenario import Scenario, apply_parameter_file, load_scenario

TS = 1e-4  # control period [s], also the force sample period

# an asymmetric LuGre with an offset: weaker and stickier downwards, more viscous, and a
# constant pull of 0.15 N (e.g. a cable) in the friction force's direction
ASYM = {
    "sigma0": 1e5, "beta0": 1e5, "beta1": math.sqrt(1e5), "Fc": 1.0, "Fs": 1.5, "vs": 1e-3,
    "sigma2": 0.4, "F0": 0.15, "Fc_neg": 0.7, "Fs_neg": 1.1, "sigma2_neg": 0.8,
}  # fmt: skip


def levels(v, Fc, Fs, vs, sigma2, Fc_neg, Fs_neg, sigma2_neg):
    """``(g(v), sigma2(v))``: eq. (6) and the viscous coefficient of the direction of v."""
    v = np.asarray(v, dtype=float)
    fc = np.where(v < 0, Fc_neg, Fc)
    fs = np.where(v < 0, Fs_neg, Fs)
    return fc + (fs - fc) * np.exp(-np.square(v / vs)), np.where(v < 0, sigma2_neg, sigma2)


def steady_force_ref(v, p, scale=1.0):
    """``sign(v) g(v) beta0/sigma0 + sigma2(v) v + F0``, docs/theory.md section 2."""
    g, s2 = levels(v, p["Fc"], p["Fs"], p["vs"], p["sigma2"], p["Fc_neg"], p["Fs_neg"],
                   p["sigma2_neg"])  # fmt: skip
    return scale * np.sign(v) * g + s2 * v + p["F0"]


VELOCITIES = np.array([-0.5, -1e-2, -2e-3, -1e-3, -3e-4, -1e-5, 0.0, 1e-5, 3e-4, 1e-3, 1e-2, 0.5])


# ----------------------------------------------------------------- packing


def test_layout_is_twelve_entries_with_the_negative_side_resolved():
    assert PACKED_SIZE == 12 == len(friction_module.LAYOUT)
    assert friction_module.LAYOUT[8:] == ("F0", "Fc_neg", "Fs_neg", "sigma2_neg")
    indices = ("I_KIND", "I_SIGMA0", "I_BETA0", "I_BETA1", "I_FC", "I_FS", "I_VS", "I_SIGMA2",
               "I_F0", "I_FC_NEG", "I_FS_NEG", "I_SIGMA2_NEG")  # fmt: skip
    assert [getattr(friction_module, n) for n in indices] == list(range(12))
    # None packs as the positive value
    assert_array_equal(LuGre(Fc=2.0, Fs=3.0, sigma2=0.5).to_array()[8:], [0.0, 2.0, 3.0, 0.5])
    assert_array_equal(LuGre(**ASYM).to_array()[8:], [0.15, 0.7, 1.1, 0.8])
    # Dahl and Coulomb + viscous: g = Fc of each direction (the Fs slots carry Fc)
    assert_array_equal(Dahl(Fc=2.0, Fc_neg=1.5).to_array()[[4, 5, 9, 10]], [2.0, 2.0, 1.5, 1.5])
    assert_array_equal(
        CoulombViscous(Fc=2.0, F0=-0.3, sigma2_neg=0.1).to_array()[[5, 8, 10, 11]],
        [2.0, -0.3, 2.0, 0.1],
    )
    for model in (LuGre(), Dahl(), Stribeck(), CoulombViscous()):
        assert model.to_array().shape == (PACKED_SIZE,)
        assert model.to_array().dtype == np.float64


@pytest.mark.parametrize("cls", [LuGre, Dahl, Stribeck, CoulombViscous])
def test_is_symmetric(cls):
    assert cls().is_symmetric
    assert cls(Fc_neg=cls().Fc).is_symmetric  # the same value given explicitly
    assert not cls(F0=0.1).is_symmetric
    assert not cls(F0=-0.1).is_symmetric
    assert not cls(Fc_neg=0.9).is_symmetric
    assert not cls(sigma2_neg=0.3).is_symmetric
    if "Fs_neg" in cls.model_fields:
        assert not cls(Fs_neg=1.2).is_symmetric
    else:
        with pytest.raises(ParameterError, match=r"Fs_neg.*unknown key"):
            cls(Fs_neg=1.2)


@pytest.mark.parametrize(
    ("cls", "values", "message"),
    [
        (LuGre, {"Fc_neg": -1.0}, r"LuGre\.Fc_neg = -1\.0: input should be greater than 0"),
        (LuGre, {"Fc_neg": 0.0}, r"LuGre\.Fc_neg = 0\.0: input should be greater than 0"),
        (Dahl, {"Fc_neg": -0.5}, r"Dahl\.Fc_neg = -0\.5: input should be greater than 0"),
        (Stribeck, {"Fs_neg": -1.0}, r"Stribeck\.Fs_neg = -1\.0: input should be greater than 0"),
        (
            LuGre,
            {"Fc_neg": 1.2, "Fs_neg": 1.0},
            r"LuGre: Fs_neg = 1\.0 must be >= Fc_neg = 1\.2 \(stiction >= Coulomb for v < 0\)",
        ),
        # Fs_neg left out: it is Fs, which Fc_neg must not exceed either
        (
            Stribeck,
            {"Fc_neg": 2.0},
            r"Stribeck: Fs_neg = None \(= Fs = 1\.5\) must be >= Fc_neg = 2\.0",
        ),
        (
            LuGre,
            {"Fs_neg": 0.5},
            r"LuGre: Fs_neg = 0\.5 must be >= Fc_neg = None \(= Fc = 1\.0\)",
        ),
        (
            CoulombViscous,
            {"sigma2_neg": -0.1},
            r"CoulombViscous\.sigma2_neg = -0\.1: input should be greater than or equal to 0",
        ),
        (LuGre, {"F0": math.inf}, r"LuGre\.F0 = inf: input should be a finite number"),
        (LuGre, {"F0": "1"}, r"LuGre\.F0 = '1': input should be a valid number"),
    ],
)
def test_bad_values_are_refused_naming_field_and_range(cls, values, message):
    with pytest.raises(ParameterError, match=message):
        cls(**values)


def test_offset_takes_any_sign_and_the_negative_levels_may_exceed_the_positive():
    LuGre(F0=-3.0)
    LuGre(F0=3.0)
    LuGre(Fc_neg=2.0, Fs_neg=2.5)  # stronger downwards than upwards
    Stribeck(Fc_neg=0.5, Fs_neg=0.5)  # no Stribeck dip downwards


# ------------------------------------------------------------- steady state


@pytest.mark.parametrize(
    ("model", "p", "scale"),
    [
        pytest.param(LuGre(**ASYM), ASYM, 1.0, id="lugre"),
        pytest.param(LuGre(**{**ASYM, "beta0": 2e5}), ASYM, 2.0, id="lugre-b0"),
        pytest.param(
            Stribeck(**{k: ASYM[k] for k in Stribeck.model_fields}), ASYM, 1.0, id="stribeck"
        ),
        pytest.param(
            Dahl(sigma0=1e5, Fc=1.0, sigma2=0.4, F0=-0.2, Fc_neg=0.6, sigma2_neg=0.1),
            {
                "Fc": 1.0,
                "Fs": 1.0,
                "vs": 1.0,
                "sigma2": 0.4,
                "F0": -0.2,
                "Fc_neg": 0.6,
                "Fs_neg": 0.6,
                "sigma2_neg": 0.1,
            },
            1.0,
            id="dahl",
        ),
        pytest.param(
            CoulombViscous(Fc=1.0, sigma2=0.4, F0=0.3, Fc_neg=1.4, sigma2_neg=0.0),
            {
                "Fc": 1.0,
                "Fs": 1.0,
                "vs": 1.0,
                "sigma2": 0.4,
                "F0": 0.3,
                "Fc_neg": 1.4,
                "Fs_neg": 1.4,
                "sigma2_neg": 0.0,
            },
            1.0,
            id="coulomb_viscous",
        ),
    ],
)
def test_steady_state_force_both_directions_closed_form(model, p, scale):
    expected = steady_force_ref(VELOCITIES, p, scale)
    assert_allclose(model.steady_state_force(VELOCITIES), expected, rtol=1e-13, atol=1e-15)
    # at rest: the offset alone
    assert model.steady_state_force(0.0) == p["F0"]
    # the levels really differ by direction (not a vacuous check)
    v = np.array([1e-2, -1e-2])
    F = model.steady_state_force(v) - p["F0"]
    assert abs(F[0] + F[1]) > 0.05
    if model.is_dynamic:
        g, _ = levels(VELOCITIES, p["Fc"], p["Fs"], p["vs"], p["sigma2"], p["Fc_neg"],
                      p["Fs_neg"], p["sigma2_neg"])  # fmt: skip
        assert_allclose(
            model.steady_state_z(VELOCITIES), np.sign(VELOCITIES) * g / model.sigma0, rtol=1e-13
        )


@pytest.mark.parametrize("v", [-0.1, -1e-3, -2e-4, 2e-4, 1e-3, 0.1])
def test_constant_velocity_force_levels_are_the_closed_form(v):
    """force_response at constant v settles at sign(v) g(v) + sigma2(v) v + F0 (beta0 =
    sigma0), g and sigma2 of the direction of v."""
    model = LuGre(**ASYM)
    g, _ = levels(v, ASYM["Fc"], ASYM["Fs"], ASYM["vs"], ASYM["sigma2"], ASYM["Fc_neg"],
                  ASYM["Fs_neg"], ASYM["sigma2_neg"])  # fmt: skip
    # eq. (4) at constant v: rate sigma0 |v| / g; 40 time constants from z = 0
    T = 40.0 * float(g) / (ASYM["sigma0"] * abs(v))
    t = np.linspace(0.0, T, 201)
    F, z = force_response(model, t, np.full_like(t, v), return_state=True)
    assert_allclose(F[-1], steady_force_ref(v, ASYM), rtol=1e-10)
    assert_allclose(z[-1], np.sign(v) * g / ASYM["sigma0"], rtol=1e-10)


def test_static_map_at_rest_is_the_offset():
    t = np.linspace(0.0, 1.0, 11)
    F = force_response(Stribeck(F0=-0.25), t, np.zeros_like(t))
    assert_array_equal(F, -0.25)


# ------------------------------------------------- the plant against Radau


def _piecewise_linear(t_samples, f_samples):
    last = len(t_samples) - 2

    def force(t):
        k = min(max(int(t / TS), 0), last)
        w = (t - t_samples[k]) / TS
        return f_samples[k] + (f_samples[k + 1] - f_samples[k]) * w

    return force


def _asym_plant_rhs(force, M, C, K, p):
    """Eqs. (1), (4)-(6) with the direction-dependent levels and the offset, written out."""

    def rhs(t, x):
        y, v, z = x
        if v < 0.0:
            fc, fs, s2 = p["Fc_neg"], p["Fs_neg"], p["sigma2_neg"]
        else:
            fc, fs, s2 = p["Fc"], p["Fs"], p["sigma2"]
        g = fc + (fs - fc) * math.exp(-((v / p["vs"]) ** 2))  # (6)
        zdot = v - p["sigma0"] * abs(v) / g * z  # (4)
        friction = p["beta0"] * z + p["beta1"] * zdot + s2 * v + p["F0"]  # (5)
        return [v, (force(t) - C * v - K * y - friction) / M, zdot]  # (1)

    return rhs


@pytest.mark.parametrize(
    "integrator", [Integrator(method="rk4"), Integrator(method="dp5")], ids=["rk4x10", "dp5x1"]
)
def test_asymmetric_offset_plant_open_loop_matches_radau(integrator):
    """F(t) = 2 sin(2 pi 0.5 t) N (piecewise linear between the samples, as the engine
    sees it) on the default axis, 2 s: the stage breaks away both ways, at different
    levels, against an offset; Radau at rtol 1e-10 of the plain-Python plant."""
    axis = Axis()
    duration = 2.0
    n = round(duration / TS)
    t_samples = np.arange(n + 1) * TS
    f_samples = 2.0 * np.sin(2 * np.pi * 0.5 * t_samples)
    result = simulate(
        open_loop_force=(t_samples, f_samples),
        duration=duration,
        axis=axis,
        friction=LuGre(**ASYM),
        disturbance=Disturbance.none(),
        integrator=integrator,
    )
    assert result.success
    sol = solve_ivp(
        _asym_plant_rhs(_piecewise_linear(t_samples, f_samples), axis.M, axis.C, axis.K, ASYM),
        (0.0, result.time[-1]),
        [0.0, 0.0, 0.0],
        method="Radau",
        rtol=1e-10,
        atol=[1e-14, 1e-12, 1e-16],
        t_eval=result.time,
    )
    assert sol.success, sol.message
    y_ref, z_ref = sol.y[0], sol.y[2]
    # the motion is not vacuous: it slides both ways, and not symmetrically
    assert np.ptp(y_ref) > 1e-2 and y_ref.max() > 5e-3 and y_ref.min() < -5e-3
    assert abs(y_ref.max() + y_ref.min()) > 1e-4
    # the same accuracy as the symmetric plant's reference (tests/models/test_plant.py):
    # 1e-7 of the position range (measured 3.7e-10 for RK4 x 10 and for DP5 x 1)
    span = np.ptp(y_ref)
    dy = np.max(np.abs(result["position"] - y_ref))
    dz = np.max(np.abs(result["z"] - z_ref))
    print(f"max |dy| = {dy:.3e} m of {span:.3e} m; max |dz| = {dz:.3e} m")
    assert dy < 1e-7 * span
    # z: 1e-6 of the band Fs/sigma0 that holds both directions' deflections (measured
    # 2.4e-7 of it, RK4 x 10, at the fast transients of the breakaways)
    assert dz < 1e-6 * ASYM["Fs"] / ASYM["sigma0"]
    # the logged friction force is eq. (5) with the offset at the logged state
    v, z = result["velocity"], result["z"]
    g, s2 = levels(v, ASYM["Fc"], ASYM["Fs"], ASYM["vs"], ASYM["sigma2"], ASYM["Fc_neg"],
                   ASYM["Fs_neg"], ASYM["sigma2_neg"])  # fmt: skip
    zdot = v - ASYM["sigma0"] * np.abs(v) / g * z
    ff = ASYM["beta0"] * z + ASYM["beta1"] * zdot + s2 * v + ASYM["F0"]
    assert_allclose(result["friction_force"], ff, rtol=1e-12, atol=1e-12)


def test_offset_alone_holds_against_the_spring():
    """No command: the offset acts at rest too and pushes the stage back (F0 > 0 is a
    friction force in the positive sense, subtracted in eq. (1)); it settles in
    presliding (|F0| < Fc) where spring, bristles and offset balance."""
    axis = Axis()
    model = LuGre(F0=0.05)
    t = np.array([0.0, 3.0])
    result = simulate(
        open_loop_force=(t, np.zeros(2)), duration=3.0, axis=axis, friction=model,
        disturbance=Disturbance.none(),
    )  # fmt: skip
    assert result.success
    # static balance at the end: K y + beta0 z + F0 = 0 (z' = 0, v = 0)
    y, z = result["position"][-1], result["z"][-1]
    assert abs(axis.K * y + model.beta0 * z + model.F0) < 1e-9
    assert result["position"][-1] < 0.0  # pulled in the negative direction


# --------------------------------------------------------- parameter files


def test_parameter_file_round_trip_keeps_the_model(tmp_path):
    true = LuGre(**ASYM)
    nominal = LuGre(**{**ASYM, "Fc_neg": None, "F0": -0.05})
    doc = {
        "axis": {"M": 1.3},
        "friction": {"model": "lugre", **true.model_dump(mode="json")},
        "nominal_friction": {"model": "lugre", **nominal.model_dump(mode="json")},
    }
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    sc = apply_parameter_file(load_scenario("sine"), path)
    assert sc.friction == true and sc.nominal_friction == nominal
    assert_array_equal(sc.friction.to_array(), true.to_array())
    assert sc.nominal_friction.Fc_neg is None
    # a partial section overrides only its keys: the scenario's LuGre, offset and Fc_neg set
    path.write_text(yaml.safe_dump({"friction": {"F0": 0.2, "Fc_neg": 0.9}}))
    partial = apply_parameter_file(load_scenario("sine"), path)
    assert partial.friction == load_scenario("sine").friction.replace(F0=0.2, Fc_neg=0.9)
    # and the scenario file itself round-trips
    again = Scenario(**yaml.safe_load(sc.to_yaml()))
    assert again.friction == true and again.nominal_friction == nominal


def test_parameter_file_bad_value_names_the_section(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"friction": {"model": "lugre", "Fs_neg": 0.5}}))
    with pytest.raises(ParameterError, match=r"Fs_neg = 0\.5 must be >= Fc_neg"):
        apply_parameter_file(load_scenario("sine"), path)


@pytest.mark.parametrize("cls", [LuGre, Dahl, Stribeck, CoulombViscous])
def test_dumps_leave_the_options_out_at_their_defaults(cls):
    # a symmetric model's records, files and hashes stay those from before the options
    assert not {"F0", "Fc_neg", "Fs_neg", "sigma2_neg"} & set(cls().model_dump())
    model = cls(F0=-0.1, Fc_neg=0.9, sigma2_neg=0.0)  # sigma2_neg = 0 given: kept
    dumped = model.model_dump(mode="json")
    assert (dumped["F0"], dumped["Fc_neg"], dumped["sigma2_neg"]) == (-0.1, 0.9, 0.0)
    assert cls(**dumped) == model
