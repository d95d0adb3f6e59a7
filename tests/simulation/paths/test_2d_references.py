"""2-D references: derivatives, round trips, segment paths.

Independent references: the closed-form duration of a jerk-limited
rest-to-rest move, the segment data for the arc length at the joins, and
central finite differences of each reference's own positions for its
velocity and acceleration (two formulations of one quantity).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from reference_helpers import _central_differences

from servogantry.simulation.paths import (
    TRAJECTORIES_2D,
    ArcSegment,
    Circle,
    CsvPath,
    LineSegment,
    Lissajous,
    SegmentPath,
    Trajectory2D,
    square,
    star,
)

# --- 2-D: derivatives, round trips, registry --------------------------------------------------


def _two_d_references(csv_path):
    return [
        pytest.param(Circle(radius=2e-3, frequency=0.5, phase=0.4, direction="cw"), id="circle"),
        pytest.param(Lissajous(), id="lissajous"),
        pytest.param(Lissajous(a=3, b=2, delta=0.5, center=(1e-3, -1e-3)), id="lissajous-3-2"),
        pytest.param(square(4e-3, 0.01), id="square-sharp"),
        pytest.param(square(4e-3, 0.01, corner_radius=1e-3, direction="cw"), id="square-round"),
        pytest.param(star(5e-3, 2e-3, 5, 0.02, a_max=0.5), id="star"),
        pytest.param(
            SegmentPath(
                start=(0.0, 0.0),
                segments=[
                    {"type": "line", "end": [2e-3, 0.0]},
                    {"type": "arc", "center": [2e-3, 1e-3], "sweep": np.pi},
                    {"type": "arc", "center": [2e-3, 3e-3], "sweep": -1.5 * np.pi},
                ],
                feed=0.01,
                start_time=0.05,
                dwell=0.02,
            ),
            id="path-s-curve",
        ),
    ]


def _join_arc_lengths(path: SegmentPath) -> np.ndarray:
    """Arc length at every segment join, from the segment data (independent of paths.py)."""
    here, lengths = np.array(path.start), []
    for seg in path.segments:
        if seg.type == "line":
            lengths.append(np.hypot(*(np.array(seg.end) - here)))
            here = np.array(seg.end)
        else:
            radius = np.hypot(*(here - np.array(seg.center)))
            lengths.append(radius * abs(seg.sweep))
            phi = np.arctan2(*(here - np.array(seg.center))[::-1]) + seg.sweep
            here = np.array(seg.center) + radius * np.array([np.cos(phi), np.sin(phi)])
    return np.cumsum(lengths)


@pytest.mark.parametrize("ref", _two_d_references(None))
def test_2d_velocity_and_acceleration_are_derivatives_of_the_position(ref):
    t = np.linspace(0.0, min(ref.natural_duration, 3.0), 1501)
    h = 1e-6
    out = ref.sample(t)
    assert out.shape == (t.size, 2, 3) and out.dtype == np.float64
    v_fd = _central_differences(lambda s: ref.sample(s)[:, :, 0], t, h)
    a_fd = _central_differences(lambda s: ref.sample(s)[:, :, 1], t, h)
    smooth = np.ones(t.size, dtype=bool)
    j_max = 0.0
    if isinstance(ref, SegmentPath):
        # the curvature steps at a join (line to arc): a central difference across it is off
        # by up to half the step in acceleration, so samples within 2h of a join are left out
        before, after = ref.arc_length(t - 2 * h)[:, 0], ref.arc_length(t + 2 * h)[:, 0]
        for s_join in _join_arc_lengths(ref):
            smooth &= ~((before < s_join) & (s_join < after))
        j_max = ref.j_max
    # smooth parts: truncation h^2/6 |x'''| <= 1e-12 * 50 ~ 1e-11 m/s; rounding
    # eps |x| / h ~ 1e-15 m/s
    np.testing.assert_allclose(out[smooth, :, 1], v_fd[smooth], rtol=0, atol=1e-10)
    # a ruckig jerk step dj inside [t - h, t + h] leaves dj h / 4 <= j_max h / 2 in the
    # acceleration (the jerk also turns with the tangent at a stop); analytic refs: ~1e-11
    np.testing.assert_allclose(out[smooth, :, 2], a_fd[smooth], rtol=0, atol=0.6 * j_max * h + 1e-9)
    assert np.count_nonzero(smooth) > 0.95 * t.size


def test_every_2d_kind_round_trips_through_model_dump_and_yaml(sine_csv):
    refs = [p.values[0] for p in _two_d_references(None)] + [CsvPath(path=str(sine_csv))]
    assert {type(r) for r in refs} == set(TRAJECTORIES_2D.values())
    for ref in refs:
        kind = type(ref)
        assert kind(**ref.model_dump()) == ref
        text = yaml.safe_dump({"kind": ref.kind, **ref.model_dump(mode="json")})
        data = yaml.safe_load(text)
        assert TRAJECTORIES_2D[data.pop("kind")](**data) == ref, text
        t = np.linspace(0.0, 1.0, 7)
        assert np.array_equal(kind(**ref.model_dump()).sample(t), ref.sample(t))


def test_2d_kinds_accept_yaml_mappings():
    text = """
    - {kind: circle, radius: 2.0e-3, frequency: 0.5}
    - {kind: lissajous, amplitude_x: 1.0e-3, a: 1, b: 2}
    - kind: path
      start: [0, 0]
      segments:
        - {type: line, end: [4.0e-3, 0]}
        - {type: arc, center: [4.0e-3, 1.0e-3], sweep: 3.141592653589793}
        - {type: line, end: [0, 2.0e-3]}
      feed: 0.01
    """
    built = []
    for item in yaml.safe_load(text):
        built.append(TRAJECTORIES_2D[item.pop("kind")](**item))
    assert built[0] == Circle()
    assert built[1].amplitude_x == 1e-3 and (built[1].a, built[1].b) == (1, 2)
    path = built[2]
    assert isinstance(path.segments[1], ArcSegment) and isinstance(path.segments[0], LineSegment)
    # the arc ends where the second line starts: (4e-3, 2e-3), up to rounding of cos(pi)
    np.testing.assert_allclose(path.vertices[2], [4e-3, 2e-3], rtol=0, atol=1e-18)
    # line, half turn, line back: every join is tangent, so one move without stops
    assert path.move_times.shape == (1, 2)


# --- 2-D: ruckig segment paths ----------------------------------------------------------------


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(square(4e-3, 0.01), id="square-sharp"),
        pytest.param(square(4e-3, 0.01, corner_radius=1e-3), id="square-round"),
        pytest.param(star(5e-3, 2e-3, 5, 0.02, a_max=0.5, j_max=20.0), id="star"),
        pytest.param(square(20e-3, 0.05, a_max=0.5, j_max=10.0, dwell=0.01), id="square-a-max"),
    ],
)
def test_segment_path_respects_feed_acceleration_and_jerk(path):
    dt = 1e-4
    t = np.arange(0.0, path.natural_duration + 0.05, dt)
    law = path.arc_length(t)
    s, sd, sdd = law.T
    # ruckig meets its limits up to its own rounding (~1e-12 relative): 1e-9 margin
    assert np.all(sd >= -1e-12) and np.max(sd) <= path.feed * (1 + 1e-9)
    assert np.max(np.abs(sdd)) <= path.a_max * (1 + 1e-9)
    # piecewise-constant jerk: the difference quotient of s'' is a mean of the jerk, <= j_max
    assert np.max(np.abs(np.diff(sdd)) / dt) <= path.j_max * (1 + 1e-9)
    assert np.all(np.diff(s) >= 0) and s[-1] == pytest.approx(path.length, rel=1e-14)
    # the axis signals follow the law: |v| = s', a . tangent = s''
    ref = path.sample(t)
    speed = np.hypot(*ref[:, :, 1].T)
    np.testing.assert_allclose(speed, sd, rtol=1e-12, atol=1e-16)  # rounding of p_s s'
    moving = sd > 1e-6 * path.feed
    tangent = ref[moving, :, 1] / sd[moving, None]
    np.testing.assert_allclose(
        np.sum(ref[moving, :, 2] * tangent, axis=1), sdd[moving], rtol=0, atol=1e-9 * path.a_max
    )


def test_segment_path_limits_are_reached_on_long_moves():
    path = square(20e-3, 0.05, a_max=0.5, j_max=10.0)
    sd, sdd = path.arc_length(np.arange(0.0, path.natural_duration, 1e-4))[:, 1:].T
    # 20 mm sides are long enough for both the feed and a_max (v >= a^2 / j = 0.025 m/s)
    assert np.max(sd) == pytest.approx(0.05, rel=1e-9)
    assert np.max(np.abs(sdd)) == pytest.approx(0.5, rel=1e-9)


def test_segment_path_move_duration_matches_the_closed_form():
    # feed below a_max^2 / j_max: the acceleration phase is two jerk ramps of sqrt(v / j) each,
    # so a rest-to-rest move of length L takes L / v + 2 sqrt(v / j) (independent of a_max)
    path = square(4e-3, 0.01, a_max=1.0, j_max=50.0)
    durations = np.diff(path.move_times, axis=1)[:, 0]
    expected = 4e-3 / 0.01 + 2 * np.sqrt(0.01 / 50.0)
    np.testing.assert_allclose(durations, expected, rtol=1e-12)  # ruckig's time rounding
    # and with a_max reached: L / v + v / a + a / j
    long = square(20e-3, 0.05, a_max=0.5, j_max=10.0)
    np.testing.assert_allclose(
        np.diff(long.move_times, axis=1)[:, 0], 20e-3 / 0.05 + 0.05 / 0.5 + 0.5 / 10.0, rtol=1e-12
    )


@pytest.mark.parametrize("dwell", [0.0, 0.03])
def test_segment_path_stops_at_every_sharp_corner_and_reaches_every_vertex(dwell):
    path = star(5e-3, 2e-3, 5, 0.02, dwell=dwell, start_time=0.1)
    vertices = path.vertices
    moves = path.move_times
    assert moves.shape == (10, 2)  # one move per side: every vertex is a sharp corner
    assert moves[0, 0] == 0.1
    np.testing.assert_allclose(moves[1:, 0] - moves[:-1, 1], dwell, atol=1e-15)
    arrive = path.sample(moves[:, 1])
    depart = path.sample(moves[:, 0])
    # exactly at the vertices and at rest (velocity and acceleration 0 up to ruckig rounding)
    assert np.array_equal(arrive[:, :, 0], vertices[1:])
    assert np.array_equal(depart[:, :, 0], vertices[:-1])
    np.testing.assert_allclose(arrive[:, :, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(depart[:, :, 1:], 0.0, atol=1e-15)
    # at rest before the start, during each dwell and after the end
    rest = path.sample([0.0, 0.05, moves[3, 1] + 0.5 * dwell, moves[-1, 1] + 1.0])
    assert np.all(rest[:, :, 1:] == 0.0)
    assert path.natural_duration == moves[-1, 1]


def test_rounded_square_runs_through_its_tangent_joins():
    path = square(4e-3, 0.01, corner_radius=1e-3)
    assert path.move_times.shape == (1, 2)  # no sharp corner: one move
    t = np.arange(0.0, path.natural_duration, 1e-4)
    ref = path.sample(t)
    sd = path.arc_length(t)[:, 1]
    assert np.all(sd[1:] > 0)  # never stops between the ends
    # it passes every segment end: the sampled points come within one sample's travel
    for vertex in path.vertices:
        assert np.min(np.hypot(*(ref[:, :, 0] - vertex).T)) <= 0.5 * path.feed * 1e-4
    # and stays on the path: the reference's own contour error is rounding only
    assert np.max(path.contour_error(ref[:, :, 0])) < 1e-17
    # the arcs are exact: radius 1 mm about each corner centre on the arc samples
    centre = np.array([1e-3, -1e-3])  # first (bottom-right) fillet of the 4 mm square
    on_arc = (ref[:, 0, 0] > 1e-3) & (ref[:, 1, 0] < -1e-3)
    np.testing.assert_allclose(np.hypot(*(ref[on_arc, :, 0] - centre).T), 1e-3, rtol=1e-15)


def test_builders_geometry_and_directions():
    sharp = square(4e-3, 0.01, center=(1e-3, 2e-3))
    np.testing.assert_allclose(
        sharp.vertices, [[-1e-3, 0], [3e-3, 0], [3e-3, 4e-3], [-1e-3, 4e-3], [-1e-3, 0]], atol=1e-18
    )
    circle_like = square(4e-3, 0.01, corner_radius=2e-3)
    assert all(isinstance(s, ArcSegment) for s in circle_like.segments)
    assert circle_like.length == pytest.approx(2 * np.pi * 2e-3, rel=1e-15)
    ccw, cw = square(4e-3, 0.01, 1e-3), square(4e-3, 0.01, 1e-3, direction="cw")
    assert ccw.length == pytest.approx(cw.length, rel=1e-15)
    np.testing.assert_allclose(cw.vertices, ccw.vertices[::-1], atol=1e-18)
    st = star(5e-3, 2e-3, 5, 0.01)
    r = np.hypot(*st.vertices.T)
    np.testing.assert_allclose(r[::2], 5e-3, rtol=1e-15)
    np.testing.assert_allclose(r[1::2], 2e-3, rtol=1e-15)
    np.testing.assert_allclose(st.vertices[0], [0.0, 5e-3], atol=1e-18)  # first tip up


def test_natural_durations():
    assert Circle(frequency=0.5).natural_duration == 2.0
    assert Lissajous(frequency=0.5, a=2, b=4).natural_duration == 1.0
    assert Lissajous(frequency=0.5, a=3, b=2).natural_duration == 2.0
    assert Trajectory2D().natural_duration is None
    lis = Lissajous(a=3, b=2, delta=0.3)
    t = np.array([0.2, 0.2 + lis.natural_duration])
    np.testing.assert_allclose(lis.sample(t)[0], lis.sample(t)[1], atol=1e-15)  # periodic
