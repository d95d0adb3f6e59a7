"""The virtual stage in simulated time, behind the interface."""

from __future__ import annotations

import heapq
import math

import pandas as pd

from servogantry.realtime import protocol as wire
from servogantry.realtime.faults import FaultInjector, FaultSchedule
from servogantry.realtime.hardware import NO_MEASUREMENT, HardwareInterface, Measurement
from servogantry.realtime.virtual_hw.stage import (
    DEFAULT_COMMAND_TIMEOUT,
    VirtualStage,
    _check_timeout,
)
from servogantry.simulation.scenario import Scenario

# a delayed sample is due when its release time is reached to within rounding [s]
_DUE = 1e-9


class SimulatedHardware(HardwareInterface):
    """A :class:`VirtualStage` in simulated time behind the hardware interface.

    ``wait_until(t)`` integrates the stage up to ``t`` with the held command;
    ``read_position`` samples the encoder at the current instant (through
    the faults; a delayed sample is delivered once its latency has passed);
    ``write_command`` holds the command from the current instant on. Run by
    the real-time loop this is the sampled-data loop of ``servogantry.simulate``.

    Parameters
    ----------
    scenario : Scenario
        The stage (single axis).
    faults : FaultSchedule, optional
        Faults; the fault clock is the simulated time.
    step : float
        Longest RK4 step [s]; use the control period to integrate each
        period in one step, as ``simulate`` does.
    initial_state : (float, float, float)
        Initial position [m], velocity [m/s], bristle deflection [m].
    record : bool
        Keep the true state at each read (:meth:`truth`).
    command_timeout : float
        Drive-side watchdog [s]: the amplifier switches off when no command
        has arrived for this long (lost commands); 0 disables it.
    """

    realtime = False

    def __init__(
        self,
        scenario: Scenario,
        faults: FaultSchedule | None = None,
        step: float = 1e-4,
        initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
        record: bool = True,
        command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
    ) -> None:
        self.stage = VirtualStage(scenario, step=step, initial_state=initial_state)
        self.faults = FaultInjector(faults)
        self.enabled = False
        self.record = record
        self.command_timeout = _check_timeout(command_timeout)
        self._last_command = -math.inf
        self.watchdog_trips = 0
        self._history: list[tuple[float, float, float, float]] = []
        self._pending: list[tuple[float, int, float, float, float]] = []
        self._seq = 0
        self._last = NO_MEASUREMENT

    def clock(self) -> float:
        """Simulated time [s]."""
        return self.stage.t

    def wait_until(self, t: float, spin: float = 0.0) -> None:
        """Advance the simulated stage to ``t`` [s].

        Parameters
        ----------
        t : float
            Target time [s].
        spin : float
            Ignored (no wall clock).
        """
        t_off = self._last_command + self.command_timeout
        if self.enabled and self.command_timeout > 0 and self.stage.force != 0.0 and t_off < t:
            self.stage.advance(t_off)  # the drive's watchdog: no command for too long
            self.stage.apply(0.0)
            self.watchdog_trips += 1
        self.stage.advance(t)

    def read_position(self) -> Measurement:
        """Sample the encoder now; the newest delivered sample."""
        stage = self.stage
        t = stage.t
        if self.record:
            self._history.append((t, stage.x[0], stage.x[1], stage.u_applied))
        t_sample, y = self.faults.sensor(t, t, stage.measure())
        latency = self.faults.position_latency(t)
        seq = self._seq
        self._seq += 1
        flags = wire.FLAG_ENABLED if self.enabled else 0
        if latency == 0.0 and not self._pending:
            self._last = Measurement(y, t_sample, seq, flags, stage.u_applied)
            return self._last
        if latency is not None:
            heapq.heappush(self._pending, (t + latency, seq, t_sample, y, stage.u_applied))
        while self._pending and self._pending[0][0] <= t + _DUE:
            _, s, ts, yy, applied = heapq.heappop(self._pending)
            if s > self._last.seq:
                self._last = Measurement(yy, ts, s, flags, applied)
        return self._last

    def write_command(self, u: float) -> None:
        """Hold ``u`` [V] from now (through the amplifier and loss faults).

        Parameters
        ----------
        u : float
            Command [V].
        """
        if not self.enabled:
            return
        t = self.stage.t
        if self.faults.command_lost(t):
            return
        self._last_command = t
        self.stage.apply(self.faults.applied_command(t, u))

    def enable(self) -> None:
        """Amplifier on (command zero)."""
        self.enabled = True
        self._last_command = self.stage.t
        self.stage.apply(0.0)

    def disable(self) -> None:
        """Amplifier off."""
        self.enabled = False
        self.stage.apply(0.0)

    def truth(self) -> pd.DataFrame:
        """True ``position`` [m], ``velocity`` [m/s] and ``u_applied`` [V] at each read.

        Indexed by the simulated time [s] of the read.
        """
        cols = ("time", "position", "velocity", "u_applied")
        frame = pd.DataFrame(self._history, columns=list(cols))
        return frame.set_index("time")

    def stats(self) -> dict:
        """Fault counters, watchdog trips and right-hand-side evaluations."""
        return {**self.faults.counts, "watchdog_trips": self.watchdog_trips,
                "rhs_evaluations": self.stage.evaluations}  # fmt: skip
