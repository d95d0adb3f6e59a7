"""Parameter validation, defaults and immutability (models/parameters.py, models/base.py).

Every invalid input must raise :class:`servogantry.ParameterError` whose
message names the field, the offending value and the allowed range
(frozen, validated at construction). Defaults are checked against the tables of
docs/scenarios.md, typed in here by hand (the independent reference).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from servogantry import (
    PD,
    Axis,
    Disturbance,
    Integrator,
    LuGre,
    ParameterError,
    Sensor,
    Sine,
    simulate,
)
from servogantry.controllers import VelocityEstimator
from servogantry.models import y_axis

NAN = float("nan")
INF = float("inf")

# (class, kwargs, substrings the message must contain: field, value, allowed range)
INVALID = [
    # Axis: M > 0, C >= 0, K >= 0, K_F > 0, K_u > 0, u_max > 0
    pytest.param(Axis, {"M": 0.0}, ["Axis.M", "= 0.0", "greater than 0"], id="axis-M-zero"),
    pytest.param(Axis, {"M": -1.0}, ["Axis.M", "= -1.0", "greater than 0"], id="axis-M-negative"),
    pytest.param(Axis, {"M": 0}, ["Axis.M", "= 0", "greater than 0"], id="axis-M-int-zero"),
    pytest.param(
        Axis, {"C": -0.1}, ["Axis.C", "= -0.1", "greater than or equal to 0"], id="axis-C-negative"
    ),
    pytest.param(
        Axis, {"K": -1e-9}, ["Axis.K", "= -1e-09", "greater than or equal to 0"], id="axis-K-neg"
    ),
    pytest.param(Axis, {"K_F": 0.0}, ["Axis.K_F", "= 0.0", "greater than 0"], id="axis-KF-zero"),
    pytest.param(Axis, {"u_max": -10.0}, ["Axis.u_max", "= -10.0", "greater than 0"], id="umax"),
    # non-finite floats: allow_inf_nan=False
    pytest.param(Axis, {"M": NAN}, ["Axis.M", "= nan", "finite number"], id="axis-M-nan"),
    pytest.param(Axis, {"C": INF}, ["Axis.C", "= inf", "finite number"], id="axis-C-inf"),
    pytest.param(Axis, {"K": -INF}, ["Axis.K", "= -inf", "finite number"], id="axis-K-minus-inf"),
    pytest.param(LuGre, {"sigma0": NAN}, ["LuGre.sigma0", "= nan", "finite"], id="lugre-nan"),
    pytest.param(Sensor, {"noise_rms": INF}, ["Sensor.noise_rms", "= inf", "finite"], id="s-inf"),
    # wrong types: strict mode, no coercion from str or bool
    pytest.param(Axis, {"M": "1.0"}, ["Axis.M", "= '1.0'", "valid number"], id="axis-M-str"),
    pytest.param(Axis, {"M": True}, ["Axis.M", "= True", "valid number"], id="axis-M-bool"),
    pytest.param(Axis, {"M": None}, ["Axis.M", "= None", "valid number"], id="axis-M-none"),
    pytest.param(LuGre, {"Fc": False}, ["LuGre.Fc", "= False", "valid number"], id="lugre-bool"),
    pytest.param(
        Sensor,
        {"delay_samples": 1.0},
        ["Sensor.delay_samples", "= 1.0", "valid integer"],
        id="sensor-delay-float",
    ),
    pytest.param(
        Sensor,
        {"delay_samples": True},
        ["Sensor.delay_samples", "= True", "valid integer"],
        id="sensor-delay-bool",
    ),
    # unknown fields: extra="forbid"
    pytest.param(
        Axis, {"mass": 1.0}, ["Axis.mass", "= 1.0", "unknown key; allowed keys:"], id="axis-extra"
    ),
    pytest.param(
        LuGre, {"sigma1": 1.0}, ["LuGre.sigma1", "unknown key; allowed keys:"], id="lugre-extra"
    ),
    pytest.param(
        Sensor,
        {"bits": 16},
        ["Sensor.bits", "= 16", "unknown key; allowed keys:"],
        id="sensor-extra",
    ),
    # LuGre: Fs >= Fc, vs > 0, sigma0, beta0 > 0, beta1, sigma2 >= 0
    pytest.param(LuGre, {"Fs": 0.5}, ["Fs = 0.5", ">= Fc = 1.0"], id="lugre-Fs-below-Fc"),
    pytest.param(LuGre, {"Fc": 2.0}, ["Fs = 1.5", ">= Fc = 2.0"], id="lugre-Fc-above-Fs"),
    pytest.param(LuGre, {"vs": 0.0}, ["LuGre.vs", "= 0.0", "greater than 0"], id="lugre-vs-zero"),
    pytest.param(LuGre, {"vs": -1e-3}, ["LuGre.vs", "= -0.001", "greater than 0"], id="vs-neg"),
    pytest.param(LuGre, {"sigma0": 0.0}, ["LuGre.sigma0", "= 0.0", "greater than 0"], id="s0"),
    pytest.param(
        LuGre, {"beta1": -1.0}, ["LuGre.beta1", "= -1.0", "greater than or equal to 0"], id="b1"
    ),
    # Sensor: resolution >= 0, noise_rms >= 0, 0 <= delay_samples <= 1000, seed >= 0
    pytest.param(
        Sensor,
        {"resolution": -1e-7},
        ["Sensor.resolution", "= -1e-07", "greater than or equal to 0"],
        id="sensor-resolution-negative",
    ),
    pytest.param(
        Sensor,
        {"noise_rms": -1e-9},
        ["Sensor.noise_rms", "= -1e-09", "greater than or equal to 0"],
        id="sensor-noise-negative",
    ),
    pytest.param(
        Sensor,
        {"delay_samples": -1},
        ["Sensor.delay_samples", "= -1", "greater than or equal to 0"],
        id="sensor-delay-negative",
    ),
    pytest.param(
        Sensor,
        {"delay_samples": 1001},
        ["Sensor.delay_samples", "= 1001", "less than or equal to 1000"],
        id="sensor-delay-too-long",
    ),
    pytest.param(
        Sensor, {"seed": -1}, ["Sensor.seed", "= -1", "greater than or equal to 0"], id="seed"
    ),
    # Disturbance: element-wise float checks and the cross-field length checks
    pytest.param(
        Disturbance,
        {"sine_amplitudes": [NAN, 0.1]},
        ["Disturbance.sine_amplitudes.0", "= nan", "finite number"],
        id="dist-amplitude-nan",
    ),
    pytest.param(
        Disturbance,
        {"sine_amplitudes": [0.2], "sine_frequencies": [1.0, 5.0]},
        ["sine_frequencies", "sine_amplitudes", "has 2 entries", "has 1", "same length"],
        id="dist-sine-length",
    ),
    pytest.param(
        Disturbance,
        {"sine_phases": [0.0]},
        ["sine_phases", "empty or have 2 entries"],
        id="dist-phase-length",
    ),
    pytest.param(
        Disturbance,
        {"step_times": [1.0], "step_forces": []},
        ["step_times", "step_forces", "same length"],
        id="dist-step-length",
    ),
    pytest.param(
        Disturbance,
        {"sine_frequencies": [-1.0, 5.0]},
        ["sine_frequencies", "[-1.0, 5.0]", ">= 0"],
        id="dist-negative-frequency",
    ),
    pytest.param(
        Disturbance,
        {"step_times": [-0.5], "step_forces": [1.0]},
        ["step_times", "[-0.5]", ">= 0"],
        id="dist-negative-step-time",
    ),
    pytest.param(
        Disturbance,
        {"ripple_period": 0.0},
        ["Disturbance.ripple_period", "= 0.0", "greater than 0"],
        id="dist-ripple-period",
    ),
    pytest.param(
        Disturbance,
        {"sine_amplitudes": "0.2"},
        ["Disturbance.sine_amplitudes", "'0.2'", "valid tuple"],
        id="dist-string-not-sequence",
    ),
    # the other parameter sets share the same base
    pytest.param(
        Integrator,
        {"substeps": 0},
        ["Integrator.substeps", "= 0", "greater than or equal to 1"],
        id="integrator-substeps",
    ),
    pytest.param(
        PD, {"bandwidth_hz": 0.0}, ["PD.bandwidth_hz", "= 0.0", "greater than 0"], id="pd"
    ),
    pytest.param(
        VelocityEstimator,
        {"method": "kalman"},
        ["VelocityEstimator.method", "'kalman'", "'lowpass'", "'levant'", "'ideal'"],
        id="velocity-method",
    ),
    pytest.param(
        Sine, {"amplitude": -1e-3}, ["Sine.amplitude", "= -0.001", "greater than or equal"], id="s"
    ),
]


@pytest.mark.parametrize(("cls", "kwargs", "expected"), INVALID)
def test_invalid_parameters_raise_parameter_error_naming_field_value_range(cls, kwargs, expected):
    with pytest.raises(ParameterError) as info:
        cls(**kwargs)
    message = str(info.value)
    missing = [s for s in expected if s not in message]
    assert not missing, f"message {message!r} lacks {missing}"


def test_parameter_error_is_a_value_error():
    # callers that catch ValueError (the standard library's convention) keep working
    assert issubclass(ParameterError, ValueError)


def test_every_error_is_reported_at_once():
    with pytest.raises(ParameterError) as info:
        Axis(M=-1.0, C=-1.0)
    assert "Axis.M" in str(info.value)
    assert "Axis.C" in str(info.value)


def test_bool_is_rejected_but_int_is_accepted_for_float_fields():
    # pydantic strict mode: bool is not a number, an int is losslessly a float
    axis = Axis(M=2)
    assert axis.M == 2.0
    assert isinstance(axis.M, float)
    with pytest.raises(ParameterError):
        Axis(M=True)


def test_from_dict_and_replace_validate():
    assert Axis.from_dict({"M": 0.5}) == Axis(M=0.5)
    with pytest.raises(ParameterError, match="expected a mapping"):
        Axis.from_dict([("M", 0.5)])
    with pytest.raises(ParameterError, match=r"Axis\.M = -1\.0"):
        Axis().replace(M=-1.0)
    with pytest.raises(ParameterError, match=r"Fs = 0\.9 must be >= Fc = 1\.0"):
        LuGre().replace(Fs=0.9)
    assert LuGre().replace(Fc=1.2).Fc == 1.2


# docs/scenarios.md, table "Plant (per axis)"
SCENARIO_X_AXIS = {"M": 1.0, "C": 0.4, "K": 100.0, "K_F": 10.0, "K_u": 1.0, "u_max": 10.0}
SCENARIO_Y_AXIS = {"M": 0.5, "C": 0.3, "K": 100.0, "K_F": 10.0, "K_u": 1.0, "u_max": 10.0}


def test_axis_defaults_match_scenarios_md():
    # the defaults are typed-in constants: compare exactly
    assert Axis().model_dump() == SCENARIO_X_AXIS
    assert y_axis().model_dump() == SCENARIO_Y_AXIS
    axis = Axis()
    assert axis.a1 == 0.4 and axis.a2 == 100.0 and axis.b == 10.0  # eq. (2)


def test_lugre_defaults_match_scenarios_md():
    # table "LuGre friction (true plant)"; beta1 is given as 316.2 (= sqrt(1e5))
    lugre = LuGre()
    assert (lugre.sigma0, lugre.beta0, lugre.Fc, lugre.Fs, lugre.vs) == (1e5, 1e5, 1.0, 1.5, 1e-3)
    assert lugre.beta1 == 316.2
    # 316.2 is sqrt(1e5) = 316.228 rounded to 4 significant digits as in the table
    assert lugre.beta1 == pytest.approx(math.sqrt(1e5), rel=1e-4)
    assert lugre.sigma2 == 0.0  # no viscous friction in the true-plant table


def test_sensor_and_disturbance_defaults_match_scenarios_md():
    # table "Sampled-data loop and sensors"
    assert Sensor().model_dump() == {
        "resolution": 1e-7,
        "noise_rms": 0.0,
        "delay_samples": 0,
        "seed": 0,
    }
    dist = Disturbance()
    # d(t) = 0.2 sin(2 pi 1 t) + 0.1 sin(2 pi 5 t) N, no steps, no ripple
    assert dist.sine_amplitudes == (0.2, 0.1)
    assert dist.sine_frequencies == (1.0, 5.0)
    assert dist.sine_phases == ()
    assert dist.step_times == () and dist.step_forces == ()
    assert dist.ripple_amplitude == 0.0
    np.testing.assert_array_equal(
        Disturbance.none().to_array(), [0.0, 0.0, 0.0, 0.01, 0.0]
    )  # packed layout of an empty disturbance: exact


def test_loop_and_scenario_sine_defaults_match_scenarios_md():
    # Ts = 100 us; scenario "sine": yd = 1 mm sin(2 pi 0.5 t) over 10 s
    signature = inspect.signature(simulate).parameters
    assert signature["Ts"].default == 1e-4
    assert signature["duration"].default == 10.0
    sine = Sine()
    assert (sine.amplitude, sine.frequency, sine.phase, sine.offset) == (1e-3, 0.5, 0.0, 0.0)


FROZEN = [
    (Axis(), "M", 2.0),
    (LuGre(), "Fc", 0.5),
    (Sensor(), "resolution", 1e-6),
    (Disturbance(), "ripple_amplitude", 1.0),
    (Integrator(), "substeps", 3),
    (PD(), "bandwidth_hz", 80.0),
]


@pytest.mark.parametrize(
    ("obj", "field", "value"), FROZEN, ids=[type(o).__name__ for o, _, _ in FROZEN]
)
def test_parameter_objects_are_frozen(obj, field, value):
    before = obj.model_dump()
    with pytest.raises(ParameterError, match=f"{type(obj).__name__}.{field}: .*immutable"):
        setattr(obj, field, value)
    assert obj.model_dump() == before


def test_disturbance_lists_cannot_be_mutated():
    dist = Disturbance()
    with pytest.raises((TypeError, AttributeError)):
        dist.sine_amplitudes.append(5.0)
    hash(dist)


@pytest.mark.parametrize(
    ("kwargs", "value"),
    [
        ({"sine_phases": [0.0]}, "has 1"),
        ({"step_times": [1.0, 2.0], "step_forces": [1.0]}, "has 2"),
    ],
    ids=["phases", "steps"],
)
def test_length_mismatch_messages_give_the_lengths(kwargs, value):
    with pytest.raises(ParameterError) as info:
        Disturbance(**kwargs)
    assert value in str(info.value)
