"""Builders of common segment paths: squares and stars."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.simulation.paths.segment_path import SegmentPath
from servogantry.simulation.paths.segments import ArcSegment, LineSegment, _build_geometry


def _reverse_closed(start, segments) -> list:
    """The same closed path traversed the other way (same start point)."""
    points = [tuple(start)]
    geo = _build_geometry(tuple(start), tuple(segments))
    points += [tuple(map(float, e)) for e in geo.b]
    out = []
    for j in range(len(segments) - 1, -1, -1):
        seg = segments[j]
        if isinstance(seg, LineSegment):
            out.append(LineSegment(end=points[j]))
        else:
            out.append(ArcSegment(center=seg.center, sweep=-seg.sweep))
    return out


def _check(owner: str, name: str, value, ok: bool, rule: str) -> None:
    if not ok:
        raise ParameterError(f"{owner}: {name} = {value!r}: {rule}")


def square(
    side: float,
    feed: float,
    corner_radius: float = 0.0,
    *,
    center: tuple[float, float] = (0.0, 0.0),
    direction: Literal["ccw", "cw"] = "ccw",
    a_max: float = 1.0,
    j_max: float = 50.0,
    start_time: float = 0.0,
    dwell: float = 0.0,
) -> SegmentPath:
    """A square with sharp or rounded corners, as a SegmentPath.

    Sides are axis-parallel. With sharp corners the path starts at the
    bottom-left corner and stops at each corner (4 moves); with rounded
    corners (quarter arcs of ``corner_radius``, tangent to the sides) it
    starts on the bottom side where the bottom-left arc ends and runs
    through without stopping.

    Parameters
    ----------
    side : float
        Side length [m]; > 0.
    feed : float
        Feed rate [m/s]; > 0.
    corner_radius : float
        Corner rounding [m]; ``0 <= corner_radius <= side / 2`` (0: sharp,
        side / 2: a circle of four arcs).
    center : (float, float)
        Centre of the square [m].
    direction : {"ccw", "cw"}
        Traversal direction.
    a_max, j_max : float
        Tangential acceleration [m/s^2] and jerk [m/s^3] limits; > 0.
    start_time : float
        Start of the first move [s]; >= 0.
    dwell : float
        Rest at each sharp corner [s]; >= 0.

    Returns
    -------
    SegmentPath
    """
    _check("square", "side", side, isinstance(side, int | float) and side > 0, "must be > 0 [m]")
    _check("square", "corner_radius", corner_radius,
           isinstance(corner_radius, int | float) and 0 <= corner_radius <= side / 2,
           f"must be in [0, side / 2 = {side / 2!r}] [m]")  # fmt: skip
    _check("square", "direction", direction, direction in ("ccw", "cw"), "must be 'ccw' or 'cw'")
    h, r = 0.5 * side, float(corner_radius)
    cx, cy = center
    x0, x1, y0, y1 = cx - h, cx + h, cy - h, cy + h
    start = (x0 + r, y0)
    corners = (  # (end of the side before the corner, arc centre, arc end), counter-clockwise
        ((x1 - r, y0), (x1 - r, y0 + r), (x1, y0 + r)),
        ((x1, y1 - r), (x1 - r, y1 - r), (x1 - r, y1)),
        ((x0 + r, y1), (x0 + r, y1 - r), (x0, y1 - r)),
        ((x0, y0 + r), (x0 + r, y0 + r), start),
    )
    segments: list = []
    here = start
    for side_end, arc_center, arc_end in corners:
        if math.dist(side_end, here) > 1e-12 * side:  # no side left when r = side / 2
            segments.append(LineSegment(end=side_end))
        if r > 0:
            segments.append(ArcSegment(center=arc_center, sweep=0.5 * np.pi))
        here = arc_end if r > 0 else side_end
    if direction == "cw":
        segments = _reverse_closed(start, segments)
    return SegmentPath(start=start, segments=tuple(segments), feed=feed, a_max=a_max,
                       j_max=j_max, start_time=start_time, dwell=dwell)  # fmt: skip


def star(
    outer_radius: float,
    inner_radius: float,
    points: int,
    feed: float,
    *,
    center: tuple[float, float] = (0.0, 0.0),
    rotation: float = 0.5 * np.pi,
    direction: Literal["ccw", "cw"] = "ccw",
    a_max: float = 1.0,
    j_max: float = 50.0,
    start_time: float = 0.0,
    dwell: float = 0.0,
) -> SegmentPath:
    """A star polygon, as a SegmentPath stopping at every vertex.

    ``2 points`` vertices alternate between the outer and the inner radius,
    the first tip at angle ``rotation``; the path starts and ends there.

    Parameters
    ----------
    outer_radius, inner_radius : float
        Tip and notch radii [m]; ``0 < inner_radius < outer_radius``.
    points : int
        Number of tips; >= 3.
    feed : float
        Feed rate [m/s]; > 0.
    center : (float, float)
        Centre [m].
    rotation : float
        Polar angle of the first tip [rad] (default pi/2: pointing up).
    direction : {"ccw", "cw"}
        Traversal direction.
    a_max, j_max : float
        Tangential acceleration [m/s^2] and jerk [m/s^3] limits; > 0.
    start_time : float
        Start of the first move [s]; >= 0.
    dwell : float
        Rest at each vertex [s]; >= 0.

    Returns
    -------
    SegmentPath
    """
    _check("star", "points", points, isinstance(points, int) and points >= 3,
           "must be an integer >= 3")  # fmt: skip
    _check("star", "outer_radius", outer_radius,
           isinstance(outer_radius, int | float) and outer_radius > 0,
           "must be > 0 [m]")  # fmt: skip
    _check("star", "inner_radius", inner_radius,
           isinstance(inner_radius, int | float) and 0 < inner_radius < outer_radius,
           f"must be in (0, outer_radius = {outer_radius!r}) [m]")  # fmt: skip
    _check("star", "direction", direction, direction in ("ccw", "cw"), "must be 'ccw' or 'cw'")
    turn = 1.0 if direction == "ccw" else -1.0
    vertices = []
    for k in range(2 * points):
        radius = outer_radius if k % 2 == 0 else inner_radius
        phi = rotation + turn * k * np.pi / points
        vertices.append((center[0] + radius * math.cos(phi), center[1] + radius * math.sin(phi)))
    segments = tuple(LineSegment(end=v) for v in (*vertices[1:], vertices[0]))
    return SegmentPath(start=vertices[0], segments=segments, feed=feed, a_max=a_max, j_max=j_max,
                       start_time=start_time, dwell=dwell)  # fmt: skip
