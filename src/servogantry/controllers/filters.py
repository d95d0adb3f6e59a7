"""Loop-shaping filters on the command: notches and low-passes, compiled.

A chain of second-order sections (``command_filters`` of a scenario) acts
on the controller's command before the amplifier's clip ``|u| <= u_max``.
Each section is designed in continuous time and discretised with the
bilinear (Tustin) transform, prewarped at its own frequency, so a notch's
depth and a low-pass's corner sit exactly where they are asked for:

- ``notch``: ``(s^2 + 2 zeta_z w s + w^2) / (s^2 + 2 zeta_p w s + w^2)`` with
  ``zeta_p = width`` and ``zeta_z = width 10^(depth_db / 20)``; unity gain
  far from ``w``, ``depth_db`` at ``w``.
- ``low-pass``: ``w / (s + w)`` (order 1) or ``w^2 / (s^2 + 2 zeta w s + w^2)``
  (order 2); unity DC gain.

**Saturation, anti-windup, filter memory.** The chain's output is affine in
its input at each sample: ``u_f = g c + h`` (``g`` the product of the
sections' ``b0``, ``h`` from their memory). :func:`filter_window` inverts it:
the window ``[u_low, u_high]`` of controller commands ``c`` whose filtered
command (plus any excitation added after the chain) stays within
``+-u_max``. The loop hands the window to the law (its state entries
``u_low``, ``u_high``), which clips its command to it instead of to
``+-u_max``: a clipped law therefore sees exactly when the *filtered*
command clips (its anti-windup and adaptation freeze follow the applied
command), the filtered command equals ``clip(F(c))``, and the filters'
memory holds what was applied (no windup inside the chain). Without
filters the window is ``+-u_max`` and nothing changes.

Packed layout (:func:`pack_filters`): ``[n, (b0, b1, b2, a1, a2) per
section]``; state ``[w1, w2]`` per section (transposed direct form II).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar, Literal

import numba as nb
import numpy as np
from pydantic import Field

from servogantry.compiled import INLINE
from servogantry.models.base import ParameterError, Params

#: Entries per section in the packed chain.
SECTION = 5
#: Most sections in a chain.
MAX_SECTIONS = 16
#: What the window entries of every built-in law's state are (their ``FIELD_DOCS``).
WINDOW_DOCS = {
    "u_low": "lower end of the command clip: -u_max, or raised so that the filtered command "
    "stays within +-u_max [V], controllers.filters",
    "u_high": "upper end of the command clip: u_max, or lowered so that the filtered command "
    "stays within +-u_max [V], controllers.filters",
}


class Notch(Params):
    """Second-order notch on the command (prewarped Tustin).

    Parameters
    ----------
    frequency_hz : float
        Centre frequency [Hz]; > 0 and below the Nyquist frequency ``1 / (2 Ts)``.
    width : float
        Damping ratio ``zeta_p`` of the poles [-]: the notch's relative width; in (0, 1].
    depth_db : float
        Gain at the centre frequency [dB]; < 0. Default -40 dB.
    """

    kind: ClassVar[str] = "notch"
    frequency_hz: float = Field(gt=0, description="centre frequency [Hz]")
    width: float = Field(0.2, gt=0, le=1, description="pole damping ratio [-]")
    depth_db: float = Field(-40.0, lt=0, ge=-200, description="gain at the centre [dB]")

    def continuous(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """``(num, den)`` coefficients of ``s^2, s, 1``."""
        w = 2.0 * math.pi * self.frequency_hz
        zp = self.width
        zz = zp * 10.0 ** (self.depth_db / 20.0)
        return (1.0, 2.0 * zz * w, w * w), (1.0, 2.0 * zp * w, w * w)


class LowPass(Params):
    """First- or second-order low-pass with unity DC gain (prewarped Tustin).

    Parameters
    ----------
    frequency_hz : float
        Corner frequency [Hz]; > 0 and below the Nyquist frequency.
    order : {1, 2}
        Filter order. Default 2.
    damping_ratio : float
        ``zeta`` of the second-order section [-]; in (0, 1]. Default 0.707.
    """

    kind: ClassVar[str] = "low-pass"
    frequency_hz: float = Field(gt=0, description="corner frequency [Hz]")
    order: Literal[1, 2] = Field(2, description="filter order")
    damping_ratio: float = Field(1.0 / math.sqrt(2.0), gt=0, le=1, description="zeta [-]")

    def continuous(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """``(num, den)`` coefficients of ``s^2, s, 1``."""
        w = 2.0 * math.pi * self.frequency_hz
        if self.order == 1:
            return (0.0, 0.0, w), (0.0, 1.0, w)
        return (0.0, 0.0, w * w), (1.0, 2.0 * self.damping_ratio * w, w * w)


CommandFilter = Notch | LowPass
#: Filters by the ``kind`` used in scenario files.
FILTER_KINDS: dict[str, type[Params]] = {cls.kind: cls for cls in (Notch, LowPass)}


def filter_from_dict(data, field: str = "command_filters") -> CommandFilter:
    """A filter from ``{kind: notch|low-pass, ...}`` (or a filter itself)."""
    if isinstance(data, Notch | LowPass):
        return data
    if not isinstance(data, dict):
        raise ParameterError(f"{field}: each filter is a mapping with a kind, got {data!r}")
    data = dict(data)
    kind = data.pop("kind", None)
    if kind not in FILTER_KINDS:
        raise ParameterError(f"{field}.kind = {kind!r}: must be one of {sorted(FILTER_KINDS)}")
    try:
        FILTER_KINDS[kind].check_keys(data)
        return FILTER_KINDS[kind](**data)
    except ParameterError as err:
        raise ParameterError(f"{field}: {err}") from None


def tustin_section(filt: CommandFilter, Ts: float) -> np.ndarray:
    """``[b0, b1, b2, a1, a2]`` of ``filt`` discretised by the bilinear transform,
    prewarped at its frequency (``a0 = 1``)."""
    (n2, n1, n0), (d2, d1, d0) = filt.continuous()
    w = 2.0 * math.pi * filt.frequency_hz
    c = w / math.tan(w * Ts / 2.0)
    c2 = c * c
    a0 = d2 * c2 + d1 * c + d0
    b = [n2 * c2 + n1 * c + n0, 2.0 * (n0 - n2 * c2), n2 * c2 - n1 * c + n0]
    a = [2.0 * (d0 - d2 * c2), d2 * c2 - d1 * c + d0]
    if d2 == 0.0 and n2 == 0.0:  # first order: (n1 s + n0) / (d1 s + d0)
        b = [n1 * c + n0, n0 - n1 * c, 0.0]
        a = [d0 - d1 * c, 0.0]
    return np.array([b[0] / a0, b[1] / a0, b[2] / a0, a[0] / a0, a[1] / a0])


def pack_filters(filters: Sequence[CommandFilter], Ts: float, field: str = "command_filters"):
    """The chain packed for the compiled loop, and its zero state.

    Raises :class:`ParameterError` naming the filter for a frequency at or
    above the Nyquist frequency ``1 / (2 Ts)``, or too many sections."""
    filters = [filter_from_dict(f, f"{field}[{i}]") for i, f in enumerate(filters)]
    if len(filters) > MAX_SECTIONS:
        raise ParameterError(f"{field}: {len(filters)} filters given, at most {MAX_SECTIONS}")
    nyquist = 0.5 / Ts
    packed = [float(len(filters))]
    for i, f in enumerate(filters):
        if not f.frequency_hz < nyquist:
            raise ParameterError(
                f"{field}[{i}].frequency_hz = {f.frequency_hz:g} Hz: must be below the Nyquist "
                f"frequency {nyquist:g} Hz (Ts = {Ts:g} s)"
            )
        packed += tustin_section(f, Ts).tolist()
    return np.array(packed, dtype=np.float64), np.zeros(max(1, 2 * len(filters)))


def chain_response(packed: np.ndarray, frequency_hz, Ts: float) -> np.ndarray:
    """Complex response of a packed chain at ``frequency_hz`` [Hz] (``z = e^{j w Ts}``)."""
    z = np.exp(1j * 2.0 * np.pi * np.asarray(frequency_hz, dtype=float) * Ts)
    h = np.ones_like(z)
    for i in range(int(packed[0])):
        b0, b1, b2, a1, a2 = packed[1 + SECTION * i : 1 + SECTION * (i + 1)]
        zi = 1.0 / z
        h = h * (b0 + b1 * zi + b2 * zi * zi) / (1.0 + a1 * zi + a2 * zi * zi)
    return h


@nb.njit(**INLINE)
def filter_window(fp, fs, u_max, offset):
    """The window ``(u_low, u_high)`` of commands ``c`` whose filtered command
    plus ``offset`` (an excitation added after the chain) stays within
    ``+-u_max`` (module docstring); the chain's state is not changed."""
    g = 1.0
    h = 0.0
    for i in range(int(fp[0])):
        b0 = fp[1 + SECTION * i]
        h = b0 * h + fs[2 * i]
        g = b0 * g
    h = h + offset
    return (-u_max - h) / g, (u_max - h) / g


@nb.njit(**INLINE)
def filter_apply(fp, fs, x):
    """One sample of the chain on input ``x``; updates its state, returns the output."""
    for i in range(int(fp[0])):
        j = 1 + SECTION * i
        b0 = fp[j]
        b1 = fp[j + 1]
        b2 = fp[j + 2]
        a1 = fp[j + 3]
        a2 = fp[j + 4]
        w1 = fs[2 * i]
        w2 = fs[2 * i + 1]
        y = b0 * x + w1
        fs[2 * i] = b1 * x - a1 * y + w2
        fs[2 * i + 1] = b2 * x - a2 * y
        x = y
    return x


@nb.njit(**INLINE)
def set_window(cs, window_index, fp, fs, u_max, offset):
    """Write the window of :func:`filter_window` into the law's state entries
    ``u_low, u_high`` (at ``window_index``; -1: the law has none) before its
    step; returns it."""
    lo, hi = filter_window(fp, fs, u_max, offset)
    if window_index >= 0:
        cs[window_index] = lo
        cs[window_index + 1] = hi
    return lo, hi


@nb.njit(**INLINE)
def shape_command(c, lo, hi, fp, fs, offset, u_max):
    """The applied command from the law's command ``c``: limited to the window
    ``[lo, hi]`` (a law with a window is already), filtered, ``offset`` added,
    clipped to ``+-u_max`` (catches the window's rounding)."""
    c = min(max(c, lo), hi)
    u = filter_apply(fp, fs, c) + offset
    return min(max(u, -u_max), u_max)
