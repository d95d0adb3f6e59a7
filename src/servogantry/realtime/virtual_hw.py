"""Virtual hardware: a scenario's stage simulated in wall-clock or simulated time.

:class:`VirtualStage` is the true plant of a scenario (eqs. (1)-(6),
compiled RK4 of :func:`servogantry.models.plant.plant_step_rk4`), advanced
to any instant with the amplifier command held (zero-order hold) and read
through the scenario's encoder (noise, then quantisation, as in
``simulation.engine.sense_encoder``; the sensor's whole-sample delay is not
modelled: real delays come from the loop and the network).

Two front ends:

- :class:`VirtualHardwareServer` (``servogantry virtual-hw``): the stage in
  wall-clock time behind the UDP protocol of
  :mod:`servogantry.realtime.protocol`. It samples the encoder at its own
  ``rate``, integrating the plant exactly up to each sample instant and to
  each command's arrival (a command takes effect when it arrives), and
  sends each sample to the client. It sleeps in ``select`` between events.
- :class:`SimulatedHardware`: the same stage behind
  :class:`~servogantry.realtime.hardware.HardwareInterface` in *simulated*
  time, for running the real-time loop as a simulation (sample at each
  loop instant, command held over the period: the sampled-data loop of
  ``servogantry.simulate``).

Both inject the faults of a :class:`~servogantry.realtime.faults.FaultSchedule`.
"""

from __future__ import annotations

import heapq
import math
import select
import socket
import time

import numba as nb
import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError
from servogantry.models.plant import N_STATES, WORK_ROWS, plant_step_rk4
from servogantry.realtime import protocol as wire
from servogantry.realtime.faults import FaultInjector, FaultSchedule
from servogantry.realtime.hardware import NO_MEASUREMENT, HardwareInterface, Measurement
from servogantry.simulation.engine import minimum_substeps
from servogantry.simulation.scenario import Scenario


@nb.njit(cache=True)
def advance_plant(t0, t1, x, force, ap, fp, dp, h_max, substeps, max_rate_step, work):
    """Integrate the plant from ``t0`` to ``t1`` [s] at constant ``force`` [N].

    Equal RK4 steps of at most ``h_max`` [s] (each sub-stepped as in
    :func:`~servogantry.models.plant.plant_step_rk4`); ``x`` is updated in
    place; returns the number of right-hand-side evaluations.
    """
    span = t1 - t0
    if not span > 0.0:
        return 0
    n = int(math.ceil(span / h_max - 1e-9))
    if n < 1:
        n = 1
    h = span / n
    if n == 1 and abs(span - h_max) <= 1e-12 * h_max:
        h = h_max  # one period: the exact step of the sampled-data engine, not t1 - t0 rounded
    evals = 0
    for i in range(n):
        evals += plant_step_rk4(t0 + i * h, h, x, force, force, ap, fp, dp, substeps,
                                max_rate_step, work)  # fmt: skip
    return evals


#: Default drive-side command watchdog [s].
DEFAULT_COMMAND_TIMEOUT = 0.05
# a delayed sample is due when its release time is reached to within rounding [s]
_DUE = 1e-9


def _check_timeout(value: float) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise ParameterError(f"command_timeout = {value!r}: must be a finite number >= 0 s")
    return float(value)


class VirtualStage:
    """The true stage of a scenario, advanced in time with the command held.

    Parameters
    ----------
    scenario : Scenario
        A single-axis scenario: its ``axis``, ``friction``, ``disturbance``,
        ``sensor`` (resolution, noise and seed) and ``integrator``.
    step : float
        Longest RK4 step [s] (each sub-stepped per ``scenario.integrator``); > 0.
    initial_state : (float, float, float)
        Position [m], velocity [m/s] and bristle deflection [m] at ``t = 0``.
    """

    def __init__(
        self,
        scenario: Scenario,
        step: float = 1e-4,
        initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        if scenario.is_gantry:
            raise ParameterError(
                f"scenario {scenario.name!r} has a 2-D trajectory: the virtual hardware "
                "simulates one axis"
            )
        if not (math.isfinite(step) and step > 0):
            raise ParameterError(f"VirtualStage: step = {step!r}: must be a finite number > 0 s")
        if len(initial_state) != N_STATES or not all(map(math.isfinite, initial_state)):
            raise ParameterError(
                f"VirtualStage: initial_state = {initial_state!r}: 3 finite numbers"
            )
        self.scenario = scenario
        self.ap = scenario.axis.to_array()
        self.fp = scenario.friction.to_array()
        self.dp = scenario.disturbance.to_array()
        self.step = float(step)
        self.substeps = minimum_substeps(scenario.integrator, scenario.axis, scenario.friction,
                                          self.step)  # fmt: skip
        self.max_rate_step = scenario.integrator.max_rate_step
        self.x = np.array(initial_state, dtype=np.float64)
        self.t = 0.0
        self.force = 0.0
        self.u_applied = 0.0
        self.evaluations = 0
        self._work = np.empty((WORK_ROWS, N_STATES))
        self.resolution = scenario.sensor.resolution
        self.noise_rms = scenario.sensor.noise_rms
        self._rng = np.random.default_rng(scenario.sensor.seed)
        # compile (or load from the cache) now, not when the first packet is due
        advance_plant(0.0, 0.0, self.x, 0.0, self.ap, self.fp, self.dp, self.step, self.substeps,
                      self.max_rate_step, self._work)  # fmt: skip

    def advance(self, t: float) -> None:
        """Integrate up to time ``t`` [s] (no-op if ``t`` is not later).

        Parameters
        ----------
        t : float
            Target time [s].
        """
        if t > self.t:
            self.evaluations += advance_plant(
                self.t, t, self.x, self.force, self.ap, self.fp, self.dp, self.step,
                self.substeps, self.max_rate_step, self._work,
            )  # fmt: skip
            self.t = t

    def apply(self, u: float) -> None:
        """Hold command ``u`` [V] from now on (clipped at ``u_max``; NaN: zero).

        Parameters
        ----------
        u : float
            Command [V].
        """
        u_max = self.ap[4]
        u = min(max(u, -u_max), u_max) if math.isfinite(u) else 0.0
        self.u_applied = u
        self.force = self.ap[3] * u

    def measure(self) -> float:
        """The encoder reading [m] now: true position + noise, quantised."""
        y = self.x[0]
        if self.noise_rms > 0.0:
            y += self._rng.normal(0.0, self.noise_rms)
        q = self.resolution
        return q * math.floor(y / q + 0.5) if q > 0.0 else y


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


class VirtualHardwareServer:
    """The UDP virtual hardware (``servogantry virtual-hw``).

    Parameters
    ----------
    stage : VirtualStage
        The simulated stage; its time is the server's clock (seconds since
        the server was created).
    host : str
        Address to bind (default the loopback ``127.0.0.1``).
    port : int
        UDP port; 0 picks a free one (see ``address``).
    rate : float
        Encoder sample (and position packet) rate [Hz]; > 0.
    faults : FaultSchedule, optional
        Faults; the fault clock starts at the first command with ENABLE.
    command_timeout : float
        Drive-side watchdog [s]: the amplifier switches off when no command
        has arrived for this long (the next command switches it on again);
        0 disables it.
    """

    def __init__(
        self,
        stage: VirtualStage,
        host: str = "127.0.0.1",
        port: int = 0,
        rate: float = 2000.0,
        faults: FaultSchedule | None = None,
        command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
    ) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ParameterError(f"virtual-hw: rate = {rate!r}: must be a finite number > 0 Hz")
        self.stage = stage
        self.rate = float(rate)
        self.command_timeout = _check_timeout(command_timeout)
        self._last_command = -math.inf
        self.schedule = faults or FaultSchedule()
        self.faults = FaultInjector(self.schedule)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, int(port)))
        except OSError as err:
            self._sock.close()
            raise ParameterError(f"virtual-hw: cannot bind udp://{host}:{port} ({err})") from None
        self._sock.setblocking(False)
        self.address: tuple[str, int] = self._sock.getsockname()
        self._origin = time.perf_counter()
        self._stop = False
        self._client = None
        self._enabled = False
        self._t_enable: float | None = None
        self._last_cmd_seq = -1
        self._seq = 0
        self._pending: list[tuple[float, int, bytes]] = []
        self._rx = bytearray(2048)
        self.counts = {"samples": 0, "positions_sent": 0, "commands_received": 0,
                       "commands_out_of_order": 0, "packets_malformed": 0, "clients": 0,
                       "watchdog_trips": 0}  # fmt: skip

    def now(self) -> float:
        """The server's clock [s]."""
        return time.perf_counter() - self._origin

    def stop(self) -> None:
        """Ask :meth:`serve` to return (safe from a signal handler)."""
        self._stop = True

    def _fault_time(self, t: float) -> float:
        return t - self._t_enable if self._t_enable is not None else -math.inf

    def _send(self, packet: bytes) -> None:
        if self._client is None:
            return
        try:
            self._sock.sendto(packet, self._client)
            self.counts["positions_sent"] += 1
        except OSError:
            pass

    def _drain(self, exit_on_bye: bool) -> None:
        buf = self._rx
        while True:
            try:
                n, addr = self._sock.recvfrom_into(buf)
            except BlockingIOError:
                return
            except OSError:
                return
            try:
                fields = wire.decode(memoryview(buf)[:n])
            except wire.ProtocolError:
                self.counts["packets_malformed"] += 1
                continue
            kind = fields[0]
            if kind == wire.HELLO:
                if addr != self._client:
                    self.counts["clients"] += 1
                    self._last_cmd_seq = -1
                self._client = addr
            elif kind == wire.BYE:
                if addr == self._client:
                    self._client = None
                    self._enabled = False
                    self.stage.advance(self.now())
                    self.stage.apply(0.0)
                    if exit_on_bye:
                        self._stop = True
            elif kind == wire.COMMAND:
                self._command(addr, *fields[1:])

    def _command(self, addr, seq: int, t_send: float, u: float, flags: int) -> None:
        if addr != self._client:
            self.counts["clients"] += 1
            self._client = addr
            self._last_cmd_seq = -1
        if seq <= self._last_cmd_seq:
            self.counts["commands_out_of_order"] += 1
            return
        self._last_cmd_seq = seq
        self.counts["commands_received"] += 1
        t = self.now()
        enable = bool(flags & wire.FLAG_ENABLED)
        if enable and self._t_enable is None:
            self._t_enable = t
        tf = self._fault_time(t)
        if self.faults.command_lost(tf):
            return
        self._last_command = t
        self.stage.advance(t)
        self._enabled = enable
        self.stage.apply(self.faults.applied_command(tf, u) if enable else 0.0)

    def _sample(self, t: float) -> None:
        stage = self.stage
        stage.advance(t)
        tf = self._fault_time(t)
        t_sample, y = self.faults.sensor(tf, t, stage.measure())
        self.counts["samples"] += 1
        if self._client is None:
            return
        latency = self.faults.position_latency(tf)
        flags = wire.FLAG_ENABLED if self._enabled else 0
        packet = wire.encode_position(self._seq, t_sample, y, stage.u_applied, flags)
        self._seq += 1
        if latency is None:
            return
        if latency > 0.0:
            heapq.heappush(self._pending, (t + latency, self._seq, packet))
        else:
            self._send(packet)

    def serve(self, duration: float | None = None, exit_on_bye: bool = False) -> dict:
        """Run until :meth:`stop`, ``duration`` or (with ``exit_on_bye``) a client's BYE.

        Parameters
        ----------
        duration : float, optional
            Return after this many seconds [s] of the server's clock.
        exit_on_bye : bool
            Return when the client says BYE.

        Returns
        -------
        dict
            Counters: samples, packets sent, commands received, fault effects.
        """
        period = 1.0 / self.rate
        sock = self._sock
        next_sample = self.now()
        while not self._stop:
            now = self.now()
            if duration is not None and now >= duration:
                break
            wake = min(next_sample, self._pending[0][0]) if self._pending else next_sample
            timeout = wake - now
            if timeout > 0.0:
                select.select([sock], [], [], timeout)
            self._drain(exit_on_bye)
            now = self.now()
            t_off = self._last_command + self.command_timeout
            if self._enabled and self.command_timeout > 0 and t_off < now:
                self.stage.advance(t_off)  # the drive's watchdog: no command for too long
                self.stage.apply(0.0)
                self._enabled = False
                self.counts["watchdog_trips"] += 1
            while self._pending and self._pending[0][0] <= now:
                self._send(heapq.heappop(self._pending)[2])
            if now >= next_sample:
                self._sample(now)
                next_sample += period
                if next_sample < now - period:  # stalled: no burst of catch-up samples
                    next_sample = now + period
        return self.stats()

    def stats(self) -> dict:
        """Counters of the server and of the injected faults."""
        return {**self.counts, **self.faults.counts, "rhs_evaluations": self.stage.evaluations}

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()
