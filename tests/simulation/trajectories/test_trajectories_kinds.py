"""Every reference kind: sample times, field limits, the registry.

:func:`check_sample_times` (trajectories/base.py) guards the 1-D and the
2-D kinds alike; every kind's field limits name the field, the value and
the range; the 1-D kinds round-trip through YAML by ``TRAJECTORIES``.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from servogantry.models.base import ParameterError
from servogantry.simulation.paths import (
    Circle,
    CsvPath,
    Lissajous,
    SegmentPath,
    square,
    star,
)
from servogantry.simulation.trajectories import (
    TRAJECTORIES,
    Chirp,
    CsvTrajectory,
    MultiSine,
    check_sample_times,
)

# --- sample times and limits ------------------------------------------------------------------


@pytest.fixture
def every_new_reference(sine_csv):
    return [
        MultiSine(),
        Chirp(),
        CsvTrajectory(path=str(sine_csv)),
        Circle(),
        Lissajous(),
        SegmentPath(),
        CsvPath(path=str(sine_csv)),
    ]


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        pytest.param([[0.0, 1.0]], "must be 1-D", id="2-D"),
        pytest.param([0.0, np.nan, 1.0], "t[1] = nan", id="nan"),
        pytest.param([0.0, np.inf], "t[1] = inf", id="inf"),
        pytest.param([0.0, 0.2, 0.1], "t[2] = 0.1 < t[1] = 0.2", id="decreasing"),
        pytest.param(["a", "b"], "array of numbers", id="text"),
    ],
)
def test_bad_sample_times_are_rejected_by_every_new_kind(every_new_reference, t, expected):
    for ref in every_new_reference:
        with pytest.raises(ParameterError, match=type(ref).__name__) as err:
            ref.sample(t)
        assert expected in str(err.value)
    # repeated instants and a scalar are fine
    assert check_sample_times([0.0, 0.0, 1.0]).shape == (3,)
    assert check_sample_times(0.5).shape == (1,)


@pytest.mark.parametrize(
    ("build", "expected"),
    [
        pytest.param(
            lambda: Circle(radius=0.0),
            ["Circle.radius = 0.0", "greater than 0"],
            id="circle-radius",
        ),
        pytest.param(lambda: Circle(frequency=-1.0), ["Circle.frequency = -1.0"], id="circle-f"),
        pytest.param(
            lambda: Circle(direction="left"),
            ["Circle.direction", "'ccw'", "'cw'"],
            id="circle-direction",
        ),
        pytest.param(
            lambda: Lissajous(a=0),
            ["Lissajous.a = 0", "greater than or equal to 1"],
            id="lissajous-ratio",
        ),
        pytest.param(lambda: SegmentPath(feed=0.0), ["SegmentPath.feed = 0.0"], id="feed"),
        pytest.param(lambda: SegmentPath(a_max=-1.0), ["SegmentPath.a_max = -1.0"], id="a_max"),
        pytest.param(lambda: SegmentPath(j_max=0.0), ["SegmentPath.j_max = 0.0"], id="j_max"),
        pytest.param(lambda: SegmentPath(segments=()), ["at least one segment"], id="empty"),
        pytest.param(
            lambda: SegmentPath(segments=[{"type": "line", "end": [0.0, 0.0]}]),
            ["segments[0]", "ends where it starts"],
            id="zero-line",
        ),
        pytest.param(
            lambda: SegmentPath(segments=[{"type": "arc", "center": [0.0, 0.0], "sweep": 1.0}]),
            ["segments[0]", "radius 0"],
            id="zero-radius",
        ),
        pytest.param(
            lambda: SegmentPath(segments=[{"type": "arc", "center": [1.0, 0.0], "sweep": 7.0}]),
            ["sweep = 7.0", "2 pi"],
            id="sweep",
        ),
        pytest.param(
            lambda: SegmentPath(segments=[{"type": "spline", "end": [1.0, 0.0]}]),
            ["segments.0", "'spline'", "'line'", "'arc'"],
            id="segment-type",
        ),
        pytest.param(lambda: square(0.0, 0.01), ["square: side = 0.0"], id="square-side"),
        pytest.param(
            lambda: square(4e-3, 0.01, 3e-3),
            ["corner_radius = 0.003", "side / 2"],
            id="square-radius",
        ),
        pytest.param(lambda: square(4e-3, -0.01), ["SegmentPath.feed = -0.01"], id="square-feed"),
        pytest.param(
            lambda: star(2e-3, 3e-3, 5, 0.01), ["star: inner_radius = 0.003"], id="star-radii"
        ),
        pytest.param(lambda: star(3e-3, 1e-3, 2, 0.01), ["star: points = 2", ">= 3"], id="tips"),
        pytest.param(
            lambda: MultiSine(amplitudes=(1e-3, 1e-3), frequencies=(1.0,)),
            ["MultiSine", "needs 2 entries"],
            id="multisine-lengths",
        ),
        pytest.param(
            lambda: MultiSine(amplitudes=(-1e-3,), frequencies=(1.0,)),
            ["amplitudes[0] = -0.001", ">= 0"],
            id="multisine-amplitude",
        ),
        pytest.param(
            lambda: Chirp(method="logarithmic", f0=0.0),
            ["f0 = 0.0", "logarithmic"],
            id="chirp-log-f0",
        ),
        pytest.param(
            lambda: Chirp(sweep_duration=0.0), ["Chirp.sweep_duration = 0.0"], id="chirp-duration"
        ),
    ],
)
def test_invalid_limits_name_field_value_and_range(build, expected):
    with pytest.raises(ParameterError) as err:
        build()
    message = " ".join(str(err.value).split())
    for part in expected:
        assert part in message, message


# --- registry ---------------------------------------------------------------------------------


def test_new_1d_kinds_round_trip_and_are_registered(sine_csv):
    refs = [
        MultiSine(phases=(0.1, 0.2)),
        Chirp(method="logarithmic"),
        CsvTrajectory(path=str(sine_csv), column="y", lam=1e-9),
    ]
    for ref in refs:
        assert TRAJECTORIES[ref.kind] is type(ref)
        text = yaml.safe_dump({"kind": ref.kind, **ref.model_dump(mode="json")})
        data = yaml.safe_load(text)
        assert TRAJECTORIES[data.pop("kind")](**data) == ref
