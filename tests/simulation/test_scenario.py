"""Scenario files and built-in scenarios (simulation/scenario.py, trajectories.py).

Scenario files are YAML read with a safe loader; every error raises
:class:`servogantry.ParameterError` whose message names the offending key and
the allowed values or range (scenario.py module docstring). Built-ins are
checked against docs/scenarios.md, typed in here by hand (the independent
reference).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml
from text import flat

from servogantry import Axis, LuGre, ParameterError, Sine
from servogantry.controllers import CONTROLLERS
from servogantry.friction import FRICTION_MODELS, CoulombViscous, Dahl, Stribeck
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from servogantry.simulation.trajectories import TRAJECTORIES, PointToPoint

SCENARIO_KEYS = list(Scenario.model_fields)
AXIS_KEYS = list(Axis.model_fields)


def _missing(message: str, expected) -> list:
    """The expected substrings (str) or patterns (re.Pattern) not found in message."""
    found = [
        item.search(message) is not None if isinstance(item, re.Pattern) else item in message
        for item in expected
    ]
    return [item for item, ok in zip(expected, found, strict=True) if not ok]


def _write(tmp_path, text: str, name: str = "scenario.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# --- error messages: key and allowed values/range -------------------------------------------

# (YAML text, substrings or patterns the flattened message must contain)
INVALID_FILES = [
    pytest.param("foo: 1.0\n", ["foo", *SCENARIO_KEYS], id="unknown-top-level-key"),
    pytest.param("axis: {mass: 2.0}\n", ["mass", *AXIS_KEYS], id="unknown-nested-key"),
    pytest.param(
        "friction: {model: lugrex}\n",
        ["friction.model", "'lugrex'", *FRICTION_MODELS],
        id="unknown-friction-model",
    ),
    pytest.param(
        "trajectory: {kind: square}\n",
        ["trajectory.kind", "'square'", *TRAJECTORIES],
        id="unknown-trajectory-kind",
    ),
    pytest.param(
        "trajectory: {amplitude: 1.0e-3}\n",
        ["trajectory.kind", *TRAJECTORIES],
        id="missing-trajectory-kind",
    ),
    pytest.param(
        "controllers: [pid, lqr]\n",
        ["controllers", "'lqr'", *CONTROLLERS],
        id="unknown-controller-in-controllers",
    ),
    pytest.param(
        "gains: {lqr: {k: 1.0}}\n",
        ["gains", "'lqr'", *CONTROLLERS],
        id="unknown-controller-in-gains",
    ),
    pytest.param(
        "gains: {asmc: {alpha: 1.5}}\n",
        ["alpha", "= 1.5", "less than 1", re.compile("asmc", re.IGNORECASE)],
        id="bad-gain-override",
    ),
    pytest.param(
        "gains: {pid: {bandwidth_hz: -40.0}}\n",
        ["bandwidth_hz", "= -40.0", "greater than 0", re.compile("pid", re.IGNORECASE)],
        id="bad-gain-override-pid",
    ),
    pytest.param(
        "duration: -1.0\n", ["duration", "= -1.0", "greater than 0"], id="negative-duration"
    ),
    pytest.param("Ts: 0.0\n", ["Ts", "= 0.0", "greater than 0"], id="zero-Ts"),
    pytest.param(
        "friction: {model: lugre, Fc: 2.0, Fs: 1.0}\n",
        ["friction", "Fs = 1.0", "must be >= Fc = 2.0"],
        id="Fs-below-Fc",
    ),
    pytest.param(
        "friction: {model: stribeck, Fc: 2.0, Fs: 1.0}\n",
        ["friction", "Fs = 1.0", "must be >= Fc = 2.0"],
        id="Fs-below-Fc-stribeck",
    ),
    pytest.param(
        "duration: fast\n", ["duration", "= 'fast'", "valid number"], id="string-for-float"
    ),
    pytest.param(
        "axis: {M: heavy}\n", ["Axis.M", "= 'heavy'", "valid number"], id="string-for-nested-float"
    ),
    pytest.param("- sine\n- pid\n", ["top level must be a mapping"], id="top-level-list"),
    pytest.param("just a string\n", ["top level must be a mapping"], id="top-level-scalar"),
    pytest.param("duration: [1.0, 2.0\n", ["invalid YAML", "line"], id="invalid-yaml-syntax"),
    pytest.param("duration: 1.0\n  Ts: 1.0e-4\n", ["invalid YAML", "line"], id="bad-indent"),
]


@pytest.mark.parametrize(("text", "expected"), INVALID_FILES)
def test_invalid_scenario_file_message_names_key_and_allowed_values(tmp_path, text, expected):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    message = flat(str(info.value))
    missing = _missing(message, expected)
    assert not missing, f"message lacks {missing}:\n{info.value}"


def test_file_level_errors_name_the_file(tmp_path):
    for text in ("- a\n", "duration: [1.0\n"):
        path = _write(tmp_path, text)
        with pytest.raises(ParameterError, match="scenario file") as info:
            load_scenario(path)
        assert str(path) in str(info.value)


def test_missing_file_is_a_parameter_error_naming_it(tmp_path):
    path = tmp_path / "absent.yaml"
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    message = flat(str(info.value))
    assert str(path) in message
    assert "cannot read" in message


def test_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(ParameterError) as info:
        load_scenario("no-such-scenario")
    message = flat(str(info.value))
    assert "'no-such-scenario'" in message
    for name in BUILTIN_SCENARIOS:
        assert name in message


def test_empty_file_gives_the_defaults(tmp_path):
    sc = load_scenario(_write(tmp_path, "", name="empty.yaml"))
    assert sc == Scenario(name="empty")


def test_file_name_is_the_default_scenario_name(tmp_path):
    assert load_scenario(_write(tmp_path, "duration: 1.0\n", name="my-run.yaml")).name == "my-run"
    assert load_scenario(_write(tmp_path, "name: other\n", name="x.yaml")).name == "other"


# --- YAML details ----------------------------------------------------------------------------


def test_exponent_floats_without_a_dot_load_as_floats(tmp_path):
    # YAML 1.1 (PyYAML's SafeLoader) reads 1e-3 as a *string*; strict fields would reject it
    text = (
        "duration: 2e0\n"
        "Ts: 1e-4\n"
        "trajectory: {kind: sine, amplitude: 5e-4, frequency: 1E0, offset: -2e-4}\n"
        "friction: {model: lugre, sigma0: 1e5, vs: +2e-3}\n"
        "sensor: {resolution: 5e-8}\n"
        "gains: {asmc: {phi: 5e-4}}\n"
        "description: '1e-3'\n"
    )
    sc = load_scenario(_write(tmp_path, text))
    values = {
        "duration": (sc.duration, 2.0),
        "Ts": (sc.Ts, 1e-4),
        "amplitude": (sc.trajectory.amplitude, 5e-4),
        "frequency": (sc.trajectory.frequency, 1.0),
        "offset": (sc.trajectory.offset, -2e-4),
        "sigma0": (sc.friction.sigma0, 1e5),
        "vs": (sc.friction.vs, 2e-3),
        "resolution": (sc.sensor.resolution, 5e-8),
        "phi": (sc.controller("asmc").phi, 5e-4),
    }
    for key, (got, want) in values.items():
        assert type(got) is float, key
        assert got == want, key  # exact: the same decimal literal parsed by Python
    assert sc.description == "1e-3"  # quoted scalars stay strings


def test_integers_stay_integers(tmp_path):
    sc = load_scenario(_write(tmp_path, "sensor: {delay_samples: 2, seed: 7}\n"))
    assert sc.sensor.delay_samples == 2
    assert type(sc.sensor.delay_samples) is int


def test_yaml_is_loaded_with_a_safe_loader(tmp_path):
    marker = tmp_path / "pwned"
    tagged = [
        f"duration: !!python/object/apply:builtins.open ['{marker}', 'w']\n",
        "!!python/object:servogantry.models.parameters.Axis {M: 2.0}\n",
        "axis: !!python/object/new:servogantry.models.parameters.Axis {}\n",
        "name: !!python/name:os.system\n",
    ]
    for text in tagged:
        with pytest.raises(ParameterError, match="python/") as info:
            load_scenario(_write(tmp_path, text))
        assert "invalid YAML" in flat(str(info.value))
    assert not marker.exists()


# --- show-scenario YAML round-trips -----------------------------------------------------------


@pytest.mark.parametrize("name", list(BUILTIN_SCENARIOS))
def test_builtin_yaml_round_trips(tmp_path, name):
    sc = BUILTIN_SCENARIOS[name]
    text = sc.to_yaml()
    assert isinstance(yaml.safe_load(text), dict)  # plain YAML: no Python tags
    assert "!!python" not in text
    back = load_scenario(_write(tmp_path, text, name="dumped.yaml"))
    assert back == sc
    assert back.to_yaml() == text


@pytest.mark.parametrize(
    "friction",
    [LuGre(sigma2=0.4, Fs=2.0), Dahl(Fc=0.7), Stribeck(vs=2e-3), CoulombViscous(sigma2=0.1)],
    ids=lambda f: type(f).__name__,
)
def test_custom_scenario_round_trips(tmp_path, friction):
    sc = Scenario(
        name="custom-rt",
        duration=1.5,
        trajectory=PointToPoint(waypoints=[0.0, 2e-3, -1e-3], dwell=0.05),
        friction=friction,
        nominal_friction=LuGre(Fc=1.2, Fs=1.8),
        nominal_axis=Axis(M=0.9),
        controllers=["pid-lugre", "asmc-fixed"],
        gains={"asmc-fixed": {"l0": 20.0, "observer": "exponential"}, "pid-lugre": {"kd": 100.0}},
        steady_after=0.5,
    )
    back = load_scenario(_write(tmp_path, sc.to_yaml()))
    assert back == sc
    assert type(back.friction) is type(friction)


# --- built-ins follow docs/scenarios.md ----------------------------------------------------------


def test_builtin_names():
    assert set(BUILTIN_SCENARIOS) == {
        "sine", "slow-sine", "point-to-point", "mismatch", "flexible", "flexible-notch", "circle"
    }  # fmt: skip
    for name, sc in BUILTIN_SCENARIOS.items():
        assert sc.name == name
        assert load_scenario(name) is sc


@pytest.mark.parametrize("name", list(BUILTIN_SCENARIOS))
def test_every_builtin_compares_the_paper_s_three_and_asmc_integral_at_10_khz(name):
    sc = BUILTIN_SCENARIOS[name]
    # the paper's PID, SMC and ASMC, and the recommended ASMC beside them
    assert list(sc.controllers) == ["pid", "smc", "asmc", "asmc-integral"]
    assert sc.Ts == 1e-4  # exact: "control period Ts 100 us"
    assert sc.gains == {}


def test_sine_scenario():
    sc = BUILTIN_SCENARIOS["sine"]
    assert sc.trajectory == Sine(amplitude=1e-3, frequency=0.5, phase=0.0, offset=0.0)
    assert sc.duration == 10.0
    assert sc.axis == Axis()
    assert sc.friction == LuGre()
    assert sc.nominal_axis is None
    assert sc.nominal_friction is None


def test_slow_sine_scenario():
    sc = BUILTIN_SCENARIOS["slow-sine"]
    assert type(sc.trajectory) is Sine
    # rel 1e-12: 10 µm may be written 10e-6 or 1e-5; only rounding may differ
    assert sc.trajectory.amplitude == pytest.approx(10e-6, rel=1e-12)
    assert sc.trajectory.frequency == 1.0
    assert (sc.trajectory.phase, sc.trajectory.offset) == (0.0, 0.0)
    assert sc.duration == 5.0


def test_point_to_point_scenario():
    sc = BUILTIN_SCENARIOS["point-to-point"]
    tr = sc.trajectory
    assert type(tr) is PointToPoint
    assert list(tr.waypoints) == [0.0, 0.01, 0.0]  # list or tuple
    assert (tr.v_max, tr.a_max, tr.j_max) == (0.05, 1.0, 50.0)
    assert sc.duration == 2.0


def test_mismatch_scenario():
    sc = BUILTIN_SCENARIOS["mismatch"]
    nominal, true = sc.nominal_friction, sc.friction
    assert nominal == LuGre()  # the controllers' model is the canonical default
    assert sc.nominal_axis == Axis()
    assert type(true) is LuGre
    for key in ("beta0", "beta1", "Fc", "Fs"):
        ratio = getattr(true, key) / getattr(nominal, key)
        # rel 1e-12: "each +-50 %" means a ratio of exactly 1.5 or 0.5 up to rounding
        assert abs(ratio - 1.0) == pytest.approx(0.5, rel=1e-12), key
    for key in ("sigma0", "vs", "sigma2"):
        assert getattr(true, key) == getattr(nominal, key), key
    # rel 1e-12: "M +20 %"
    mass_ratio = sc.axis.M / sc.nominal_axis.M
    assert mass_ratio == pytest.approx(1.2, rel=1e-12)
    assert sc.axis.replace(M=1.0) == Axis()  # only M differs
    assert sc.trajectory == BUILTIN_SCENARIOS["sine"].trajectory
    assert sc.duration == 10.0


# --- the point-to-point reference --------------------------------------------------------------

# the limits hold up to ruckig's profile-time rounding and the finite-difference rounding
# (observed excess ~1e-12 relative); any real violation is O(1) relative
LIMIT_RTOL = 1e-9


@pytest.fixture(scope="module")
def p2p_samples():
    sc = BUILTIN_SCENARIOS["point-to-point"]
    t = np.arange(int(round(sc.duration / sc.Ts))) * sc.Ts
    return sc.trajectory, sc.Ts, t, sc.trajectory.sample(t)


def test_point_to_point_respects_its_limits(p2p_samples):
    tr, Ts, _, ref = p2p_samples
    y, v, a = ref.T
    assert np.all(np.isfinite(ref))
    assert np.max(np.abs(v)) <= tr.v_max * (1 + LIMIT_RTOL)
    assert np.max(np.abs(a)) <= tr.a_max * (1 + LIMIT_RTOL)
    # jerk from the sampled acceleration: a is continuous and piecewise linear with slope
    # |j| <= j_max, so every secant slope is bounded by j_max too (also across phase changes)
    jerk = np.diff(a) / Ts
    assert np.max(np.abs(jerk)) <= tr.j_max * (1 + LIMIT_RTOL)
    # no jump anywhere (segment boundaries included): secant speed bounded by v_max
    assert np.max(np.abs(np.diff(y))) / Ts <= tr.v_max * (1 + LIMIT_RTOL)
    # 10 mm at these limits is time-optimal only with each limit active; 1e-3 rel: the
    # velocity and acceleration plateaus and the jerk phases last many samples
    assert np.max(np.abs(v)) == pytest.approx(tr.v_max, rel=1e-3)
    assert np.max(np.abs(a)) == pytest.approx(tr.a_max, rel=1e-3)
    assert np.max(np.abs(jerk)) == pytest.approx(tr.j_max, rel=1e-3)


def test_point_to_point_columns_are_consistent(p2p_samples):
    tr, Ts, _, ref = p2p_samples
    y, v, a = ref.T
    # trapezoid rule on v, exact for quadratics: error <= j_max Ts^2 / 12 (+1e-12 rounding)
    dy = np.diff(y) / Ts - 0.5 * (v[1:] + v[:-1])
    assert np.max(np.abs(dy)) <= tr.j_max * Ts**2 / 12 + 1e-12
    # a is j_max-Lipschitz: mean over a period is within j_max Ts / 4 of the endpoint mean
    dv = np.diff(v) / Ts - 0.5 * (a[1:] + a[:-1])
    assert np.max(np.abs(dv)) <= tr.j_max * Ts / 4 + 1e-9


def test_point_to_point_reaches_every_waypoint_and_rests_there(p2p_samples):
    tr, Ts, t, ref = p2p_samples
    y, v, a = ref.T
    at_rest = (v == 0.0) & (a == 0.0)
    # group consecutive rest samples; each group is one stop
    edges = np.flatnonzero(np.diff(at_rest.astype(int))) + 1
    groups = [g for g in np.split(np.arange(t.size), edges) if at_rest[g[0]]]
    stops = [y[g] for g in groups]
    assert len(stops) == len(tr.waypoints)
    for target, positions in zip(tr.waypoints, stops, strict=True):
        # atol 1e-12 m: ruckig's final state up to rounding, 1e-5 of the 0.1 µm encoder step
        np.testing.assert_allclose(positions, target, rtol=0, atol=1e-12)
    # at rest before the first move, dwell at least ``dwell`` at intermediate waypoints
    assert t[groups[0][-1]] == pytest.approx(tr.start_time, abs=Ts)  # abs Ts: sample grid
    for g in groups[1:-1]:
        assert (g.size - 1) * Ts >= tr.dwell - Ts  # - Ts: the grid may clip one sample
    assert groups[-1][-1] == t.size - 1  # the move is over before the run ends


def test_point_to_point_custom_waypoints_and_limits():
    tr = PointToPoint(
        waypoints=[1e-3, -2e-3, 0.0, 5e-4], v_max=0.02, a_max=0.5, j_max=20.0, dwell=0.05
    )
    Ts = 1e-4
    ref = tr.sample(np.arange(30000) * Ts)
    y, v, a = ref.T
    assert np.max(np.abs(v)) <= tr.v_max * (1 + LIMIT_RTOL)
    assert np.max(np.abs(a)) <= tr.a_max * (1 + LIMIT_RTOL)
    assert np.max(np.abs(np.diff(a))) / Ts <= tr.j_max * (1 + LIMIT_RTOL)
    assert y[0] == 1e-3
    assert y[-1] == 5e-4  # exact: the hold after the last move copies the waypoint
    for target in tr.waypoints:
        # atol 1e-12 m: see test_point_to_point_reaches_every_waypoint_and_rests_there
        assert np.min(np.abs(y - target)) <= 1e-12


def test_point_to_point_needs_two_waypoints():
    with pytest.raises(ParameterError, match="waypoints"):
        PointToPoint(waypoints=[0.0])


def test_point_to_point_limits_must_be_positive(tmp_path):
    text = "trajectory: {kind: point-to-point, j_max: 0.0}\n"
    with pytest.raises(ParameterError) as info:
        load_scenario(_write(tmp_path, text))
    message = flat(str(info.value))
    assert "j_max" in message
    assert "greater than 0" in message
