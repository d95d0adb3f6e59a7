"""Distances from points to segments, arcs and polylines.

The geometry of the contour error: the distance from an actual point to
the nearest point of a desired path, wherever along the path that lies.
Exact distances are given for line segments and circular arcs; sampled
curves use the nearest segment of a polyline (a k-d tree query with an
exact fallback). Every path's ``contour_error`` is built from these; the
run metrics are in :mod:`servogantry.simulation.contour`.

All lengths in metres, float64.
"""

from __future__ import annotations

import numpy as np

from servogantry.models.base import ParameterError

#: Polyline vertices queried per point before a brute-force fallback.
POLYLINE_NEIGHBOURS = 8
#: Point-segment pairs evaluated at once in brute-force distance searches.
_CHUNK_PAIRS = 2_000_000


def check_points(points, owner: str = "contour_error") -> np.ndarray:
    """Validate actual points: finite, shape (n, 2).

    Parameters
    ----------
    points : array_like, shape (n, 2) or (2,)
        Points ``(x, y)`` [m]; a single point may be given as shape (2,).
    owner : str
        Name used in the error message.

    Returns
    -------
    ndarray, shape (n, 2)
        ``points`` as float64.

    Raises
    ------
    ParameterError
        Not numeric, wrong shape or not finite (naming the row).
    """
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{owner}: points must be an array of numbers, shape (n, 2)") from None
    if arr.shape == (2,):
        arr = arr.reshape(1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ParameterError(f"{owner}: points have shape {arr.shape}: must be (n, 2) [m]")
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"{owner}: points[{i}] = {arr[i].tolist()}: must be finite")
    return arr


def _segment_distance_fraction(points, start, end) -> tuple[np.ndarray, np.ndarray]:
    """Distance and clamped fraction along ``start -> end`` of the foot point."""
    p = np.asarray(points, dtype=np.float64)
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    ab = b - a
    ap = p - a
    den = np.sum(ab * ab, axis=-1)
    num = np.sum(ap * ab, axis=-1)
    u = np.clip(num / np.where(den > 0.0, den, 1.0), 0.0, 1.0)  # foot point a + u (b - a)
    u = np.where(den > 0.0, u, 0.0)
    dx = ap[..., 0] - u * ab[..., 0]
    dy = ap[..., 1] - u * ab[..., 1]
    return np.hypot(dx, dy), u


def point_segment_distance(points, start, end) -> np.ndarray:
    """Distance from points to line segments (exact, broadcasting).

    Parameters
    ----------
    points : array_like, shape (..., 2)
        Points [m].
    start, end : array_like, shape (..., 2)
        Segment end points [m], broadcast against ``points`` (e.g. points
        (n, 1, 2) against segments (m, 2) gives (n, m)). A zero-length
        segment is its point.

    Returns
    -------
    ndarray, shape (...)
        Euclidean distance [m] to the nearest point of each segment.
    """
    return _segment_distance_fraction(points, start, end)[0]


def point_arc_distance(points, center, radius, start_angle, sweep) -> np.ndarray:
    """Distance from points to circular arcs (exact, broadcasting).

    The arc is ``center + radius (cos phi, sin phi)`` for ``phi`` from
    ``start_angle`` to ``start_angle + sweep``. A point whose polar angle
    about the centre lies in that range is ``| |p - c| - R |`` from it;
    any other point is nearest to one of the two end points.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        Points [m].
    center : array_like, shape (..., 2)
        Arc centres [m].
    radius : array_like, shape (...)
        Radii [m]; > 0.
    start_angle : array_like, shape (...)
        Polar angle of the arc's start about its centre [rad].
    sweep : array_like, shape (...)
        Signed swept angle [rad], counter-clockwise positive;
        ``0 < |sweep| <= 2 pi``.

    Returns
    -------
    ndarray, shape (...)
        Euclidean distance [m] to the nearest point of each arc.
    """
    p = np.asarray(points, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64)
    R = np.asarray(radius, dtype=np.float64)
    phi0 = np.asarray(start_angle, dtype=np.float64)
    sweep = np.asarray(sweep, dtype=np.float64)
    d = p - c
    r = np.hypot(d[..., 0], d[..., 1])
    angle = np.arctan2(d[..., 1], d[..., 0])
    # angle travelled from the start in the arc's own direction, in [0, 2 pi)
    travelled = np.mod((angle - phi0) * np.where(sweep < 0, -1.0, 1.0), 2.0 * np.pi)
    inside = travelled <= np.abs(sweep)
    phi1 = phi0 + sweep
    e0 = np.hypot(d[..., 0] - R * np.cos(phi0), d[..., 1] - R * np.sin(phi0))
    e1 = np.hypot(d[..., 0] - R * np.cos(phi1), d[..., 1] - R * np.sin(phi1))
    return np.where(inside, np.abs(r - R), np.minimum(e0, e1))


def _brute_force_polyline(points, a, b) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest segment of every point by checking all segments, in chunks."""
    n, m = points.shape[0], a.shape[0]
    dist = np.empty(n)
    seg = np.empty(n, dtype=np.int64)
    frac = np.empty(n)
    step = max(1, _CHUNK_PAIRS // max(m, 1))
    for i0 in range(0, n, step):
        p = points[i0 : i0 + step, None, :]
        d, u = _segment_distance_fraction(p, a[None], b[None])
        k = np.argmin(d, axis=1)
        rows = np.arange(k.size)
        dist[i0 : i0 + step] = d[rows, k]
        seg[i0 : i0 + step] = k
        frac[i0 : i0 + step] = u[rows, k]
    return dist, seg, frac


def nearest_on_polyline(points, vertices) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest segment of a polyline to each point (exact).

    Candidate segments are those next to the ``POLYLINE_NEIGHBOURS``
    nearest vertices (a k-d tree); a point is certified when every vertex
    within ``sqrt(d^2 + (l_max / 2)^2)`` of it was a candidate (``d`` the
    best distance found, ``l_max`` the longest segment), since any closer
    segment has an end point that near. Points not certified are checked
    against every segment. The result is the exact nearest-segment
    distance either way.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Points [m].
    vertices : array_like, shape (m + 1, 2)
        Polyline vertices in order [m]; m >= 1 segments (repeat the first
        vertex at the end for a closed curve).

    Returns
    -------
    distance : ndarray, shape (n,)
        Distance to the nearest segment [m].
    segment : ndarray of int, shape (n,)
        Index ``j`` of that segment, ``vertices[j] -> vertices[j + 1]``.
    fraction : ndarray, shape (n,)
        Position of the nearest point along it, in [0, 1].
    """
    from scipy.spatial import cKDTree

    points = check_points(points, "nearest_on_polyline")
    V = np.asarray(vertices, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 2 or V.shape[0] < 2:
        raise ParameterError(
            f"nearest_on_polyline: vertices have shape {V.shape}: must be (m + 1, 2), m >= 1"
        )
    a, b = V[:-1], V[1:]
    m = a.shape[0]
    k = min(POLYLINE_NEIGHBOURS, V.shape[0])
    if m <= 2 * POLYLINE_NEIGHBOURS or points.shape[0] == 0:
        return _brute_force_polyline(points, a, b)
    tree = cKDTree(V)
    near_d, near_i = tree.query(points, k=k)
    cand = np.clip(np.concatenate([near_i - 1, near_i], axis=1), 0, m - 1)  # (n, 2k)
    d, u = _segment_distance_fraction(points[:, None, :], a[cand], b[cand])
    best = np.argmin(d, axis=1)
    rows = np.arange(points.shape[0])
    dist, seg, frac = d[rows, best], cand[rows, best], u[rows, best]
    half = 0.5 * np.max(np.hypot(*(b - a).T))
    unsure = np.flatnonzero(near_d[:, -1] <= np.sqrt(dist**2 + half**2))
    if unsure.size:
        dist[unsure], seg[unsure], frac[unsure] = _brute_force_polyline(points[unsure], a, b)
    return dist, seg, frac


def point_polyline_distance(points, vertices) -> np.ndarray:
    """Distance from points to a polyline (nearest segment, exact).

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Points [m].
    vertices : array_like, shape (m + 1, 2)
        Polyline vertices in order [m]; m >= 1.

    Returns
    -------
    ndarray, shape (n,)
        Distance to the nearest segment [m].
    """
    return nearest_on_polyline(points, vertices)[0]
