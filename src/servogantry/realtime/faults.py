"""Fault injection for the virtual and the simulated hardware.

A fault is active on ``start <= t < end`` in the *fault clock*: seconds
since the hardware was first enabled (the virtual hardware) or since the
start of the run (the simulated hardware). Kinds:

``loss``
    Each position packet and each command packet is dropped with
    ``probability`` (a lost command leaves the previous one applied).
``delay``
    Position packets are held back ``delay`` plus a uniform random
    ``[0, jitter]`` seconds (a jitter larger than the sample period reorders them).
``stale``
    Sensor dropout: the hardware keeps sending, but the position and its
    sample time are frozen at the last value reported before the fault.
``jump``
    Encoder jump: ``offset`` [m] is added to every reported position while
    active (a lost or spurious count burst).
``nan``
    The reported position is NaN.
``amplifier``
    Amplifier fault: commands are ignored and the stage gets zero force.

On the command line a fault is ``KIND[:VALUE]@START[-END]`` (times in
seconds; ``VALUE`` is the kind's parameter: probability, delay, offset),
e.g. ``stale@5``, ``loss:0.3@2-4``, ``delay:0.004@2-3``, ``jump:-1e-4@5``,
``nan@5-5.01``, ``amplifier@5``. A fault file is YAML::

    seed: 1
    faults:
      - {kind: loss, start: 2.0, end: 4.0, probability: 0.3}
      - {kind: jump, start: 5.0, offset: 1.0e-4}
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from servogantry.models.base import ParameterError, Params, describe_value
from servogantry.models.files import read_yaml_file

FAULT_KINDS = ("loss", "delay", "stale", "jump", "nan", "amplifier")
#: The parameter each kind takes (``VALUE`` on the command line).
KIND_PARAMETER = {"loss": "probability", "delay": "delay", "jump": "offset"}
_ONLY_FOR = {"probability": ("loss",), "delay": ("delay",), "jitter": ("delay",),
             "offset": ("jump",)}  # fmt: skip


class Fault(Params):
    """One injected fault (see :mod:`servogantry.realtime.faults`).

    Parameters
    ----------
    kind : {"loss", "delay", "stale", "jump", "nan", "amplifier"}
        What goes wrong.
    start : float
        Onset [s] in the fault clock; >= 0.
    end : float or None
        End [s], > start; None (default): until the end of the run.
    probability : float
        ``loss`` only: chance that each packet is dropped [-], in [0, 1];
        default 1 (total loss).
    delay : float
        ``delay`` only: added latency of position packets [s]; >= 0.
        Default 5 ms.
    jitter : float
        ``delay`` only: extra uniform random latency in ``[0, jitter]`` [s];
        >= 0. Default 0.
    offset : float
        ``jump`` only: offset added to the reported position [m]; finite.
        Default 1 mm.
    """

    kind: Literal["loss", "delay", "stale", "jump", "nan", "amplifier"]
    start: float = Field(0.0, ge=0, description="onset [s]")
    end: float | None = Field(None, description="end [s]")
    probability: float = Field(1.0, ge=0, le=1, description="packet-loss probability [-]")
    delay: float = Field(5e-3, ge=0, le=10.0, description="added latency [s]")
    jitter: float = Field(0.0, ge=0, le=10.0, description="random extra latency [s]")
    offset: float = Field(1e-3, description="encoder offset [m]")

    @model_validator(mode="after")
    def _consistent(self) -> Fault:
        if self.end is not None and not self.end > self.start:
            raise ValueError(f"end = {self.end!r} must be after start = {self.start!r}")
        for name, kinds in _ONLY_FOR.items():
            if name in self.model_fields_set and self.kind not in kinds:
                raise ValueError(
                    f"{name} applies to kind {' or '.join(kinds)}, not to kind {self.kind!r}"
                )
        return self

    def active(self, t: float) -> bool:
        """True on ``start <= t < end``.

        Parameters
        ----------
        t : float
            Fault-clock time [s].
        """
        return self.start <= t and (self.end is None or t < self.end)


class FaultSchedule(Params):
    """The faults of one run.

    Parameters
    ----------
    faults : tuple of Fault
        The faults (may overlap); default none.
    seed : int
        Seed of the random draws of ``loss`` and ``delay``; >= 0.
    """

    faults: tuple[Fault, ...] = ()
    seed: int = Field(0, ge=0, description="random seed")

    @model_validator(mode="before")
    @classmethod
    def _fault_mappings(cls, data):
        if isinstance(data, dict) and isinstance(data.get("faults"), list | tuple):
            items = []
            for i, item in enumerate(data["faults"]):
                if isinstance(item, dict):
                    try:
                        Fault.check_keys(item)
                        item = Fault(**item)
                    except ParameterError as err:
                        lines = str(err).splitlines()[1:]  # without the header line
                        detail = "; ".join(x.strip() for x in lines)
                        raise ValueError(f"faults[{i}]: {detail}") from None
                items.append(item)
            data = {**data, "faults": tuple(items)}
        return data

    def describe(self) -> str:
        """The faults in command-line syntax, comma separated ("none" if empty)."""
        return ", ".join(format_fault(f) for f in self.faults) or "none"


_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"  # unambiguous: no backtracking blow-up
#: Longest ``KIND[:VALUE]@START[-END]`` text parsed [characters].
MAX_FAULT_TEXT = 200
_FAULT_RE = re.compile(
    rf"^(?P<kind>[a-z]+)(?::(?P<value>[^@]+))?@(?P<start>{_NUMBER})(?:-(?P<end>{_NUMBER}))?$"
)


def parse_fault(text: str) -> Fault:
    """A :class:`Fault` from ``KIND[:VALUE]@START[-END]``.

    Parameters
    ----------
    text : str
        E.g. ``"stale@5"``, ``"loss:0.3@2-4"``, ``"jump:-1e-4@5"``.

    Returns
    -------
    Fault

    Raises
    ------
    ParameterError
        Bad syntax, unknown kind or invalid value (the message names them).
    """
    if not isinstance(text, str):
        raise ParameterError(f"fault {describe_value(text)}: must be a string KIND[:VALUE]@START")
    m = _FAULT_RE.match(text.strip()) if len(text) <= MAX_FAULT_TEXT else None
    if m is None:
        raise ParameterError(
            f"fault {describe_value(text)}: expected KIND[:VALUE]@START[-END], e.g. stale@5 or "
            f"loss:0.3@2-4; KIND is one of {', '.join(FAULT_KINDS)}"
        )
    kind = m["kind"]
    if kind not in FAULT_KINDS:
        allowed = ", ".join(FAULT_KINDS)
        raise ParameterError(f"fault {text!r}: kind {kind!r} is not one of {allowed}")
    data: dict = {"kind": kind, "start": float(m["start"])}
    if m["end"] is not None:
        data["end"] = float(m["end"])
    if m["value"] is not None:
        if kind not in KIND_PARAMETER:
            raise ParameterError(f"fault {text!r}: kind {kind!r} takes no :VALUE")
        try:
            data[KIND_PARAMETER[kind]] = float(m["value"])
        except ValueError:
            raise ParameterError(f"fault {text!r}: VALUE {m['value']!r} is not a number") from None
    try:
        return Fault(**data)
    except ParameterError as err:
        raise ParameterError(f"fault {text!r}: {err}") from None


def format_fault(fault: Fault) -> str:
    """``KIND[:VALUE]@START[-END]`` of a fault (``parse_fault`` reads it back).

    Parameters
    ----------
    fault : Fault
        The fault.
    """
    value = ""
    if fault.kind in KIND_PARAMETER:
        value = f":{getattr(fault, KIND_PARAMETER[fault.kind])!r}"
    end = f"-{fault.end!r}" if fault.end is not None else ""
    return f"{fault.kind}{value}@{fault.start!r}{end}"


def load_faults(path: str | Path) -> FaultSchedule:
    """A :class:`FaultSchedule` from a YAML fault file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file: a mapping with ``faults`` (a list of fault mappings) and
        optionally ``seed``.

    Returns
    -------
    FaultSchedule
    """
    p = Path(path)
    data = read_yaml_file(p, "fault file")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParameterError(
            f"fault file {str(p)!r}: top level must be a mapping (faults, seed), not "
            f"{describe_value(data)}"
        )
    try:
        return FaultSchedule(**data)
    except ParameterError as err:
        raise ParameterError(f"fault file {str(p)!r}: {err}") from None


class FaultInjector:
    """Applies a :class:`FaultSchedule` to what the hardware reports and receives.

    Parameters
    ----------
    schedule : FaultSchedule
        The faults; random draws use ``numpy.random.default_rng(schedule.seed)``.
    """

    def __init__(self, schedule: FaultSchedule | None = None) -> None:
        self.schedule = schedule or FaultSchedule()
        self.faults = self.schedule.faults
        self.rng = np.random.default_rng(self.schedule.seed)
        self._last: tuple[float, float] | None = None
        self.counts = {"positions_lost": 0, "positions_delayed": 0, "commands_lost": 0,
                       "commands_ignored": 0}  # fmt: skip

    def _active(self, kind: str, t: float) -> Fault | None:
        for f in self.faults:
            if f.kind == kind and f.active(t):
                return f
        return None

    def sensor(self, t: float, t_sample: float, y: float) -> tuple[float, float]:
        """The reported ``(sample time [s], position [m])`` of a true sample.

        Parameters
        ----------
        t : float
            Fault-clock time [s].
        t_sample : float
            True sample time [s] (hardware clock).
        y : float
            Encoder reading [m].
        """
        if not self.faults:
            return t_sample, y
        for f in self.faults:
            if f.kind == "jump" and f.active(t):
                y = y + f.offset
        if self._active("nan", t) is not None:
            y = math.nan
        if self._active("stale", t) is not None and self._last is not None:
            return self._last
        self._last = (t_sample, y)
        return self._last

    def position_latency(self, t: float) -> float | None:
        """Latency [s] of the position packet sent at ``t``; None: lost.

        Parameters
        ----------
        t : float
            Fault-clock time [s].
        """
        if not self.faults:
            return 0.0
        loss = self._active("loss", t)
        if loss is not None and self.rng.random() < loss.probability:
            self.counts["positions_lost"] += 1
            return None
        latency = 0.0
        for f in self.faults:
            if f.kind == "delay" and f.active(t):
                latency += f.delay + (self.rng.uniform(0.0, f.jitter) if f.jitter > 0 else 0.0)
        if latency > 0.0:
            self.counts["positions_delayed"] += 1
        return latency

    def command_lost(self, t: float) -> bool:
        """True if the command packet arriving at ``t`` is lost.

        Parameters
        ----------
        t : float
            Fault-clock time [s].
        """
        loss = self._active("loss", t) if self.faults else None
        if loss is not None and self.rng.random() < loss.probability:
            self.counts["commands_lost"] += 1
            return True
        return False

    def applied_command(self, t: float, u: float) -> float:
        """The command [V] the amplifier applies when asked for ``u``.

        Parameters
        ----------
        t : float
            Fault-clock time [s].
        u : float
            Requested command [V].
        """
        if self.faults and self._active("amplifier", t) is not None:
            self.counts["commands_ignored"] += 1
            return 0.0
        return u
