"""Line-and-arc paths traversed at a jerk-limited feed rate.

A :class:`SegmentPath` stops at every sharp corner; between stops the arc
length ``s(t)`` of each move is a rest-to-rest profile planned by
``ruckig`` (``_plan_moves``) and the position follows the segments'
geometry (:mod:`servogantry.simulation.paths.segments`). Contour error and
reversals are exact, from the geometry.
"""

from __future__ import annotations

import atexit
import functools
import itertools
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from servogantry.simulation.paths.base import Trajectory2D, _within
from servogantry.simulation.paths.distance import (
    check_points,
    point_arc_distance,
    point_segment_distance,
)
from servogantry.simulation.paths.segments import (
    LineSegment,
    Segment,
    _build_geometry,
    _Geometry,
)
from servogantry.simulation.trajectories import check_sample_times

#: Tangent components below this magnitude count as zero (axis-parallel lines, arc ends).
_ZERO_COMPONENT = 1e-12


@functools.lru_cache(maxsize=64)
def _plan_moves(lengths: tuple[float, ...], feed: float, a_max: float, j_max: float) -> tuple:
    """One rest-to-rest ruckig trajectory of the arc length per move."""
    from ruckig import InputParameter, Result, Ruckig
    from ruckig import Trajectory as RuckigTrajectory

    plans = []
    for L in lengths:
        inp = InputParameter(1)
        inp.current_position = [0.0]
        inp.target_position = [L]
        inp.max_velocity = [feed]
        inp.max_acceleration = [a_max]
        inp.max_jerk = [j_max]
        plan = RuckigTrajectory(1)
        if Ruckig(1).calculate(inp, plan) not in (Result.Working, Result.Finished):
            raise ValueError(f"ruckig could not plan a move of {L!r} m along the path")
        plans.append(plan)
    return tuple(plans)


# free the cached ruckig objects before interpreter teardown (nanobind reports
# objects still alive at exit as leaks)
atexit.register(_plan_moves.cache_clear)


def _default_square() -> tuple[LineSegment, ...]:
    side = 4e-3
    return tuple(LineSegment(end=e) for e in ((side, 0.0), (side, side), (0.0, side), (0.0, 0.0)))


class SegmentPath(Trajectory2D):
    """A path of line and arc segments traversed at a feed rate.

    The path starts at ``start``; each segment starts where the previous
    one ends. YAML form: ``{kind: path, start: [x, y], segments: [{type:
    line, end: [x, y]}, {type: arc, center: [cx, cy], sweep: rad}, ...],
    feed: ..., a_max: ..., j_max: ...}``. The path is cut into moves at
    every sharp corner (a join whose tangent turns by more than
    ``CORNER_ANGLE_TOLERANCE``); each move is a rest-to-rest, jerk-limited
    profile of the arc length ``s(t)`` planned by ``ruckig`` with the
    limits ``feed``, ``a_max``, ``j_max`` along the path, so the path
    stops at every corner and at both ends (and through tangent joins,
    e.g. line-to-fillet, it keeps going). Then ``p = p(s)``,
    ``p' = p_s(s) s'`` and ``p'' = p_ss(s) s'^2 + p_s(s) s''``, exact on
    arcs. The limits are tangential: on an arc of radius ``R`` the
    centripetal acceleration ``s'^2 / R`` comes on top (not limited).
    Contour error is the distance to the nearest segment, exact for lines
    and arcs.

    Parameters
    ----------
    start : (float, float)
        Start point [m].
    segments : sequence of LineSegment or ArcSegment
        The path, in order (mappings ``{type: line, end}`` /
        ``{type: arc, center, sweep}``); default a 4 mm square.
    feed : float
        Feed rate, the speed limit along the path [m/s]; > 0.
    a_max : float
        Tangential acceleration limit [m/s^2]; > 0.
    j_max : float
        Tangential jerk limit [m/s^3]; > 0.
    start_time : float
        Time the first move starts [s]; >= 0 (at rest at ``start`` before).
    dwell : float
        Rest at each sharp corner before the next move [s]; >= 0.
    """

    kind: ClassVar[str] = "path"
    start: tuple[float, float] = (0.0, 0.0)
    segments: tuple[Segment, ...] = Field(default_factory=_default_square)
    feed: float = Field(0.01, gt=0, description="feed rate [m/s]")
    a_max: float = Field(1.0, gt=0, description="tangential acceleration limit [m/s^2]")
    j_max: float = Field(50.0, gt=0, description="tangential jerk limit [m/s^3]")
    start_time: float = Field(0.0, ge=0, description="first move starts [s]")
    dwell: float = Field(0.0, ge=0, description="rest at each corner [s]")

    @model_validator(mode="after")
    def _valid_geometry(self) -> SegmentPath:
        if not self.segments:
            raise ValueError("segments = (): at least one segment is needed")
        self._geometry()
        return self

    def _geometry(self) -> _Geometry:
        return _build_geometry(self.start, self.segments)

    def _plans(self) -> tuple:
        geo = self._geometry()
        lengths = tuple(
            float(geo.s0[last] + geo.length[last] - geo.s0[first]) for first, last in geo.moves
        )
        return _plan_moves(lengths, self.feed, self.a_max, self.j_max)

    @property
    def vertices(self) -> np.ndarray:
        """Start and segment end points, shape (m + 1, 2) [m]."""
        geo = self._geometry()
        return np.vstack([geo.a[:1], geo.b])

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(np.sum(self._geometry().length))

    @property
    def move_times(self) -> np.ndarray:
        """Start and end of each move between stops, shape (K, 2) [s].

        The path is at rest at the start of each move (its first vertex)
        and at its end (a sharp corner, or the path's end).
        """
        t0, rows = self.start_time, []
        for plan in self._plans():
            rows.append((t0, t0 + plan.duration))
            t0 += plan.duration + self.dwell
        return np.array(rows, dtype=np.float64)

    @property
    def natural_duration(self) -> float:
        """End of the last move [s] (``start_time`` included)."""
        return float(self.move_times[-1, 1])

    def arc_length(self, t: np.ndarray) -> np.ndarray:
        """The planned arc length law ``s(t)`` and its derivatives.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 3)
            ``[s [m], s' [m/s], s'' [m/s^2]]``: distance travelled along the
            path, speed (``0 <= s' <= feed``) and tangential acceleration
            (``|s''| <= a_max``; its rate is bounded by ``j_max``).
        """
        t = check_sample_times(t, "SegmentPath.arc_length")
        return np.column_stack(self._progress(t)[:3])

    def _progress(self, t: np.ndarray):
        """Arc length, its two derivatives and the move index at ``t``."""
        geo, plans, times = self._geometry(), self._plans(), self.move_times
        n = t.size
        s, sd, sdd = np.zeros(n), np.zeros(n), np.zeros(n)
        move = np.zeros(n, dtype=np.int64)
        for k, (plan, (first, last)) in enumerate(zip(plans, geo.moves, strict=True)):
            s_begin = geo.s0[first]
            s_end = geo.s0[last] + geo.length[last]
            T0, T1 = times[k]
            done = t >= T1
            s[done], sd[done], sdd[done], move[done] = s_end, 0.0, 0.0, k
            inside = np.flatnonzero((t >= T0) & (t < T1))
            if inside.size:
                states = np.array([plan.at_time(tau) for tau in t[inside] - T0])[:, :, 0]
                s[inside] = np.clip(s_begin + states[:, 0], s_begin, s_end)
                sd[inside], sdd[inside], move[inside] = states[:, 1], states[:, 2], k
        return s, sd, sdd, move

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Positions, velocities and accelerations at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 2, 3)
            ``[:, axis, (position [m], velocity [m/s], acceleration [m/s^2])]``.
        """
        t = check_sample_times(t, "SegmentPath.sample")
        geo = self._geometry()
        s, sd, sdd, move = self._progress(t)
        first = np.array([mv[0] for mv in geo.moves])[move]
        last = np.array([mv[1] for mv in geo.moves])[move]
        s_end = geo.s0 + geo.length
        seg = np.clip(np.searchsorted(s_end, s, side="left"), first, last)
        sigma = np.clip(s - geo.s0[seg], 0.0, geo.length[seg])
        # line: p = a + u sigma, p_s = u, p_ss = 0
        pos = geo.a[seg] + geo.direction[seg] * sigma[:, None]
        p_s = geo.direction[seg].copy()
        p_ss = np.zeros_like(pos)
        arc = geo.is_arc[seg]
        if np.any(arc):
            j = seg[arc]
            turn = np.sign(geo.sweep[j])
            phi = geo.phi0[j] + turn * sigma[arc] / geo.radius[j]
            radial = np.column_stack([np.cos(phi), np.sin(phi)])
            # arc: p = c + R (cos phi, sin phi), p_s = turn (-sin, cos), p_ss = -(cos, sin) / R
            pos[arc] = geo.center[j] + geo.radius[j, None] * radial
            p_s[arc] = turn[:, None] * np.column_stack([-radial[:, 1], radial[:, 0]])
            p_ss[arc] = -radial / geo.radius[j, None]
        # vertices exactly (s - s0 may miss the segment length by a few ulp of s)
        at_end = geo.length[seg] - sigma <= 8 * np.finfo(float).eps * s_end[-1]
        pos[at_end] = geo.b[seg[at_end]]
        pos[sigma <= 0.0] = geo.a[seg[sigma <= 0.0]]
        out = np.empty((t.size, 2, 3))
        out[:, :, 0] = pos
        out[:, :, 1] = p_s * sd[:, None]
        out[:, :, 2] = p_ss * (sd * sd)[:, None] + p_s * sdd[:, None]
        return out

    def contour_error(self, points: np.ndarray) -> np.ndarray:
        """Distance to the nearest segment (exact for lines and arcs).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Actual positions [m].

        Returns
        -------
        ndarray, shape (n,)
            Distance [m].
        """
        p = check_points(points, "SegmentPath.contour_error")
        geo = self._geometry()
        best = np.full(p.shape[0], np.inf)
        for j in range(geo.length.size):
            if geo.is_arc[j]:
                d = point_arc_distance(p, geo.center[j], geo.radius[j], geo.phi0[j], geo.sweep[j])
            else:
                d = point_segment_distance(p, geo.a[j], geo.b[j])
            np.minimum(best, d, out=best)
        return best

    def _sign_runs(self, axis: int) -> list[tuple[float, float, int]]:
        """``(s_begin, s_end, sign)`` of the tangent's ``axis`` component along the path."""
        geo = self._geometry()
        runs = []
        for j in range(geo.length.size):
            s0, L = geo.s0[j], geo.length[j]
            if not geo.is_arc[j]:
                c = geo.direction[j, axis]
                runs.append((s0, s0 + L, 0 if abs(c) < _ZERO_COMPONENT else int(np.sign(c))))
                continue
            turn, R = np.sign(geo.sweep[j]), geo.radius[j]
            # the component vanishes where phi0 + turn alpha = (0 for x, pi/2 for y) + k pi
            zero = 0.0 if axis == 0 else 0.5 * np.pi
            first = np.mod(turn * (zero - geo.phi0[j]), np.pi)
            alphas = first + np.pi * np.arange(3)
            span = abs(geo.sweep[j])
            cuts = [0.0, *[x for x in alphas if 1e-12 < x < span - 1e-12], span]
            for lo, hi in itertools.pairwise(cuts):
                c = geo.tangent(j, 0.5 * (lo + hi) * R)[axis]
                runs.append((s0 + lo * R, s0 + hi * R, int(np.sign(c))))
        return runs

    def _time_at(self, s_target: float, s_inside: float) -> float:
        """When the path reaches ``s_target`` in the move containing ``s_inside``."""
        from scipy.optimize import brentq

        geo, plans, times = self._geometry(), self._plans(), self.move_times
        bounds = [(geo.s0[first], geo.s0[last] + geo.length[last]) for first, last in geo.moves]
        k = next(i for i, (lo, hi) in enumerate(bounds) if lo <= s_inside <= hi)
        s_begin, s_end = bounds[k]
        offset = s_target - s_begin
        if offset <= 1e-15 * max(1.0, s_end):
            return float(times[k, 0])  # starts with the move (after a corner stop)
        plan = plans[k]
        tau = brentq(lambda x: plan.at_time(x)[0][0] - offset, 0.0, plan.duration, xtol=1e-14)
        return float(times[k, 0] + tau)

    def reversal_times(self, t: np.ndarray) -> np.ndarray:
        """Reversal instants from the path geometry (exact).

        Where the tangent's x or y component changes sign along the path
        (an arc through an axis direction, or a corner), mapped to time
        through ``s(t)``; after a stretch with that component zero (a line
        along the other axis, a stop at a corner) the reversal is when the
        axis starts moving the other way. Counted in ``(t[0], t[-1])``; see
        :meth:`Trajectory2D.reversal_times`.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (r,)
            Reversal instants [s], increasing.
        """
        t = check_sample_times(t, "SegmentPath.reversal_times")
        if t.size < 2:
            return np.zeros(0)
        times = []
        for axis in (0, 1):
            last = 0
            for lo, hi, sign in self._sign_runs(axis):
                if sign == 0 or hi <= lo:
                    continue
                if last != 0 and sign != last:
                    times.append(self._time_at(lo, 0.5 * (lo + hi)))
                last = sign
        return _within(np.asarray(times, dtype=np.float64), t)
