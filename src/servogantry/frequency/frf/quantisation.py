"""The encoder's quantisation in an FRF: the floor it sets per line, the lines it biases,
and a traverse that lets the coherence see it.

**Why the coherence cannot always see it.** The encoder rounds the position
to steps ``q``; its error ``e = y - x`` is at most ``q / 2``. While the
traverse moves the stage through many steps per sample, ``e`` is like a
white noise of variance ``q^2 / 12``, spread evenly over the ``N / 2`` bins
of a period: ``2 q / sqrt(12 N)`` per bin (the rms of a line's amplitude). It
then repeats from one period to the next exactly when the traverse moves a
whole number of steps per period (0.02 m/s over 1 s is 200 000 steps of
0.1 µm): ``e`` is then a deterministic, periodic distortion, the same in
every period, and the coherence, which only sees what changes from period
to period, stays at 1 while the line is off.

**The default traverse** (:func:`dithering_velocity`) moves a whole number
of steps plus ``1 / P`` per period (``P`` periods averaged): period ``p``
sees the quantiser shifted by ``p / P`` of a step, so ``e`` changes from
period to period (the coherence sees it), and the average of the ``P``
shifted sawtooths is the error of a quantiser of step ``q / P`` (it
averages down).

**Floor** (:func:`quantisation_floor`). With the quantiser's phase moving
by ``phi`` steps per period (the travel per period, from the data's trend),
the averaged error of a line has the rms amplitude ``2 sqrt(V / N)``,
``V = q^2 / 12 / P^2 sum_{p, p'} rho((p - p') phi)`` with the sawtooth's
autocorrelation ``rho(d) = 1 - 6 d (1 - d)`` (``d`` the fractional part): ``V = q^2 /
12`` when ``phi`` is whole (no averaging), ``q^2 / 12 / P^2`` for ``phi = 1 /
P``. A sensor noise of rms ``sigma`` adds ``4 sigma^2 / (N P)``. When the
encoder moves less than a step per sample on average (a presliding
measurement, a hold), ``e`` follows the motion and is not white: the floor
is then the largest amplitude its power can put on one line, ``q / sqrt(6)``.

**Flag.** A line whose averaged output amplitude ``|Y|`` is below
:data:`QUANTISATION_MARGIN` (20, i.e. 26 dB) times the floor is
*quantisation-limited*: its ``P = Y / U`` may be off by more than about 5 %
(0.4 dB, 3 degrees) typically, and far more at the floor. The loop's ``S``
and ``L`` see the same error through the controller (``delta S / S = C e /
r``); the flag is on the plant's output.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "QUANTISATION_MARGIN",
    "averaging_share",
    "dither_factor",
    "dithering_velocity",
    "flagged_ranges",
    "quantisation_floor",
    "quantisation_warning",
    "travel_steps",
]

#: A line is flagged when its output amplitude is below this many floors (26 dB).
QUANTISATION_MARGIN = 20.0
#: Least mean encoder motion per sample [steps] for the white model of the error.
WHITE_STEPS_PER_SAMPLE = 1.0


def _dithered_steps(steps: float, periods: int) -> float:
    """The least whole number plus ``1 / periods`` at or above ``steps``."""
    return math.ceil(steps - 1.0 / periods - 1e-9) + 1.0 / periods


def dithering_velocity(v_min: float, resolution: float, period: float, periods: int) -> float:
    """The least velocity >= ``v_min`` [m/s] that moves a whole number of encoder steps
    plus ``1 / periods`` per period (module docstring); ``v_min`` without quantisation."""
    if not resolution > 0:
        return v_min
    return _dithered_steps(v_min * period / resolution, periods) * resolution / period


def dither_factor(
    y: np.ndarray, period_samples: int, transient_periods: int, periods: int, resolution: float
) -> float | None:
    """The factor on the traverse velocity that brings the measured travel per period to a
    whole number of steps plus ``1 / periods``, or None when it need not change: no
    quantisation, or the quantiser's phases of the periods already spread as well as
    independent ones would (:func:`averaging_share` at most ``1 / periods``). A loop
    that does not track the ramp exactly (a PD against a spring ``K`` lags it by a
    growing amount) moves less than the traverse asks for."""
    if not resolution > 0:
        return None
    phi = travel_steps(y, period_samples, transient_periods, periods, resolution)
    if phi <= 0 or averaging_share(phi, periods) <= 1.0 / periods + 1e-9:
        return None
    return _dithered_steps(phi, periods) / phi


def travel_steps(
    y: np.ndarray, period_samples: int, transient_periods: int, periods: int, resolution: float
) -> float:
    """Encoder steps the measured position's linear trend moves per period (the trend of
    :func:`~servogantry.frequency.frf.estimate.period_spectra`: exact for a periodic
    response on a ramp)."""
    n = int(period_samples)
    seg = np.asarray(y, dtype=float)[transient_periods * n : (transient_periods + periods) * n]
    means = seg.reshape(periods, n).mean(axis=1)
    return float(np.polyfit(np.arange(periods), means, 1)[0] / resolution)


def averaging_share(phi: float, periods: int) -> float:
    """``V / (q^2 / 12)`` of the module docstring, for ``phi`` steps per period: 1 when the
    error repeats, ``1 / periods`` for independent periods, ``1 / periods^2`` at best."""
    p = np.arange(periods)
    d = np.mod((p[:, None] - p[None, :]) * phi, 1.0)
    return float(np.sum(1.0 - 6.0 * d * (1.0 - d))) / periods**2


def quantisation_floor(
    y: np.ndarray,
    period_samples: int,
    transient_periods: int,
    periods: int,
    resolution: float,
    noise_rms: float = 0.0,
) -> dict:
    """The encoder's floor per line of the averaged output (module docstring).

    Parameters
    ----------
    y : ndarray, shape (n,)
        The encoder reading [m] at each sample.
    period_samples, transient_periods, periods : int
        The periods (as :func:`~servogantry.frequency.frf.estimate.estimate_periodic`).
    resolution : float
        Encoder step ``q`` [m]; > 0.
    noise_rms : float
        rms of the sensor's white noise [m]; >= 0.

    Returns
    -------
    dict
        ``floor`` [m] (rms amplitude of a line's error), ``resolution``, ``noise_rms``,
        ``steps_per_period`` (the travel), ``steps_per_sample`` (mean motion),
        ``averaging_share`` (:func:`averaging_share`), ``white`` (the white model holds),
        ``repeats`` (white, and the error changes less from period to period than
        independent errors would: the coherence sees little of it), ``margin``
        (:data:`QUANTISATION_MARGIN`).
    """
    n = int(period_samples)
    q = float(resolution)
    seg = np.asarray(y, dtype=float)[transient_periods * n : (transient_periods + periods) * n]
    per_sample = float(np.mean(np.abs(np.diff(seg)))) / q
    phi = travel_steps(y, n, transient_periods, periods, q)
    share = averaging_share(phi, periods)
    white = per_sample >= WHITE_STEPS_PER_SAMPLE
    quant = 2.0 * math.sqrt(q * q / 12.0 * share / n) if white else q / math.sqrt(6.0)
    noise = 2.0 * noise_rms / math.sqrt(n * periods)
    return {
        "floor": math.hypot(quant, noise),
        "resolution": q,
        "noise_rms": float(noise_rms),
        "steps_per_period": phi,
        "steps_per_sample": per_sample,
        "averaging_share": share,
        "white": white,
        "repeats": bool(white and share > 1.0 / periods + 1e-9),
        "margin": QUANTISATION_MARGIN,
    }


def flagged_ranges(f_hz: np.ndarray, flags: np.ndarray) -> list[list[float]]:
    """Runs of consecutive flagged lines as ``[first, last]`` frequencies [Hz]."""
    out: list[list[float]] = []
    prev = False
    for f, on in zip(np.asarray(f_hz, dtype=float), np.asarray(flags, dtype=bool), strict=True):
        if on and prev:
            out[-1][1] = float(f)
        elif on:
            out.append([float(f), float(f)])
        prev = bool(on)
    return out


def _ranges_text(ranges: list[list[float]], most: int = 4) -> str:
    shown = [f"{a:.4g} Hz" if a == b else f"{a:.4g}-{b:.4g} Hz" for a, b in ranges[:most]]
    more = f" and {len(ranges) - most} more ranges" if len(ranges) > most else ""
    return ", ".join(shown) + more


def quantisation_warning(info: dict, f_hz: np.ndarray, flags: np.ndarray) -> list[str]:
    """The warnings of :func:`quantisation_floor`'s result and the flags: the flagged
    lines, and an error that repeats with the period (the coherence is blind to it)."""
    out = []
    q = info["resolution"]
    if info["repeats"]:
        out.append(
            f"the stage travels {info['steps_per_period']:.8g} encoder steps of {q:.3g} m per "
            "period, about a whole number: the quantisation error nearly repeats from period "
            "to period, and the coherence cannot see what repeats; the default --velocity "
            "moves a whole number of steps plus 1/periods"
        )
    count = int(np.sum(flags))
    if count:
        limit = 20.0 * math.log10(QUANTISATION_MARGIN)
        ranges = flagged_ranges(f_hz, flags)
        model = (
            "its error spread as white noise over the band"
            if info["white"]
            else "the encoder moves less than a step per sample: the error follows the motion"
        )
        out.append(
            f"{count} of {len(flags)} tones ({_ranges_text(ranges)}) are within {limit:.0f} dB "
            f"of the encoder's floor (step {q:.3g} m, {info['floor']:.3g} m per line: "
            f"{model}): their plant response is biased by quantisation (quantisation_limited "
            "in frf.csv); a high coherence there does not clear them; raise the excitation there "
            "or use a finer encoder"
        )
    return out
