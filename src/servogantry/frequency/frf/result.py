"""The result of an FRF measurement: responses at the tones, coherence, margins, context."""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from servogantry.frequency.frf.estimate import PeriodicEstimate
from servogantry.frequency.frf.margins import Margins, frd, loop_margins

__all__ = ["FrfResult"]


@dataclass(frozen=True)
class FrfResult:
    """One FRF measurement (:func:`~servogantry.frequency.frf.measure_frf`,
    :func:`~servogantry.frequency.frf.frf_from_log`).

    Attributes
    ----------
    estimate : PeriodicEstimate
        Averaged spectra at the tones and the coherence.
    Ts : float
        Sample period [s].
    context : dict
        What was measured and how (scenario, controller, regime, Ts, v0,
        amplitude, period, periods, package version, checks, ...).
    warnings : tuple of str
        Things the user should know (leakage, a band that stops short of Nyquist, ...).
    margins : Margins or None
        Margins of the measured loop (None without the excitation ``r``).
    """

    estimate: PeriodicEstimate
    Ts: float
    context: dict
    warnings: tuple[str, ...] = ()
    margins: Margins | None = field(default=None)

    @classmethod
    def build(
        cls,
        estimate: PeriodicEstimate,
        Ts: float,
        context: dict,
        warnings: list[str] | tuple[str, ...] = (),
    ) -> FrfResult:
        """The result, with the margins of the loop when the excitation is known."""
        margins = None
        if estimate.R is not None:
            margins = loop_margins(frd(estimate.open_loop, estimate.frequencies_hz, Ts))
        return cls(estimate, Ts, context, tuple(warnings), margins)

    @property
    def has_loop(self) -> bool:
        """Whether the loop quantities (S, L, T, margins) were measured."""
        return self.estimate.R is not None

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Tone frequencies [Hz]."""
        return self.estimate.frequencies_hz

    @property
    def plant(self) -> np.ndarray:
        """Plant ``P = Y / U`` at the tones [m/V] (complex)."""
        return self.estimate.plant

    @property
    def coherence(self) -> np.ndarray:
        """Coherence of the plant estimate per tone [-]."""
        return self.estimate.coherence

    @property
    def open_loop(self) -> np.ndarray:
        """Open loop ``L = 1 / S - 1`` (complex)."""
        return self.estimate.open_loop

    @property
    def sensitivity(self) -> np.ndarray:
        """Sensitivity ``S = U / R`` (complex)."""
        return self.estimate.sensitivity

    @property
    def complementary(self) -> np.ndarray:
        """Complementary sensitivity ``T = 1 - S`` (complex)."""
        return self.estimate.complementary

    @property
    def process_sensitivity(self) -> np.ndarray:
        """Process sensitivity ``PS = Y / R`` [m/V] (complex)."""
        return self.estimate.process_sensitivity

    def _frd(self, data: np.ndarray, name: str) -> control.FrequencyResponseData:
        return frd(data, self.frequencies_hz, self.Ts, name=name)

    @property
    def P(self) -> control.FrequencyResponseData:
        """The plant as python-control frequency data (``omega`` [rad/s], ``dt = Ts``)."""
        return self._frd(self.plant, "P")

    @property
    def L(self) -> control.FrequencyResponseData:
        """The open loop as python-control frequency data."""
        return self._frd(self.open_loop, "L")

    @property
    def S(self) -> control.FrequencyResponseData:
        """The sensitivity as python-control frequency data."""
        return self._frd(self.sensitivity, "S")

    @property
    def T(self) -> control.FrequencyResponseData:
        """The complementary sensitivity as python-control frequency data."""
        return self._frd(self.complementary, "T")

    def _margin(self, name: str) -> float:
        if self.margins is None:
            raise AttributeError(f"{name}: no loop measured (the excitation r is not known)")
        return getattr(self.margins, name)

    @property
    def sensitivity_peak_db(self) -> float:
        """``Ms`` [dB], the peak of ``|S|``."""
        return self._margin("sensitivity_peak_db")

    @property
    def modulus_margin(self) -> float:
        """``1 / Ms`` [-]."""
        return self._margin("modulus_margin")

    @property
    def gain_margin_db(self) -> float:
        """Gain margin [dB]."""
        return self._margin("gain_margin_db")

    @property
    def phase_margin_deg(self) -> float:
        """Phase margin [deg]."""
        return self._margin("phase_margin_deg")

    @property
    def crossover_hz(self) -> float:
        """Gain crossover [Hz]."""
        return self._margin("crossover_hz")
