"""Frequency responses from whole periods of a periodic excitation.

With the excitation ``r`` added at the plant input, ``u`` the applied
command and ``y`` the encoder sample, over each period ``p`` (after the
transient periods) the FFTs ``U_p``, ``Y_p``, ``R`` at the excited bins
give::

    S = U / R,    PS = Y / R,    P = PS / S = Y / U,    L = 1 / S - 1,    T = 1 - S

with ``U``, ``Y`` the averages over the periods (``R`` is the same in each).
Sign convention: the loop is ``u = r - C y`` (negative feedback of the
controller ``C`` on the encoder), so ``S = 1 / (1 + L)`` with ``L = C P``
(any command filter included in ``C``); a stable loop with positive margins
has ``L`` passing above ``-1`` on the Nyquist plot.

**Coherence** of ``P`` per bin, across the ``n`` averaged periods:
``|sum U_p* Y_p|^2 / (sum |U_p|^2 sum |Y_p|^2)``: 1 for a noise-free,
settled, linear response; lower where noise, leakage or a nonlinearity
changes the response from period to period.

**Trends.** A traverse makes the position (and, with a spring ``K``, the
command) grow linearly; a linear trend over the record is removed first:
its slope follows exactly from the means of the periods (a periodic signal
has the same mean in each).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from servogantry.models.base import ParameterError

__all__ = ["PeriodicEstimate", "detect_period", "estimate_periodic", "period_spectra"]

#: Autocorrelation a lag must reach to count as the excitation's period (:func:`detect_period`).
PERIODIC_CORRELATION = 0.99


def period_spectra(
    x: np.ndarray, period_samples: int, transient_periods: int, periods: int
) -> np.ndarray:
    """FFTs of the ``periods`` whole periods after ``transient_periods``, trend removed.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The signal; at least ``(transient_periods + periods) * period_samples`` samples.
    period_samples : int
        Samples per period ``N``.
    transient_periods, periods : int
        Periods dropped, periods kept (>= 2 for the trend).

    Returns
    -------
    ndarray, shape (periods, N // 2 + 1)
        ``rfft`` of each period scaled by ``2 / N`` (a tone's amplitude and phase).
    """
    n = int(period_samples)
    seg = np.asarray(x, dtype=float)[transient_periods * n : (transient_periods + periods) * n]
    if seg.size < periods * n:
        raise ParameterError(
            f"{seg.size} samples after {transient_periods} transient periods: fewer than "
            f"{periods} periods of {n} samples"
        )
    blocks = seg.reshape(periods, n)
    if periods >= 2:
        slope = np.polyfit(np.arange(periods), blocks.mean(axis=1), 1)[0] / n
        blocks = blocks - slope * np.arange(periods * n).reshape(periods, n)
    return np.fft.rfft(blocks, axis=1) * (2.0 / n)


@dataclass(frozen=True)
class PeriodicEstimate:
    """Averaged spectra at the excited bins and the responses built from them.

    Attributes
    ----------
    bins : ndarray of int
        FFT bins of the excited tones.
    frequencies_hz : ndarray
        Their frequencies [Hz].
    U, Y : ndarray of complex
        Averaged command [V] and encoder [m] amplitudes.
    R : ndarray of complex or None
        Excitation amplitudes [V] (None: not known).
    coherence : ndarray
        Coherence of ``P`` across the periods (module docstring).
    """

    bins: np.ndarray
    frequencies_hz: np.ndarray
    U: np.ndarray
    Y: np.ndarray
    R: np.ndarray | None
    coherence: np.ndarray

    @property
    def plant(self) -> np.ndarray:
        """``P = Y / U`` [m/V]."""
        return self.Y / self.U

    @property
    def sensitivity(self) -> np.ndarray:
        """``S = U / R`` [-]."""
        self._need_r()
        return self.U / self.R

    @property
    def process_sensitivity(self) -> np.ndarray:
        """``PS = Y / R`` [m/V]."""
        self._need_r()
        return self.Y / self.R

    @property
    def open_loop(self) -> np.ndarray:
        """``L = 1 / S - 1`` [-]."""
        return 1.0 / self.sensitivity - 1.0

    @property
    def complementary(self) -> np.ndarray:
        """``T = 1 - S`` [-]."""
        return 1.0 - self.sensitivity

    def _need_r(self) -> None:
        if self.R is None:
            raise ParameterError("loop quantities need the excitation r (not given)")


def estimate_periodic(
    u: np.ndarray,
    y: np.ndarray,
    r: np.ndarray | None,
    period_samples: int,
    Ts: float,
    bins: np.ndarray,
    transient_periods: int,
    periods: int,
) -> PeriodicEstimate:
    """Average ``periods`` whole periods after ``transient_periods`` at ``bins``.

    Parameters
    ----------
    u, y : ndarray, shape (n,)
        Applied command [V] and encoder sample [m] at each sample.
    r : ndarray, shape (n,) or None
        The excitation [V] at each sample (None: plant only).
    period_samples : int
        Samples per period.
    Ts : float
        Sample period [s].
    bins : ndarray of int
        Excited bins.
    transient_periods, periods : int
        Periods dropped, then periods averaged (>= 2).

    Returns
    -------
    PeriodicEstimate
    """
    if periods < 2:
        raise ParameterError(f"periods = {periods}: at least 2 are averaged (for the coherence)")
    spectra = [
        None
        if x is None
        else period_spectra(x, period_samples, transient_periods, periods)[:, bins]
        for x in (u, y, r)
    ]
    su, sy, sr = spectra
    cross = np.abs(np.sum(np.conj(su) * sy, axis=0)) ** 2
    power = np.sum(np.abs(su) ** 2, axis=0) * np.sum(np.abs(sy) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        coherence = np.where(power > 0, cross / power, 0.0)
    return PeriodicEstimate(
        bins=np.asarray(bins, dtype=int),
        frequencies_hz=np.asarray(bins) / (period_samples * Ts),
        U=su.mean(axis=0),
        Y=sy.mean(axis=0),
        R=None if sr is None else sr.mean(axis=0),
        coherence=np.clip(coherence, 0.0, 1.0),
    )


def detect_period(r: np.ndarray, min_samples: int = 4) -> int:
    """The excitation's period [samples]: the shortest lag at which ``r`` repeats.

    The first lag of at least ``min_samples`` at which the last half of the
    record correlates (normalised) with the window that much earlier to
    :data:`PERIODIC_CORRELATION` or more, at a local maximum: the last half
    must hold a period and be settled (a start before the excitation, a
    fade-in, are fine).

    Parameters
    ----------
    r : ndarray, shape (n,)
        The excitation [V].
    min_samples : int
        Shortest period considered [samples].

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        No such lag up to half the record (give the period).
    """
    x = np.asarray(r, dtype=float)
    x = x - x.mean()
    n = x.size
    if n < 4 * min_samples or not np.any(x):
        raise ParameterError("the excitation is too short or constant: give the period")
    w = n // 2  # the last half (settled) against each earlier window of its length
    size = 1 << int(np.ceil(np.log2(2 * n)))
    cc = np.fft.irfft(np.fft.rfft(x, size) * np.conj(np.fft.rfft(x[n - w :], size)), size)
    lags = np.arange(n - w + 1)
    c = np.concatenate(([0.0], np.cumsum(x * x)))
    energy = (c[n - lags] - c[n - w - lags]) * (c[n] - c[n - w])
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(energy > 0, cc[n - w - lags] / np.sqrt(energy), 0.0)
    below = np.flatnonzero(rho[1:] < PERIODIC_CORRELATION)  # past the main lobe at lag 0
    start = max(min_samples, int(below[0]) + 1 if below.size else rho.size)
    for lag in range(start, rho.size - 1):
        if rho[lag] >= PERIODIC_CORRELATION and rho[lag] >= max(rho[lag - 1], rho[lag + 1]):
            return lag
    raise ParameterError(
        "no period found in the excitation (it does not repeat within half the record): "
        "give the period"
    )
