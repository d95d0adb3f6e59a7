"""Segment paths: contour error and reversals (paths/segment_path.py).

References: points placed at a known distance from the path (offset along
the normal, the distance then known exactly), the generic sampled
reversal search, the move start times and the fillet corners of stars
and squares.
"""

from __future__ import annotations

import numpy as np
import pytest
from path_offsets import OFFSETS, _normal_offset

from servogantry.simulation.paths import Trajectory2D, square, star


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(star(5e-3, 2e-3, 5, 0.02), id="star-polyline"),
        pytest.param(square(4e-3, 0.01), id="square-sharp"),
        pytest.param(square(4e-3, 0.01, corner_radius=1e-3), id="square-round-arcs"),
        pytest.param(square(4e-3, 0.01, corner_radius=1e-3, direction="cw"), id="round-cw"),
    ],
)
def test_segment_path_contour_error_is_the_normal_offset(path):
    t = np.arange(0.0, path.natural_duration, 1e-3)
    ref = path.sample(t)
    # zero on the path itself (rounding at the mm scale)
    assert np.max(path.contour_error(ref[:, :, 0])) < 4e-18
    # moving samples at least 0.1 mm from every vertex (clear of the corners, where an
    # offset towards the inside comes nearer the neighbouring side)
    moving = np.hypot(*ref[:, :, 1].T) > 1e-3 * path.feed
    far = (
        np.min(np.hypot(*(ref[:, None, :, 0] - path.vertices[None]).transpose(2, 0, 1)), axis=1)
        > 1e-4
    )
    keep = moving & far
    assert np.count_nonzero(keep) > 0.5 * t.size
    for d in OFFSETS:
        got = path.contour_error(_normal_offset(ref[keep], d))
        # exact distance to lines and arcs; rounding of the offset point at the mm scale
        np.testing.assert_allclose(got, abs(d), rtol=0, atol=4e-18)


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(star(5e-3, 2e-3, 5, 0.02, dwell=0.01), id="star"),
        pytest.param(square(4e-3, 0.01), id="square-sharp"),
        pytest.param(square(4e-3, 0.01, corner_radius=1e-3), id="square-round"),
    ],
)
def test_segment_path_reversals_from_geometry_agree_with_the_sampled_search(path):
    t = np.arange(0.0, path.natural_duration + 0.01, 1e-4)
    exact = path.reversal_times(t)
    sampled = Trajectory2D.reversal_times(path, t)
    # the sampled search puts a restart from rest where |v| leaves its 1e-9 zero band:
    # v = j tau^2 / 2 reaches 1e-9 feed after sqrt(2e-9 feed / j) ~ 3e-6 s; crossings
    # on arcs are roots (1e-13 s)
    np.testing.assert_allclose(sampled, exact, rtol=0, atol=5e-6)
    assert np.all(sampled >= exact - 1e-12)  # never before the restart


def test_star_and_square_reversals_are_where_an_axis_starts_back():
    st = star(5e-3, 2e-3, 5, 0.02, dwell=0.01)
    t = np.arange(0.0, st.natural_duration + 0.01, 1e-4)
    times = st.reversal_times(t)
    starts = st.move_times[:, 0]
    # every reversal is the start of a move (after the dwell at a tip or notch)
    assert np.all(np.min(np.abs(times[:, None] - starts[None]), axis=1) == 0.0)
    sq = square(4e-3, 0.01)
    # x goes +, 0, -, 0 and y 0, +, 0, -: x reverses when side 3 starts, y when side 4 does
    np.testing.assert_array_equal(sq.reversal_times(t), sq.move_times[2:, 0])
    # the rounded square reverses at the start of the 2nd, 3rd and 4th fillets: x at
    # (2e-3, 1e-3), y at (-1e-3, 2e-3), x at (-2e-3, -1e-3) (the 1st is before the start)
    rs = square(4e-3, 0.01, corner_radius=1e-3)
    where = rs.sample(rs.reversal_times(np.arange(0.0, rs.natural_duration, 1e-4)))[:, :, 0]
    # brentq on s(t) to xtol 1e-14 s at 10 mm/s: 1e-16 m, plus mm-scale rounding
    corners = [[2e-3, 1e-3], [-1e-3, 2e-3], [-2e-3, -1e-3]]
    np.testing.assert_allclose(where, corners, rtol=0, atol=1e-15)
