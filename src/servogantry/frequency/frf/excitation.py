"""Periodic multisine excitation on the FFT grid of one period, and the traverse reference.

A period holds ``N`` samples of ``Ts``; every tone sits on a bin ``k`` of its
FFT (frequency ``k / (N Ts)``), so each recorded period holds every tone a
whole number of times and nothing leaks between bins. Phases start
from Schroeder's rule for an arbitrary amplitude spectrum::

    phi_k = -2 pi sum_{l < k} (k - l) p_l,    p_l = A_l^2 / sum A^2

and are refined by clipping iterations (:func:`refine_phases`): for
log-spaced tones the rule alone leaves a crest factor near 4.

**Amplitudes** (:func:`shaped_multisine`): the tones are shaped by the
inverse of a response ``G`` of the nominal stage (velocity per volt while
sliding, displacement per volt in presliding), so each tone moves the
stage about equally; the peak of the predicted motion is held to a budget,
and the high tones are clamped at a common level so that the peak of the
excitation itself stays within a voltage budget. Both budgets are met with
equality (the clamp is found by bisection).

:class:`Traverse` is the constant-velocity reference of the sliding regime:
a smooth start from rest, then ``velocity`` for good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydantic import Field

from servogantry.models.base import ParameterError
from servogantry.simulation.trajectories.base import Trajectory

#: Clipping iterations of :func:`refine_phases`, and the clip level [times the rms].
REFINE_ITERATIONS, CLIP_RMS = 150, 1.5

__all__ = [
    "Multisine",
    "Traverse",
    "refine_phases",
    "schroeder_phases",
    "shaped_multisine",
    "tone_bins",
]


@dataclass(frozen=True)
class Multisine:
    """A periodic multisine on the FFT grid of one period.

    Parameters
    ----------
    Ts : float
        Sample period [s].
    period_samples : int
        Samples per period ``N``.
    bins : ndarray of int
        FFT bins of the tones (``1 <= k < N / 2``), increasing.
    amplitudes : ndarray
        Tone amplitudes [V].
    phases : ndarray
        Tone phases [rad] (cosines).
    """

    Ts: float
    period_samples: int
    bins: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray

    @property
    def period(self) -> float:
        """Length of one period [s]."""
        return self.period_samples * self.Ts

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Tone frequencies [Hz]."""
        return self.bins / self.period

    def one_period(self) -> np.ndarray:
        """One period of the waveform [V], shape ``(N,)``."""
        return _waveform(self.period_samples, self.bins, self.amplitudes * np.exp(1j * self.phases))

    @property
    def peak(self) -> float:
        """Largest ``|r|`` over a period [V]."""
        return float(np.max(np.abs(self.one_period())))

    def signal(self, n: int, start: int = 0, fade: int = 0) -> np.ndarray:
        """``n`` samples [V]: zero before sample ``start``, then the periodic waveform
        (phase-locked to sample 0) faded in by a raised cosine over ``fade`` samples."""
        one = self.one_period()
        out = np.resize(one, n)
        window = np.zeros(n)
        window[start:] = 1.0
        if fade > 0:
            ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(fade) / fade)
            stop = min(n, start + fade)
            window[start:stop] = ramp[: stop - start]
        return out * window


def _waveform(n: int, bins: np.ndarray, phasors: np.ndarray) -> np.ndarray:
    """``sum_k |c_k| cos(2 pi k m / n + arg c_k)`` for ``m = 0..n-1``."""
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[bins] = phasors * (n / 2.0)
    return np.fft.irfft(spectrum, n)


def tone_bins(
    period_samples: int,
    Ts: float,
    f_min: float,
    f_max: float,
    n_tones: int,
    exclude_hz: tuple[float, ...] = (),
) -> np.ndarray:
    """Distinct FFT bins of log-spaced tones from ``f_min`` to ``f_max`` [Hz].

    Parameters
    ----------
    period_samples : int
        Samples per period ``N``.
    Ts : float
        Sample period [s].
    f_min, f_max : float
        Band [Hz]; ``f_max`` below the Nyquist frequency ``1 / (2 Ts)``.
    n_tones : int
        Log-spaced tones asked for (fewer remain where the grid is coarser).
    exclude_hz : tuple of float
        Frequencies [Hz] whose bins carry no tone (a periodic disturbance's).

    Returns
    -------
    ndarray of int
    """
    df = 1.0 / (period_samples * Ts)
    lo = max(1, math.ceil(f_min / df - 1e-9))
    hi = min(math.floor(f_max / df + 1e-9), (period_samples - 1) // 2)
    if hi < lo:
        raise ParameterError(
            f"no tone between f_min = {f_min:g} Hz and f_max = {f_max:g} Hz on the grid of "
            f"{df:g} Hz (period {period_samples * Ts:g} s)"
        )
    grid = np.unique(np.round(np.geomspace(lo, hi, max(int(n_tones), 1))).astype(int))
    skip = {round(f / df) for f in exclude_hz if abs(f / df - round(f / df)) < 1e-6}
    return np.array([k for k in grid if k not in skip], dtype=int)


def schroeder_phases(amplitudes: np.ndarray) -> np.ndarray:
    """Schroeder's phases for the amplitude spectrum ``amplitudes`` (module docstring) [rad]."""
    a = np.asarray(amplitudes, dtype=float)
    power = a * a / np.sum(a * a)
    k = np.arange(a.size)
    # phi_k = -2 pi sum_{l<k} (k - l) p_l = -2 pi (k C_k - D_k), C, D cumulative sums before k
    c = np.concatenate(([0.0], np.cumsum(power)[:-1]))
    d = np.concatenate(([0.0], np.cumsum(k * power)[:-1]))
    return np.mod(-2.0 * np.pi * (k * c - d), 2.0 * np.pi)


def _peaks(n: int, bins: np.ndarray, amps: np.ndarray, response: np.ndarray) -> tuple:
    """(peak of the excitation [V], peak of the predicted motion) of amplitudes ``amps``."""
    phases = np.exp(1j * schroeder_phases(amps))
    return (
        float(np.max(np.abs(_waveform(n, bins, amps * phases)))),
        float(np.max(np.abs(_waveform(n, bins, amps * response * phases)))),
    )


def shaped_multisine(
    period_samples: int,
    Ts: float,
    bins: np.ndarray,
    response: np.ndarray,
    motion_budget: float,
    voltage_budget: float,
    peak: float | None = None,
) -> Multisine:
    """The multisine whose predicted motion and voltage peaks meet the budgets.

    Parameters
    ----------
    period_samples : int
        Samples per period.
    Ts : float
        Sample period [s].
    bins : ndarray of int
        Tone bins.
    response : ndarray of complex
        The nominal response of the limited motion per volt at the tones
        (e.g. [m/s/V] or [m/V]).
    motion_budget : float
        Largest predicted ``|motion|`` (in the unit of ``response`` times V); > 0.
    voltage_budget : float
        Largest excitation ``|r|`` [V]; > 0.
    peak : float, optional
        Excitation peak [V] asked for instead: the shape is kept, scaled to it
        (no budget applied).

    Returns
    -------
    Multisine
    """
    gc = np.asarray(response, dtype=complex)
    g = np.abs(gc)
    if not np.all(np.isfinite(g)) or not np.all(g > 0):
        raise ParameterError("the nominal response must be finite and nonzero at every tone")
    shape = 1.0 / g
    shape /= shape.max()

    def scaled(clamp: float) -> tuple[np.ndarray, float]:
        amps = np.minimum(shape, clamp)
        volts, motion = _peaks(period_samples, bins, amps, gc)
        return amps, min(voltage_budget / volts, motion_budget / motion)

    amps, scale = scaled(1.0)
    if _peaks(period_samples, bins, amps * scale, gc)[1] < motion_budget * (1.0 - 1e-6):
        # the voltage binds: clamp the high tones until the motion budget binds as well
        lo, hi = float(shape.min()), 1.0
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            a, s = scaled(mid)
            voltage_binds = _peaks(period_samples, bins, a * s, gc)[1] < motion_budget * 0.999
            lo, hi = (lo, mid) if voltage_binds else (mid, hi)
        amps, scale = scaled(lo)
    amps = amps * scale
    phases = refine_phases(period_samples, bins, amps, gc)
    c = np.exp(1j * phases)
    volts = float(np.max(np.abs(_waveform(period_samples, bins, amps * c))))
    motion = float(np.max(np.abs(_waveform(period_samples, bins, amps * gc * c))))
    amps = amps * (
        peak / volts if peak is not None else min(voltage_budget / volts, motion_budget / motion)
    )
    return Multisine(Ts, int(period_samples), np.asarray(bins, dtype=int), amps, phases)


def refine_phases(
    n: int,
    bins: np.ndarray,
    amplitudes: np.ndarray,
    response: np.ndarray,
    iterations: int = REFINE_ITERATIONS,
) -> np.ndarray:
    """Schroeder's phases refined by clipping: lower peaks of the motion and the voltage.

    Each iteration clips the motion waveform (every third one the voltage
    waveform) at 1.5 times its rms and keeps the phases of the clipped
    signal's tones (amplitudes unchanged): for log-spaced tones Schroeder's
    rule alone leaves a crest factor near 4, this brings the motion's near 2.
    """
    phases = schroeder_phases(amplitudes)
    for i in range(iterations):
        gain = np.ones(bins.size) if i % 3 == 2 else np.asarray(response)
        w = _waveform(n, bins, amplitudes * gain * np.exp(1j * phases))
        lim = CLIP_RMS * math.sqrt(float(np.mean(w * w)))
        phases = np.angle(np.fft.rfft(np.clip(w, -lim, lim))[bins]) - np.angle(gain)
    return np.mod(phases, 2.0 * np.pi)


class Traverse(Trajectory):
    """Constant-velocity traverse: at rest at ``start``, then ``velocity`` for good.

    The velocity rises as ``velocity (1 - cos(pi t / ramp_time)) / 2`` over
    ``ramp_time`` (no jerk step), then stays; the position is its integral.

    Parameters
    ----------
    start : float
        Initial position [m].
    velocity : float
        Traverse velocity [m/s]; > 0.
    ramp_time : float
        Duration of the smooth start [s]; > 0.
    """

    kind: ClassVar[str] = "traverse"
    start: float = Field(0.0, description="initial position [m]")
    velocity: float = Field(0.02, gt=0, description="traverse velocity [m/s]")
    ramp_time: float = Field(0.1, gt=0, description="smooth start [s]")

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
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        v, tr = self.velocity, self.ramp_time
        ramp = (t >= 0) & (t < tr)
        after = t >= tr
        w = np.pi / tr
        out = np.zeros((t.size, 3))
        out[:, 0] = self.start
        out[ramp, 0] += v * (t[ramp] / 2 - np.sin(w * t[ramp]) / (2 * w))
        out[ramp, 1] = v * (1 - np.cos(w * t[ramp])) / 2
        out[ramp, 2] = v * w * np.sin(w * t[ramp]) / 2
        out[after, 0] += v * (t[after] - tr / 2)
        out[after, 1] = v
        return out

    def end_position(self, duration: float) -> float:
        """Position reached at ``duration`` [s] (after the ramp) [m]."""
        return self.start + self.velocity * (max(duration, self.ramp_time) - self.ramp_time / 2)
