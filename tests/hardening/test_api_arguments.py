"""The simulation entry points check every argument's type before any work.

A wrong type is a ``ParameterError`` naming the argument and what it accepts
(never an ``AttributeError`` or ``IndexError`` from deep inside); a parameter
set may be given as a mapping of its fields.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import servogantry as sg
from servogantry.controllers import PID
from servogantry.models.base import ParameterError
from servogantry.models.parameters import y_axis
from servogantry.simulation.results import Status

SHORT = {"duration": 2e-3, "Ts": 1e-4}
CIRCLE = sg.Circle(radius=1e-3, frequency=0.5)


@pytest.mark.parametrize(
    ("kwargs", "named", "accepts"),
    [
        ({"axis": 1.0}, "axis", "Axis or a mapping of its fields"),
        ({"axis": "abc"}, "axis", "Axis or a mapping of its fields"),
        ({"axis": 3}, "axis", "Axis or a mapping of its fields"),
        ({"axis": sg.Sensor()}, "axis", "Axis or a mapping of its fields"),
        ({"axis": sg.Axis}, "axis", "Axis or a mapping of its fields"),
        ({"friction": sg.Axis()}, "friction", "friction model"),
        ({"sensor": sg.Axis()}, "sensor", "Sensor or a mapping"),
        ({"dynamics": "abc"}, "dynamics", "Dynamics or a mapping"),
        ({"command_filters": "abc"}, "command_filters", "list of filters"),
        ({"excitation": "abc"}, "excitation", "1-D array of volts"),
        ({"axis": {"mass": 1.0}}, "axis", "unknown key"),
        ({"axis": {"M": -1.0}}, "axis", "Axis.M"),
        ({"friction": 1.0}, "friction", "friction model"),
        ({"friction": {"model": "glue"}}, "friction['model']", "lugre"),
        ({"trajectory": 5}, "trajectory", "1-D trajectory"),
        ({"trajectory": CIRCLE}, "trajectory", "1-D trajectory"),
        ({"sensor": "ideal"}, "sensor", "Sensor or a mapping"),
        ({"disturbance": [0.1]}, "disturbance", "Disturbance or a mapping"),
        ({"integrator": "dp5"}, "integrator", "Integrator or a mapping"),
        ({"nominal_axis": 2}, "nominal_axis", "Axis"),
        ({"nominal_friction": "lugre"}, "nominal_friction", "friction model"),
        ({"initial_state": 0.0}, "initial_state", "3 finite numbers"),
        ({"metadata": "x"}, "metadata", "a dict"),
        ({"progress": 3}, "progress", "function"),
    ],
)
def test_simulate_names_the_bad_argument(kwargs, named, accepts):
    with pytest.raises(ParameterError) as err:
        sg.simulate(PID(), **SHORT, **kwargs)
    text = str(err.value)
    assert text.startswith("simulate: ") and named in text and accepts in text


@pytest.mark.parametrize("axis", ["abc", 3, 1.0, [1.0], sg.LuGre()])
def test_a_wrong_axis_type_is_a_value_error_naming_axis(axis):
    """``simulate(axis=<wrong type>)`` never returns: a ValueError (ParameterError)
    naming ``axis`` and the type it takes, open loop too."""
    with pytest.raises(ValueError, match=r"^simulate: axis must be an Axis or a mapping"):
        sg.simulate(PID(), **SHORT, axis=axis)
    force = (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match=r"^simulate: axis must be an Axis"):
        sg.simulate(open_loop_force=force, **SHORT, axis=axis)
    with pytest.raises(ValueError, match=r"^simulate_gantry: axes\[1\] must be an Axis"):
        sg.simulate_gantry((PID(), PID()), CIRCLE, **SHORT, axes=(None, axis))


def test_simulate_controller_and_open_loop_force_are_checked():
    with pytest.raises(ParameterError, match="controller must be a Controller"):
        sg.simulate("pid", **SHORT)
    with pytest.raises(ParameterError, match="open_loop_force must be"):
        sg.simulate(open_loop_force=("a", "b"), **SHORT)


def test_a_mapping_is_its_parameter_set():
    by_dict = sg.simulate(
        PID(), **SHORT, axis={"M": 1.2}, friction={"model": "lugre", "Fc": 1.5, "Fs": 2.0}
    )
    by_object = sg.simulate(PID(), **SHORT, axis=sg.Axis(M=1.2), friction=sg.LuGre(Fc=1.5, Fs=2.0))
    assert by_dict.success
    np.testing.assert_array_equal(by_dict["position"], by_object["position"])
    assert by_dict.params["axis"]["M"] == 1.2


@pytest.mark.parametrize(
    ("args", "kwargs", "named"),
    [
        (((PID(),), CIRCLE), {}, "controllers"),
        ((PID(), CIRCLE), {}, "controllers"),
        (((PID(), "smc"), CIRCLE), {}, "controllers[1]"),
        (((PID(), PID()), sg.Sine()), {}, "trajectory must be a 2-D path"),
        (((PID(), PID()), None), {}, "trajectory"),
        (((PID(), PID()), CIRCLE), {"axes": sg.Axis()}, "axes must be a pair"),
        (((PID(), PID()), CIRCLE), {"axes": (sg.Axis(), 3)}, "axes[1]"),
        (((PID(), PID()), CIRCLE), {"frictions": (1.0, None)}, "frictions[0]"),
        (((PID(), PID()), CIRCLE), {"sensors": "ideal"}, "sensors"),
        (((PID(), PID()), CIRCLE), {"coupling": 0.1}, "coupling"),
        (((PID(), PID()), CIRCLE), {"initial_states": (0.0, 0.0)}, "initial_states[0]"),
    ],
)
def test_simulate_gantry_names_the_bad_argument(args, kwargs, named):
    with pytest.raises(ParameterError) as err:
        sg.simulate_gantry(*args, **SHORT, **kwargs)
    assert str(err.value).startswith("simulate_gantry: ") and named in str(err.value)


def test_simulate_gantry_takes_mappings():
    g = sg.simulate_gantry((PID(), PID()), CIRCLE, **SHORT, axes=({"M": 1.1}, None))
    assert g.success and g.x.params["axis"]["M"] == 1.1
    assert g.y.params["axis"] == y_axis().model_dump(mode="json")  # None: the default


@pytest.mark.parametrize(
    ("runs", "named"),
    [
        ({"controller": PID()}, "runs must be a list"),
        ([PID()], "runs[0] must be a dict"),
        ([{"controller": PID(), "axis": 3}], "runs[0].axis"),
        ([{"controller": None}], "runs[0].controller"),
        ([{"controller": PID(), "trajectory": "sine"}], "runs[0].trajectory"),
    ],
)
def test_simulate_batch_names_the_bad_argument(runs, named):
    with pytest.raises(ParameterError) as err:
        sg.simulate_batch(runs)
    assert str(err.value).startswith("simulate_batch: ") and named in str(err.value)


def test_simulate_open_loop_names_the_bad_argument():
    from servogantry.identification.experiments import simulate_open_loop

    u = np.zeros(20)
    for kwargs, named in [
        ({"axis": 1.0}, "axis"),
        ({"friction": "lugre"}, "friction"),
        ({"sensor": 0}, "sensor"),
        ({"axis": None}, "axis is required"),
    ]:
        args = {"axis": sg.Axis(), "friction": sg.LuGre(), **kwargs}
        with pytest.raises(ParameterError, match="simulate_open_loop: ") as err:
            simulate_open_loop(u, 1e-4, **args)
        assert named in str(err.value)
    with pytest.raises(ParameterError, match="command must be"):
        simulate_open_loop("abc", 1e-4, sg.Axis(), sg.LuGre())
    assert simulate_open_loop(u, 1e-4, {"M": 2.0}, {"model": "coulomb_viscous"}).success


# random values of any type, for every argument: ParameterError or a result, nothing else
ANY = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True, min_value=None, max_value=None).filter(
        lambda x: not (1e-4 <= abs(x) < 1e9)  # no long runs from a large duration
    ),
    st.text(max_size=5),
    st.lists(st.floats(-1, 1), max_size=4),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.dictionaries(
        st.sampled_from(["M", "C", "Fc", "model", "x", "seed"]),
        st.one_of(st.floats(-2, 2), st.text(max_size=3)),
        max_size=3,
    ),
    st.sampled_from([PID(), sg.Sine(), CIRCLE, sg.Axis(), sg.LuGre(), sg.Sensor(), object()]),
)
SIMULATE_ARGS = [
    "controller", "trajectory", "duration", "Ts", "axis", "friction", "sensor", "disturbance",
    "integrator", "nominal_axis", "nominal_friction", "open_loop_force", "initial_state",
    "position_limit", "command_limit", "progress", "metadata",
]  # fmt: skip
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _ok_or_parameter_error(call):
    with contextlib.suppress(ParameterError):
        call()


@FUZZ
@given(name=st.sampled_from(SIMULATE_ARGS), value=ANY)
def test_simulate_random_argument_types(name, value):
    kwargs = {"controller": PID(), **SHORT, name: value}
    _ok_or_parameter_error(lambda: sg.simulate(**kwargs))


GANTRY_ARGS = [
    "controllers", "trajectory", "axes", "frictions", "sensors", "disturbances",
    "nominal_axes", "nominal_frictions", "coupling", "integrator", "initial_states",
    "position_limit", "metadata",
]  # fmt: skip


@FUZZ
@given(name=st.sampled_from(GANTRY_ARGS), value=ANY, pair=st.booleans())
def test_simulate_gantry_random_argument_types(name, value, pair):
    kwargs = {"controllers": (PID(), PID()), "trajectory": CIRCLE, **SHORT}
    kwargs[name] = (value, value) if pair else value
    _ok_or_parameter_error(lambda: sg.simulate_gantry(**kwargs))


@FUZZ
@given(name=st.sampled_from(sorted(sg.simulation.batch.RUN_KEYS)), value=ANY)
def test_simulate_batch_random_argument_types(name, value):
    run = {"controller": PID(), **SHORT, name: value}
    _ok_or_parameter_error(lambda: sg.simulate_batch([run]))


# open-loop runs: no disturbance and no position limit unless asked for


def test_open_loop_force_defaults_to_no_disturbance_and_no_position_limit():
    axis = sg.Axis(K=0.0)
    t = np.array([0.0, 1.0])
    push = (t, np.array([20.0, 20.0]))  # 20 N against 1 N of friction: about 2.4 m in 0.5 s
    run = sg.simulate(open_loop_force=push, duration=0.5, axis=axis)
    assert run.success, run.message
    assert abs(run["position"][-1]) > 1.0  # beyond the closed-loop default of 1 m
    assert not np.any(run["disturbance"])
    assert run.params["disturbance"] == sg.Disturbance.none().model_dump(mode="json")
    assert run.params["position_limit"] is None
    # asked for explicitly, both are there
    guarded = sg.simulate(
        open_loop_force=push, duration=0.5, axis=axis, position_limit=1.0,
        disturbance=sg.Disturbance(),
    )  # fmt: skip
    assert guarded.status == Status.POSITION_LIMIT
    assert np.any(guarded["disturbance"])


def test_position_limit_stop_says_what_happened():
    run = sg.simulate(PID(), duration=0.5, position_limit=1e-4)  # the 1 mm sine leaves 0.1 mm
    assert run.status == Status.POSITION_LIMIT
    assert run.message.startswith("position limit 0.0001 m reached at t = ")
    assert "diverged" not in run.message
    assert float(run.message.split("t = ")[1].split(" s")[0]) == pytest.approx(
        run.time[-1] + 1e-4, rel=1e-3
    )
    assert sg.simulate(PID(), duration=1e-3).params["position_limit"] == 1.0  # closed loop: 1 m
