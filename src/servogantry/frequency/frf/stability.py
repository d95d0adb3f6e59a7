"""Whether the measured loop was stable, and the warnings of a fragile one.

**An unstable loop** does not settle into the periodic response of the
excitation: it oscillates on its own (a limit cycle, often at the
amplifier's clip) or its oscillation grows. :func:`detect_oscillation`
looks at the applied command ``u`` over the measured periods (linear trend
removed, as :func:`~servogantry.frequency.frf.estimate.period_spectra`):

- its *non-periodic part* is ``u`` less its average period (the periodic
  response to the excitation, the disturbance when its sines fit the
  period, and any harmonic of them); ``non_periodic_fraction`` is that
  part's share of the power of ``u``. A stable loop leaves only noise there
  (at most 2e-3 on the built-in stages), an oscillating one most of ``u``.
- its *oscillation frequency* is the peak of the non-periodic part's
  spectrum (Hann window, a parabola through the peak bin in log power), and
  ``concentration`` the share of that part's power within 3 % of it: near
  1 for a sine, above 0.3 for a limit cycle at the clip, near 0 for noise.
- ``growth``: how many times the oscillation grows from the first measured
  period to the last, from the level at its frequency of the differences of
  successive periods (which cancel the periodic part exactly; 3 or more
  periods, else 1).

The loop is *unstable* when the non-periodic part is concentrated at one
frequency (``concentration >=`` :data:`CONCENTRATION_MIN`) that is not a
disturbance sine's, and either holds at least :data:`NON_PERIODIC_LIMIT`
of the command's power (it oscillates on its own) or grows at least
:data:`GROWTH_LIMIT` times over the measured periods while holding at least
:data:`GROWING_FRACTION_MIN` of it. Its responses are then those of an
oscillating loop, not of the stage: the margins and ``Ms`` are not given.

**A fragile loop** (stable): ``Ms`` above :data:`SENSITIVITY_PEAK_LIMIT_DB`
or a gain margin within :data:`GAIN_MARGIN_LIMIT_DB` of 0 dB (either sign:
python-control's pick is negative for a loop that becomes unstable when its
gain drops) is a warning (:func:`margin_warnings`). 6 dB is the usual
robustness limit (``Ms <= 2``: the gain margin is then at least 6 dB and
the phase margin at least 29 degrees), the one the tuner keeps.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from servogantry.frequency.frf.margins import Margins

__all__ = [
    "CONCENTRATION_MIN",
    "GAIN_MARGIN_LIMIT_DB",
    "GROWTH_LIMIT",
    "NON_PERIODIC_LIMIT",
    "SENSITIVITY_PEAK_LIMIT_DB",
    "Oscillation",
    "PlantMode",
    "detect_oscillation",
    "instability_warning",
    "margin_warnings",
    "plant_modes",
]

#: Share of the command's power that does not repeat with the excitation period from
#: which an oscillation at one frequency makes the loop unstable.
NON_PERIODIC_LIMIT = 0.2
#: Least share of the non-periodic power within :data:`PEAK_BAND` of its peak (one
#: frequency dominates: an oscillation, not noise).
CONCENTRATION_MIN = 0.25
#: Relative half-width of the band around the peak of :data:`CONCENTRATION_MIN`.
PEAK_BAND = 0.03
#: Growth of the non-periodic rms from the first to the last measured period that marks
#: a growing oscillation; with at least :data:`GROWING_FRACTION_MIN` of the power.
GROWTH_LIMIT, GROWING_FRACTION_MIN = 2.0, 0.01
#: Largest sensitivity peak Ms without a warning [dB] (Ms = 2).
SENSITIVITY_PEAK_LIMIT_DB = 6.0
#: Smallest |gain margin| without a warning [dB] (a factor of 2).
GAIN_MARGIN_LIMIT_DB = 6.0
#: A plant mode within this factor of the oscillation frequency is named as its cause.
MODE_RATIO = 1.5


@dataclass(frozen=True)
class Oscillation:
    """What :func:`detect_oscillation` found (module docstring).

    Attributes
    ----------
    unstable : bool
        The loop oscillates on its own or its oscillation grows.
    frequency_hz : float
        Peak of the non-periodic part of the command [Hz] (nan: none).
    amplitude : float
        Its amplitude in the command [V] (from the peak of the windowed spectrum).
    non_periodic_fraction : float
        Share of the command's power that does not repeat with the period [-].
    concentration : float
        Share of the non-periodic power within 3 % of ``frequency_hz`` [-].
    growth : float
        Growth of the oscillation from the first to the last measured period [-].
    clipped_fraction : float or None
        Samples at the clip ``u_max`` (None: not known).
    """

    unstable: bool
    frequency_hz: float
    amplitude: float
    non_periodic_fraction: float
    concentration: float
    growth: float
    clipped_fraction: float | None = None

    def as_dict(self) -> dict:
        """The fields, non-finite floats as None (JSON)."""
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in asdict(self).items()
        }


def _peak(power: np.ndarray, f: np.ndarray) -> tuple[int, float]:
    """Index of the largest bin above DC and its frequency refined by a parabola in log power."""
    i = int(np.argmax(power[1:])) + 1
    if 1 < i < power.size - 1 and np.all(power[i - 1 : i + 2] > 0):
        a, b, c = np.log(power[i - 1 : i + 2])
        den = a - 2.0 * b + c
        shift = 0.5 * (a - c) / den if den < 0 else 0.0
        return i, float(f[i] + shift * (f[1] - f[0]))
    return i, float(f[i])


def _growth(blocks: np.ndarray, f_hz: float, Ts: float) -> float:
    """Growth of an oscillation at ``f_hz`` from the first to the last period: the
    differences of successive periods cancel the periodic part exactly, and an
    oscillation growing ``g`` times per period leaves them at ``g`` times each other's
    level at ``f_hz`` (Hann window), whatever its phase step per period; 1 with fewer than
    3 periods."""
    periods, n = blocks.shape
    if periods < 3:
        return 1.0
    tone = np.hanning(n) * np.exp(-2j * np.pi * f_hz * Ts * np.arange(n))
    level = np.abs(np.diff(blocks, axis=0) @ tone)
    if not level[0] > 0:
        return 1.0
    per_period = (level[-1] / level[0]) ** (1.0 / (periods - 2))
    return float(per_period ** (periods - 1))


def detect_oscillation(
    command,
    period_samples: int,
    transient_periods: int,
    periods: int,
    Ts: float,
    *,
    disturbance_hz: tuple[float, ...] = (),
    u_max: float | None = None,
) -> Oscillation:
    """Whether the loop oscillates on its own over the measured periods (module docstring).

    Parameters
    ----------
    command : array_like, shape (n,)
        The applied command ``u`` [V] at each sample.
    period_samples : int
        Samples per excitation period ``N``.
    transient_periods, periods : int
        Periods dropped first, then periods measured (>= 2).
    Ts : float
        Sample period [s].
    disturbance_hz : tuple of float
        Frequencies of a periodic disturbance [Hz]: a peak there is not an oscillation
        of the loop (it does not repeat with a period that holds no whole cycles of it).
    u_max : float, optional
        The amplifier's clip [V], for ``clipped_fraction``.

    Returns
    -------
    Oscillation
    """
    n = int(period_samples)
    first = transient_periods * n
    seg = np.asarray(command, dtype=float)[first : first + periods * n]
    if seg.size < periods * n or periods < 2:
        return Oscillation(False, math.nan, 0.0, 0.0, 0.0, 1.0, None)
    clipped = None
    if u_max is not None:
        clipped = float(np.mean(np.abs(seg) >= u_max * (1.0 - 1e-12)))
    blocks = seg.reshape(periods, n)
    slope = np.polyfit(np.arange(periods), blocks.mean(axis=1), 1)[0] / n
    blocks = blocks - slope * np.arange(periods * n).reshape(periods, n)
    blocks = blocks - blocks.mean()
    rest = blocks - blocks.mean(axis=0)
    total = float(np.sum(blocks * blocks))
    fraction = float(np.sum(rest * rest)) / total if total > 0 else 0.0
    x = rest.reshape(-1)
    if not np.any(x):
        return Oscillation(False, math.nan, 0.0, fraction, 0.0, 1.0, clipped)
    window = np.hanning(x.size)
    spectrum = np.fft.rfft(x * window)
    power = np.abs(spectrum) ** 2
    f = np.fft.rfftfreq(x.size, Ts)
    i, f_osc = _peak(power, f)
    df = f[1] - f[0]
    band = np.abs(f - f_osc) <= max(PEAK_BAND * f_osc, 2.0 * df)
    concentration = float(power[band].sum() / power[1:].sum())
    amplitude = float(2.0 * np.abs(spectrum[i]) / window.sum())
    growth = _growth(blocks, f_osc, Ts)
    at_disturbance = any(abs(f_osc - fd) <= max(3.0 * df, PEAK_BAND * fd) for fd in disturbance_hz)
    one_frequency = concentration >= CONCENTRATION_MIN and not at_disturbance
    unstable = one_frequency and (
        fraction >= NON_PERIODIC_LIMIT
        or (growth >= GROWTH_LIMIT and fraction >= GROWING_FRACTION_MIN)
    )
    return Oscillation(
        unstable=bool(unstable),
        frequency_hz=f_osc,
        amplitude=amplitude,
        non_periodic_fraction=fraction,
        concentration=concentration,
        growth=growth,
        clipped_fraction=clipped,
    )


@dataclass(frozen=True)
class PlantMode:
    """A structural mode of the stage: ``frequency_hz`` [Hz], what it is, and its field."""

    frequency_hz: float
    what: str
    field: str


def plant_modes(dynamics) -> list[PlantMode]:
    """The modes of a :class:`~servogantry.models.dynamics.Dynamics`: the two-mass
    stage's coupling resonance (``sqrt(k / reduced mass) / 2 pi``) and each further mode's
    natural frequency; none for a rigid stage."""
    if dynamics is None:
        return []
    out = []
    tm = dynamics.two_mass
    if tm is not None:
        out.append(
            PlantMode(tm.resonance_hz, "the two-mass stage's coupling mode", "dynamics.two_mass")
        )
    for i, mode in enumerate(dynamics.modes):
        out.append(PlantMode(mode.frequency_hz, f"further mode {i + 1}", f"dynamics.modes[{i}]"))
    return out


def _nearest(modes: list[PlantMode], f_hz: float) -> PlantMode | None:
    if not modes or not math.isfinite(f_hz) or f_hz <= 0:
        return None
    return min(modes, key=lambda m: abs(math.log(m.frequency_hz / f_hz)))


def instability_warning(
    osc: Oscillation,
    *,
    modes: list[PlantMode] | None = None,
    notches_hz: tuple[float, ...] = (),
    controller: str | None = None,
    simulated: bool = True,
) -> str:
    """The warning of an unstable loop: the oscillation, the nearest plant mode, the remedy.

    Parameters
    ----------
    osc : Oscillation
        The unstable oscillation found.
    modes : list of PlantMode, optional
        The stage's modes (:func:`plant_modes`); None: not known (a measured log).
    notches_hz : tuple of float
        Centre frequencies of the notches already in the command filters [Hz].
    controller : str, optional
        The controller's name (None: the default stabilising loop).
    simulated : bool
        A run on the simulator (its amplitude option named) or a log.
    """
    loop = f"the {controller} loop" if controller else "the stabilising loop"
    f = osc.frequency_hz
    growing = osc.non_periodic_fraction < NON_PERIODIC_LIMIT
    parts = [
        f"{loop} is unstable: the command "
        + ("has an oscillation growing " if growing else "oscillates on its own ")
        + f"at {f:.4g} Hz (fundamental {osc.amplitude:.3g} V; "
        f"{100 * osc.non_periodic_fraction:.3g} % of "
        "the command's power over the measured periods does not repeat with the excitation"
        + (f", growing {osc.growth:.3g} times from the first to the last period" if growing else "")
        + (
            f"; at the clip in {100 * osc.clipped_fraction:.3g} % of the samples"
            if osc.clipped_fraction
            else ""
        )
        + ")"
        + (
            ": it is not driven by the excitation, a lower --amplitude does not remove it"
            if simulated
            else ""
        )
    ]
    bandwidth = f"a lower bandwidth of {'the ' + controller if controller else 'the loop'}"
    mode = _nearest(modes or [], f)
    if modes is None:
        parts.append(
            f"remedy: find the stage's mode near {f:.4g} Hz and put a notch there (command "
            f"filters), or {bandwidth}"
        )
    elif mode is not None and max(mode.frequency_hz / f, f / mode.frequency_hz) <= MODE_RATIO:
        fm = mode.frequency_hz
        parts.append(f"nearest plant mode: {fm:.4g} Hz, {mode.what} ({mode.field})")
        near = [c for c in notches_hz if max(c / fm, fm / c) <= 1.2]
        if near:
            parts.append(
                f"remedy: the command filters' notch at {near[0]:g} Hz does not hold the mode: "
                f"widen or deepen it, or {bandwidth}"
            )
        else:
            parts.append(
                f"remedy: a notch at {fm:.4g} Hz in the command filters (command_filters: "
                f"[{{kind: notch, frequency_hz: {fm:.4g}, width: 0.3}}], as the built-in "
                f"flexible-notch scenario has), or {bandwidth}"
            )
    else:
        nearest = f" (nearest: {mode.frequency_hz:.4g} Hz, {mode.what})" if mode is not None else ""
        parts.append(
            f"no plant mode near {f:.4g} Hz{nearest}: the loop's own phase lag (delay, filters, "
            f"actuator) limits it; remedy: {bandwidth}"
        )
    parts.append(
        "the responses are those of an oscillating loop, not of the stage: the margins and Ms "
        "are not reported (null in frf.json)"
    )
    return "; ".join(parts)


def margin_warnings(m: Margins) -> list[str]:
    """Warnings of a fragile (stable) loop: ``Ms`` above :data:`SENSITIVITY_PEAK_LIMIT_DB`,
    a gain margin within :data:`GAIN_MARGIN_LIMIT_DB` of 0 dB (module docstring)."""
    out = []
    ms, limit = m.sensitivity_peak_db, SENSITIVITY_PEAK_LIMIT_DB
    if math.isfinite(ms) and ms > limit:
        out.append(
            f"sensitivity peak Ms = {ms:.3g} dB at {m.sensitivity_peak_hz:.4g} Hz is above "
            f"{limit:g} dB (modulus margin {m.modulus_margin:.3g} < {10 ** (-limit / 20):.2f}): "
            "the loop amplifies disturbances there and is close to instability; lower the "
            "bandwidth or add a notch at a resonance there"
        )
    gm = m.gain_margin_db
    if math.isfinite(gm) and abs(gm) < GAIN_MARGIN_LIMIT_DB:
        direction = "rises" if gm >= 0 else "drops"
        out.append(
            f"gain margin {gm:.3g} dB at {m.phase_crossover_hz:.4g} Hz is within "
            f"{GAIN_MARGIN_LIMIT_DB:g} dB of instability: the loop goes unstable if its gain "
            f"{direction} by a factor {10 ** (abs(gm) / 20):.3g}"
        )
    return out
