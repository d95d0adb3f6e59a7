"""Distances to segments, arcs and polylines (paths/distance.py).

References: points placed at a known distance from an arc (offset along
the radius, the distance then known exactly), 3-4-5 triangles from a
segment's end points, brute-force nearest-segment search and densely
sampled arcs.
"""

from __future__ import annotations

import numpy as np
import pytest
from path_offsets import OFFSETS

from servogantry.simulation.paths.distance import (
    nearest_on_polyline,
    point_arc_distance,
    point_polyline_distance,
    point_segment_distance,
)

RNG_SEED = 20240611


@pytest.mark.parametrize("sweep", [2.0, -2.0, 2 * np.pi])
def test_arc_distance_is_the_radial_offset_inside_and_the_end_point_outside(sweep):
    center, R, phi0 = np.array([1e-3, -2e-3]), 1.5e-3, 0.3
    rng = np.random.default_rng(RNG_SEED)
    phi = phi0 + np.sign(sweep) * rng.uniform(0.0, abs(sweep), 500)
    radial = np.column_stack([np.cos(phi), np.sin(phi)])
    for d in (0.0, *OFFSETS):
        got = point_arc_distance(center + (R + d) * radial, center, R, phi0, sweep)
        # exact formula | |p - c| - R |: rounding at the mm scale
        np.testing.assert_allclose(got, abs(d), rtol=0, atol=2e-18)
    # anywhere in the plane: against a dense sampling of the arc (2e5 chords, whose sagitta
    # R (sweep / 2e5)^2 / 8 <= 1.9e-13 m bounds the reference's own error)
    dense = phi0 + np.linspace(0.0, sweep, 200_001)
    arc = center + R * np.column_stack([np.cos(dense), np.sin(dense)])
    points = center + rng.uniform(-3e-3, 3e-3, (200, 2))
    reference = point_polyline_distance(points, arc)
    got = point_arc_distance(points, center, R, phi0, sweep)
    sagitta = R * (sweep / 2e5) ** 2 / 8
    np.testing.assert_allclose(got, reference, rtol=0, atol=1.01 * sagitta + 1e-18)


def test_segment_distance_projection_and_end_cases():
    a, b = np.array([0.0, 0.0]), np.array([4e-3, 0.0])
    points = np.array([[2e-3, 1e-3], [-3e-3, 4e-3], [7e-3, -4e-3], [1e-3, 0.0]])
    # 3-4-5 triangles from the end points; perpendicular inside; zero on the segment
    np.testing.assert_allclose(
        point_segment_distance(points, a, b), [1e-3, 5e-3, 5e-3, 0.0], rtol=1e-15, atol=0
    )
    # broadcasting: points (n, 1, 2) against segments (m, 2) -> (n, m); a zero-length segment
    starts = np.array([[0.0, 0.0], [1e-3, 1e-3]])
    ends = np.array([[4e-3, 0.0], [1e-3, 1e-3]])
    got = point_segment_distance(points[:, None, :], starts, ends)
    assert got.shape == (4, 2)
    np.testing.assert_allclose(got[:, 1], np.hypot(*(points - [1e-3, 1e-3]).T), rtol=1e-15)


def test_nearest_on_polyline_matches_brute_force():
    rng = np.random.default_rng(RNG_SEED)
    # a wiggly open polyline of 400 segments (k-d tree path) and points near and far
    s = np.linspace(0.0, 1.0, 401)
    vertices = np.column_stack([s * 1e-2, 1e-3 * np.sin(40 * s) + 1e-5 * rng.normal(size=s.size)])
    points = np.concatenate(
        [
            vertices[rng.integers(0, 401, 300)] + rng.normal(0.0, 2e-5, (300, 2)),
            rng.uniform(-5e-3, 1.5e-2, (300, 2)),
        ]
    )
    dist, seg, frac = nearest_on_polyline(points, vertices)
    brute = point_segment_distance(points[:, None, :], vertices[:-1], vertices[1:])
    # the same arithmetic on the same nearest segment: identical, not just close
    np.testing.assert_array_equal(dist, brute.min(axis=1))
    foot = vertices[seg] + frac[:, None] * (vertices[seg + 1] - vertices[seg])
    # the foot point reproduces the distance: rounding of 1e-2 m coordinates (ulp 1.7e-18 m)
    np.testing.assert_allclose(np.hypot(*(points - foot).T), dist, rtol=0, atol=4e-18)
