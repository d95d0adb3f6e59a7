"""The stateful supervisor around the kernel, and its status."""

from __future__ import annotations

import math
from dataclasses import dataclass

from servogantry.models.parameters import Axis
from servogantry.realtime.supervisor.config import SupervisorConfig
from servogantry.realtime.supervisor.kernel import (
    _DU,
    _MODE,
    _NMISMATCH,
    _REASON,
    _SAFEFLAG,
    _TRIPPED,
    _TTRIP,
    _UMAX,
    initial_state,
    supervisor_step,
    supervisor_trip,
)
from servogantry.realtime.supervisor.reasons import TripReason


@dataclass(frozen=True)
class SupervisorStatus:
    """A snapshot of the supervisor.

    Attributes
    ----------
    tripped : bool
        A trip is latched.
    reason : TripReason
        Why (``NONE`` when healthy).
    time : float
        Loop time of the trip [s] (NaN when healthy).
    safe : bool
        Tripped and the command has reached zero (the controlled stop, if
        any, is over).
    """

    tripped: bool
    reason: TripReason
    time: float
    safe: bool

    @property
    def message(self) -> str:
        """``"REASON at t = ... s: explanation"`` or ``"not tripped"``."""
        if not self.tripped:
            return TripReason.NONE.message
        return f"{self.reason.name} at t = {self.time:.6f} s: {self.reason.message}"


class Supervisor:
    """Stateful safety supervisor around :func:`supervisor_step`.

    Parameters
    ----------
    config : SupervisorConfig
        Limits and safe state.
    Ts : float
        Nominal control period [s] (of the rate limit).
    axis : Axis, optional
        The stage (its ``u_max`` when ``config.u_max`` is None).

    Examples
    --------
    >>> sup = Supervisor(SupervisorConfig(), Ts=1e-3)
    >>> sup.step(0.0, 0.0, 0.0, 0.0, 5.0)  # rate limit: 2000 V/s * 1 ms
    2.0
    >>> sup.step(1e-3, float("nan"), 1e-3, 0.0, 1.0)  # NaN position: trip, ramp to 0
    0.0
    >>> sup.status().reason.name
    'NON_FINITE_MEASUREMENT'
    """

    def __init__(self, config: SupervisorConfig, Ts: float, axis: Axis | None = None) -> None:
        self.config = config
        self.Ts = float(Ts)
        self.params = config.to_array(Ts, axis)
        self.state = initial_state()

    @property
    def u_max(self) -> float:
        """The command clamp [V]."""
        return float(self.params[_UMAX])

    @property
    def du_max(self) -> float:
        """Largest command change per sample [V], ``rate_max Ts``."""
        return float(self.params[_DU])

    def step(
        self, t: float, y: float, t_y: float, yd: float, u_ctrl: float,
        u_applied: float = math.nan,
    ) -> float:  # fmt: skip
        """One sample (see :func:`supervisor_step`); returns the command [V].

        Parameters
        ----------
        t : float
            Loop time [s].
        y : float
            Measured position [m].
        t_y : float
            Sample time of ``y`` in the sensor's clock [s].
        yd : float
            Reference position [m].
        u_ctrl : float
            Controller output [V].
        u_applied : float
            Command the amplifier reports applying [V] (NaN: not reported).
        """
        return supervisor_step(self.params, self.state, t, y, t_y, yd, u_ctrl, u_applied)

    @property
    def tripped(self) -> bool:
        """A trip is latched."""
        return bool(self.state[_TRIPPED] != 0.0)

    @property
    def safe(self) -> bool:
        """Tripped and the command is at zero."""
        return bool(self.state[_SAFEFLAG] != 0.0)

    def status(self) -> SupervisorStatus:
        """The current :class:`SupervisorStatus`."""
        tripped = self.tripped
        return SupervisorStatus(
            tripped=tripped,
            reason=TripReason(int(self.state[_REASON])),
            time=float(self.state[_TTRIP]) if tripped else math.nan,
            safe=self.safe,
        )

    def request_stop(self, t: float) -> None:
        """Trip with ``STOP_REQUESTED`` at loop time ``t`` [s] (no-op if tripped).

        Parameters
        ----------
        t : float
            Loop time [s].
        """
        supervisor_trip(self.params, self.state, int(TripReason.STOP_REQUESTED), t)

    def reset(self) -> None:
        """Clear a latched trip (the last command and the sensor history are kept).

        Reset the controller too: it did not run while tripped.
        """
        for i in (_TRIPPED, _REASON, _TTRIP, _MODE, _SAFEFLAG, _NMISMATCH):
            self.state[i] = 0.0
