"""Checks applied to every fit: noise level, goodness of fit, split agreement, signs.

- :func:`noise_level`: the RMS of a measured signal's part above a cut-off
  (its zero-phase high-pass residual), the noise the fit cannot explain.
- :func:`goodness_of_fit`: a warning when the residual RMS is well above the
  noise level in the fit's band (the model misses something).
- :func:`split_check`: the fit repeated on parts of the data (halves, each
  direction, segments); a parameter whose estimates disagree beyond their
  combined 95 % intervals is UNRELIABLE, with the numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from servogantry.identification.fitting.report import (
    CONFIDENCE,
    UNRELIABLE,
    Estimate,
)
from servogantry.lazy import lazy_module

signal = lazy_module("scipy.signal")  # imported on first use

__all__ = ["goodness_of_fit", "lowpass", "noise_level", "split_check"]

#: Residual RMS above this many times the noise level in the fit's band: a warning.
MAX_NOISE_RATIO = 3.0
#: Parts that differ by less than this fraction of the value agree, whatever their
#: intervals (a friction model is not good to better than that; the intervals of a
#: long record are far narrower than its systematic errors).
SPLIT_RELEVANCE = 0.01


def lowpass(x: np.ndarray, cutoff_hz: float, Ts: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass (``sosfiltfilt``) of ``x`` at ``cutoff_hz``."""
    nyq = 0.5 / Ts
    wn = min(cutoff_hz / nyq, 0.99)
    sos = signal.butter(order, wn, output="sos")
    pad = min(x.size - 1, 3 * (2 * len(sos) + 1) * 10)
    return signal.sosfiltfilt(sos, x, padlen=pad)


def noise_level(x: np.ndarray, cutoff_hz: float, Ts: float) -> float:
    """RMS of ``x`` above ``cutoff_hz`` [unit of x]: ``x`` less its zero-phase low-pass."""
    x = np.asarray(x, dtype=np.float64)
    if x.size < 20:
        return 0.0
    hp = x - lowpass(x, cutoff_hz, Ts)
    n = max(x.size // 50, 1)
    return float(np.sqrt(np.mean(hp[n:-n] ** 2)))


def goodness_of_fit(
    residual_rms: float, noise_rms: float, band_fraction: float, unit: str, context: str
) -> tuple[float, str | None]:
    """``(ratio, warning or None)`` of the residual RMS to the noise left in the fit's band.

    ``noise_rms`` is the RMS of the measured signal above the cut-off
    (:func:`noise_level`), ``band_fraction`` the share of the spectrum the fit
    keeps (``cutoff / Nyquist``): white noise leaves ``noise_rms sqrt(f / (1 -
    f))`` in the band.
    """
    f = min(max(band_fraction, 1e-6), 0.999)
    in_band = noise_rms * math.sqrt(f / (1.0 - f))
    if not in_band > 0:
        return math.inf if residual_rms > 0 else 1.0, None
    ratio = residual_rms / in_band
    if ratio > MAX_NOISE_RATIO:
        return ratio, (
            f"{context}: residual RMS {residual_rms:.4g} {unit} is {ratio:.3g} times the noise "
            f"level {in_band:.4g} {unit} in the fit's band: the model misses part of the "
            "record (unmodelled dynamics, a wrong friction shape, or a bad segment)"
        )
    return ratio, None


def split_check(
    estimates: dict[str, Estimate],
    parts: Mapping[str, Mapping[str, Estimate]],
    names: Sequence[str],
    context: str,
) -> tuple[dict[str, Estimate], list[str], dict[str, dict[str, float]]]:
    """Mark UNRELIABLE each parameter whose estimates on two parts disagree.

    Two estimates disagree when ``|a - b|`` exceeds the sum of their 95 %
    half-widths and :data:`SPLIT_RELEVANCE` (1 %) of the whole fit's value. A
    part that does not identify a parameter (one direction only, too short) is
    left out of its comparison.

    Parameters
    ----------
    estimates : dict of str to Estimate
        The whole-record fit.
    parts : mapping of str to mapping of str to Estimate
        Each part's fit, by a label (``"first half"``, ``"v > 0"``).
    names : sequence of str
        The parameters to compare.
    context : str
        Prefix of the messages.

    Returns
    -------
    estimates : dict of str to Estimate
        A copy with the disagreeing parameters flagged.
    messages : list of str
    values : dict of str to dict of str to float
        Each part's estimates, for the report.
    """
    out = dict(estimates)
    messages: list[str] = []
    values = {
        label: {n: float(p[n].value) for n in names if n in p and p[n].identified}
        for label, p in parts.items()
    }
    labels = list(parts)
    for n in names:
        if n not in out or out[n].nuisance or out[n].status != "identified":
            continue
        have = [(lb, parts[lb][n]) for lb in labels if n in parts[lb] and parts[lb][n].identified]
        worst = None
        for i in range(len(have)):
            for j in range(i + 1, len(have)):
                (la, a), (lb, b) = have[i], have[j]
                half = 0.5 * ((a.high - a.low) + (b.high - b.low))
                gap = abs(a.value - b.value)
                floor = SPLIT_RELEVANCE * abs(out[n].value)
                if gap > max(half, floor) and (worst is None or gap / half > worst[0]):
                    worst = (gap / half, la, a, lb, b)
        if worst is not None:
            _, la, a, lb, b = worst
            note = (
                f"the split check disagrees: {a.value:.4g} {a.unit} on the {la} and "
                f"{b.value:.4g} {b.unit} on the {lb}, {abs(a.value - b.value):.3g} apart, "
                f"beyond their combined {CONFIDENCE:.0%} half-widths "
                f"{0.5 * ((a.high - a.low) + (b.high - b.low)):.3g}"
            )
            out[n] = out[n].flagged(UNRELIABLE, note)
            messages.append(f"{context}: {n} is UNRELIABLE: {note}")
    return out, messages, values
