"""Stability margins of a measured loop, with python-control.

The measured open loop ``L`` at the tones becomes a
:class:`control.FrequencyResponseData` (``control.frd``, discrete time
``dt = Ts``); :func:`control.stability_margins` interpolates it (splines
of the real and imaginary parts) and finds the crossovers between the
tones. Only crossovers inside the measured band are seen: the grid reaches
near the Nyquist frequency for that reason.

``gain_margin_db`` is python-control's pick (the phase crossover whose gain
margin is nearest 0 dB, below 0 dB for a loop that is unstable if its gain
drops, as a PID on a double integrator at low frequency); ``phase_margin_deg``
belongs to the gain crossover ``crossover_hz``; ``modulus_margin`` is the
smallest distance of ``L`` from -1, ``1 / Ms``, with ``Ms`` the peak of
``|S|`` (``sensitivity_peak_db = 20 log10 Ms``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from servogantry.lazy import lazy_module

control = lazy_module("control")  # python-control, imported on first use

__all__ = ["Margins", "frd", "loop_margins"]


def frd(
    response: np.ndarray, frequencies_hz: np.ndarray, Ts: float, name: str | None = None
) -> control.FrequencyResponseData:
    """A measured response as python-control frequency data (``omega`` [rad/s], ``dt = Ts``)."""
    kw = {} if name is None else {"name": name}
    return control.frd(
        np.asarray(response, dtype=complex),
        2.0 * np.pi * np.asarray(frequencies_hz, dtype=float),
        dt=Ts,
        **kw,
    )


@dataclass(frozen=True)
class Margins:
    """Margins of a loop (module docstring); ``inf``/``nan`` when none is found in the band.

    Attributes
    ----------
    gain_margin_db : float
        Gain margin [dB] (inf: no phase crossover).
    phase_margin_deg : float
        Phase margin [deg] (inf: no gain crossover).
    modulus_margin : float
        ``1 / Ms`` [-], python-control's stability margin.
    sensitivity_peak_db : float
        ``Ms`` [dB].
    crossover_hz : float
        Gain crossover ``|L| = 1`` of the phase margin [Hz].
    phase_crossover_hz : float
        Phase crossover of the gain margin [Hz].
    sensitivity_peak_hz : float
        Where ``|S|`` peaks [Hz].
    """

    gain_margin_db: float
    phase_margin_deg: float
    modulus_margin: float
    sensitivity_peak_db: float
    crossover_hz: float
    phase_crossover_hz: float
    sensitivity_peak_hz: float

    @classmethod
    def unstable(cls) -> Margins:
        """The margins of an unstable loop: none (``nan``), ``Ms`` infinite. A measured
        response of a loop that oscillates on its own is not its small-signal response."""
        nan = math.nan
        return cls(nan, nan, nan, math.inf, nan, nan, nan)

    def as_dict(self) -> dict[str, float | None]:
        """The fields, non-finite values as None (JSON)."""
        return {k: (v if math.isfinite(v) else None) for k, v in asdict(self).items()}


def loop_margins(open_loop: control.FrequencyResponseData) -> Margins:
    """Margins of a measured open loop ``L`` (module docstring).

    Parameters
    ----------
    open_loop : control.FrequencyResponseData
        ``L`` at the measured frequencies.

    Returns
    -------
    Margins
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # spline fits near |L| = 0 or inf
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(open_loop)
    two_pi = 2.0 * math.pi
    gm, pm, sm = float(gm), float(pm), float(sm)
    if not math.isfinite(sm):  # no interior minimum of |1 + L|: the smallest on the grid
        data = np.asarray(open_loop.frdata).reshape(-1)
        i = int(np.argmin(np.abs(1.0 + data)))
        sm, wms = float(abs(1.0 + data[i])), float(open_loop.omega[i])
    return Margins(
        gain_margin_db=20.0 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf,
        phase_margin_deg=pm,
        modulus_margin=sm,
        sensitivity_peak_db=-20.0 * math.log10(sm) if sm > 0 else math.inf,
        crossover_hz=float(wgc) / two_pi,
        phase_crossover_hz=float(wpc) / two_pi,
        sensitivity_peak_hz=float(wms) / two_pi,
    )
