"""Line and arc segments and the geometry of a path of them.

:class:`LineSegment` and :class:`ArcSegment` are the elements of a
:class:`~servogantry.simulation.paths.segment_path.SegmentPath` (the YAML
mappings ``{type: line, end}`` and ``{type: arc, center, sweep}``).
``_build_geometry`` turns a start point and its segments into per-segment
arrays (end points, lengths, directions, arc centres, radii and angles)
and cuts the path into moves at its sharp corners.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from servogantry.models.base import Params

#: A join whose tangent turns by more than this [rad] is a sharp corner: the path stops there.
CORNER_ANGLE_TOLERANCE = 1e-6


class LineSegment(Params):
    """Straight segment from the previous end point to ``end``.

    Parameters
    ----------
    type : "line"
        Tag of the segment kind in YAML (``{type: line, end: [x, y]}``).
    end : (float, float)
        End point [m].
    """

    type: Literal["line"] = "line"
    end: tuple[float, float]


class ArcSegment(Params):
    """Circular arc from the previous end point about ``center``.

    The radius is the distance from the previous end point to ``center``;
    the arc turns by ``sweep`` (counter-clockwise positive), so its end
    point follows (``{type: arc, center: [cx, cy], sweep: 1.5707963267948966}``).

    Parameters
    ----------
    type : "arc"
        Tag of the segment kind in YAML.
    center : (float, float)
        Centre [m].
    sweep : float
        Signed turning angle [rad]; ``0 < |sweep| <= 2 pi``.
    """

    type: Literal["arc"] = "arc"
    center: tuple[float, float]
    sweep: float

    @field_validator("sweep")
    @classmethod
    def _sweep(cls, v: float) -> float:
        if not (0.0 < abs(v) <= 2.0 * np.pi * (1.0 + 1e-12)):
            raise ValueError(f"sweep = {v!r}: must satisfy 0 < |sweep| <= 2 pi rad")
        return v


Segment = Annotated[LineSegment | ArcSegment, Field(discriminator="type")]


@dataclass(frozen=True)
class _Geometry:
    """Per-segment arrays of a line-and-arc path (m segments, K moves)."""

    is_arc: np.ndarray  # (m,) bool
    a: np.ndarray  # (m, 2) start points [m]
    b: np.ndarray  # (m, 2) end points [m]
    length: np.ndarray  # (m,) [m]
    s0: np.ndarray  # (m,) arc length at each segment's start [m]
    direction: np.ndarray  # (m, 2) unit direction of lines (0 for arcs)
    center: np.ndarray  # (m, 2) arc centres (0 for lines)
    radius: np.ndarray  # (m,) arc radii (1 for lines)
    phi0: np.ndarray  # (m,) arc start angles [rad]
    sweep: np.ndarray  # (m,) signed arc sweeps [rad]
    moves: tuple[tuple[int, int], ...]  # (first, last) segment of each move between stops

    def tangent(self, j: int, sigma: float) -> np.ndarray:
        """Unit tangent of segment ``j`` at ``sigma`` [m] along it."""
        if not self.is_arc[j]:
            return self.direction[j]
        turn = np.sign(self.sweep[j])
        phi = self.phi0[j] + turn * sigma / self.radius[j]
        return turn * np.array([-np.sin(phi), np.cos(phi)])


@functools.lru_cache(maxsize=64)
def _build_geometry(start: tuple[float, float], segments: tuple) -> _Geometry:
    m = len(segments)
    a, b = np.zeros((m, 2)), np.zeros((m, 2))
    direction, center = np.zeros((m, 2)), np.zeros((m, 2))
    length, radius = np.zeros(m), np.ones(m)
    phi0, sweep = np.zeros(m), np.zeros(m)
    is_arc = np.zeros(m, dtype=bool)
    here = np.array(start, dtype=np.float64)
    for j, seg in enumerate(segments):
        a[j] = here
        if isinstance(seg, LineSegment):
            end = np.array(seg.end, dtype=np.float64)
            length[j] = math.hypot(*(end - here))
            if length[j] == 0.0:
                raise ValueError(f"segments[{j}]: line ends where it starts, {seg.end}")
            direction[j] = (end - here) / length[j]
        else:
            is_arc[j] = True
            center[j] = seg.center
            radius[j] = math.hypot(*(here - center[j]))
            if radius[j] == 0.0:
                raise ValueError(
                    f"segments[{j}]: arc center {seg.center} is its start point (radius 0)"
                )
            phi0[j] = math.atan2(here[1] - center[j, 1], here[0] - center[j, 0])
            sweep[j] = seg.sweep
            length[j] = radius[j] * abs(seg.sweep)
            phi1 = phi0[j] + seg.sweep
            end = center[j] + radius[j] * np.array([math.cos(phi1), math.sin(phi1)])
        b[j] = end
        here = end
    s0 = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    geo = _Geometry(is_arc, a, b, length, s0, direction, center, radius, phi0, sweep, ())
    moves, first = [], 0
    for j in range(m - 1):
        t_end, t_next = geo.tangent(j, length[j]), geo.tangent(j + 1, 0.0)
        turn = math.atan2(t_end[0] * t_next[1] - t_end[1] * t_next[0], float(t_end @ t_next))
        if abs(turn) > CORNER_ANGLE_TOLERANCE:
            moves.append((first, j))
            first = j + 1
    moves.append((first, m - 1))
    for arr in (is_arc, a, b, length, s0, direction, center, radius, phi0, sweep):
        arr.flags.writeable = False  # shared through the cache
    return _Geometry(is_arc, a, b, length, s0, direction, center, radius, phi0, sweep,
                     tuple(moves))  # fmt: skip
