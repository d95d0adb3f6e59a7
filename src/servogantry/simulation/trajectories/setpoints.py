"""Set-point references: hold a position, or move between them.

:class:`Hold` keeps one position; :class:`PointToPoint` goes through
waypoints with jerk-limited rest-to-rest moves planned by ruckig.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from servogantry.simulation.trajectories.base import Trajectory


class PointToPoint(Trajectory):
    """Jerk-limited rest-to-rest moves through waypoints (ruckig).

    One ``ruckig`` move per pair of waypoints, at rest at each one.

    Parameters
    ----------
    waypoints : sequence of float
        Positions [m] visited in order, starting at the first; >= 2 entries.
    dwell : float
        Rest at each waypoint before the next move [s]; >= 0.
    v_max, a_max, j_max : float
        Velocity [m/s], acceleration [m/s^2] and jerk [m/s^3] limits; > 0.
    start_time : float
        Time of the first move [s]; >= 0.
    """

    kind: ClassVar[str] = "point-to-point"
    waypoints: tuple[float, ...] = (0.0, 0.01, 0.0)
    dwell: float = Field(0.2, ge=0, description="rest at each waypoint [s]")
    v_max: float = Field(0.05, gt=0, description="velocity limit [m/s]")
    a_max: float = Field(1.0, gt=0, description="acceleration limit [m/s^2]")
    j_max: float = Field(50.0, gt=0, description="jerk limit [m/s^3]")
    start_time: float = Field(0.1, ge=0, description="first move starts [s]")

    @model_validator(mode="after")
    def _two_waypoints(self) -> PointToPoint:
        if len(self.waypoints) < 2:
            raise ValueError(f"waypoints = {self.waypoints}: at least 2 positions are needed")
        return self

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s].

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros((t.size, 3))
        out[:, 0] = self.waypoints[0]
        for t_start, t_end, _, p1, segment in self._schedule():
            inside = (t >= t_start) & (t < t_end)
            for i in np.flatnonzero(inside):
                pos, vel, acc = segment.at_time(t[i] - t_start)
                out[i] = (pos[0], vel[0], acc[0])
            out[t >= t_end, 0] = p1
            out[t >= t_end, 1:] = 0.0
        return out

    def _schedule(self) -> list[tuple]:
        """One ``(start [s], end [s], from [m], to [m], ruckig trajectory)`` per move."""
        from ruckig import InputParameter, Result, Ruckig
        from ruckig import Trajectory as RuckigTrajectory

        plans, t_start = [], self.start_time
        for p0, p1 in zip(self.waypoints[:-1], self.waypoints[1:], strict=True):
            inp = InputParameter(1)
            inp.current_position = [p0]
            inp.target_position = [p1]
            inp.max_velocity = [self.v_max]
            inp.max_acceleration = [self.a_max]
            inp.max_jerk = [self.j_max]
            segment = RuckigTrajectory(1)
            if Ruckig(1).calculate(inp, segment) not in (Result.Working, Result.Finished):
                raise ValueError(f"ruckig could not plan the move {p0} -> {p1} m")
            t_end = t_start + segment.duration
            plans.append((t_start, t_end, p0, p1, segment))
            t_start = t_end + self.dwell
        return plans

    def moves(self) -> list[tuple[float, float, float, float]]:
        """The moves, in order: ``(start [s], end [s], from [m], to [m])``; the reference
        reaches ``to`` at ``end`` and rests there ``dwell`` s (the last one for good)."""
        return [move[:4] for move in self._schedule()]

    def holds(self) -> list[tuple[float, float, float]]:
        """Where the reference rests: ``(start [s], end [s], position [m])``, the first
        before the first move, the last ending at ``inf``."""
        moves = self.moves()
        out = [(0.0, moves[0][0], self.waypoints[0])]
        for (_, end, _, p1), nxt in zip(moves, [*moves[1:], None], strict=True):
            out.append((end, math.inf if nxt is None else nxt[0], p1))
        return out


class Hold(Trajectory):
    """Constant position ``yd = position`` (regulation, open loop).

    Parameters
    ----------
    position : float
        Held position [m].
    """

    kind: ClassVar[str] = "hold"
    position: float = Field(0.0, description="position [m]")

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s].

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        out = np.zeros((np.size(t), 3))
        out[:, 0] = self.position
        return out

    def moves(self) -> list[tuple[float, float, float, float]]:
        """No move (see :meth:`PointToPoint.moves`)."""
        return []

    def holds(self) -> list[tuple[float, float, float]]:
        """One hold, for good: ``[(0 [s], inf [s], position [m])]``."""
        return [(0.0, math.inf, self.position)]
