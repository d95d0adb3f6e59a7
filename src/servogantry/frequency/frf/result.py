"""The result of an FRF measurement: responses at the tones, coherence, margins, context,
whether the loop was stable, and the lines the encoder's quantisation limits."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from servogantry.frequency.frf.estimate import PeriodicEstimate
from servogantry.frequency.frf.margins import Margins, frd, loop_margins
from servogantry.frequency.frf.quantisation import (
    QUANTISATION_MARGIN,
    flagged_ranges,
    quantisation_warning,
)
from servogantry.frequency.frf.stability import Oscillation, margin_warnings
from servogantry.lazy import lazy_module

control = lazy_module("control")  # python-control, imported on first use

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
        Margins of the measured loop (None without the excitation ``r``); those of
        :meth:`Margins.unstable` when the loop is unstable.
    oscillation : Oscillation or None
        What :func:`~servogantry.frequency.frf.stability.detect_oscillation` found.
    quantisation : dict or None
        The encoder's floor (:func:`~servogantry.frequency.frf.quantisation.quantisation_floor`)
        with ``flagged_tones`` and ``flagged_ranges_hz``; None: no quantisation known.
    quantisation_limited : ndarray of bool or None
        Per tone: the output is within 26 dB of that floor (None: not known).
    """

    estimate: PeriodicEstimate
    Ts: float
    context: dict
    warnings: tuple[str, ...] = ()
    margins: Margins | None = field(default=None)
    oscillation: Oscillation | None = None
    quantisation: dict | None = None
    quantisation_limited: np.ndarray | None = None

    @classmethod
    def build(
        cls,
        estimate: PeriodicEstimate,
        Ts: float,
        context: dict,
        warnings: list[str] | tuple[str, ...] = (),
        *,
        oscillation: Oscillation | None = None,
        quantisation: dict | None = None,
    ) -> FrfResult:
        """The result, with the margins of the loop when the excitation is known (not
        when ``oscillation`` says the loop is unstable), the warnings of a fragile loop
        (when ``context["report_loop"]``), and the lines ``quantisation``'s floor limits.

        Parameters
        ----------
        estimate : PeriodicEstimate
            The averaged spectra.
        Ts : float
            Sample period [s].
        context : dict
            What was measured and how.
        warnings : list of str
            Warnings so far (the instability's first).
        oscillation : Oscillation, optional
            The oscillation check of the run.
        quantisation : dict, optional
            The encoder's floor (``quantisation_floor`` of
            :mod:`~servogantry.frequency.frf.quantisation`).
        """
        warn = list(warnings)
        stable = oscillation is None or not oscillation.unstable
        margins = None
        if estimate.R is not None:
            margins = (
                loop_margins(frd(estimate.open_loop, estimate.frequencies_hz, Ts))
                if stable
                else Margins.unstable()
            )
            if stable and context.get("report_loop", True):
                warn += margin_warnings(margins)
        flags = None
        if quantisation is not None:
            flags = np.abs(estimate.Y) < QUANTISATION_MARGIN * quantisation["floor"]
            f = estimate.frequencies_hz
            quantisation = {
                **quantisation,
                "flagged_tones": int(np.sum(flags)),
                "flagged_ranges_hz": flagged_ranges(f, flags),
            }
            if stable:  # an oscillating loop's responses are not the stage's anyway
                warn += quantisation_warning(quantisation, f, flags)
        return cls(estimate, Ts, context, tuple(warn), margins, oscillation, quantisation, flags)

    @property
    def has_loop(self) -> bool:
        """Whether the loop quantities (S, L, T, margins) were measured."""
        return self.estimate.R is not None

    @property
    def stable(self) -> bool:
        """Whether the measured loop was stable (no oscillation of its own, none growing):
        only then are the margins those of the loop."""
        return self.oscillation is None or not self.oscillation.unstable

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
        """``Ms`` [dB], the peak of ``|S|`` (inf for an unstable loop)."""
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
