"""Frequency-response (FRF) measurement with a periodic multisine, as on a machine.

:func:`measure_frf` runs the experiment on the simulator (excitation at the
plant input of a stabilising loop, sliding or presliding regime) and
returns an :class:`FrfResult`: the plant ``P``, the open loop ``L``, the
sensitivity ``S`` and ``T`` as python-control frequency data, the coherence
and the margins. :func:`measure_loop` is the same for a given controller
(``result.sensitivity_peak_db`` is ``Ms``); :func:`frf_from_log` estimates
the same from a measured log. :func:`write_frf` writes ``frf.csv``,
``frf.json`` and ``bode.png``.

Every result says when it cannot be trusted: ``result.stable`` is False for
a loop that oscillates on its own (:func:`detect_oscillation`; no margins
then), ``result.warnings`` names a sensitivity peak above
:data:`SENSITIVITY_PEAK_LIMIT_DB` or a gain margin within
:data:`GAIN_MARGIN_LIMIT_DB`, and ``result.quantisation_limited`` flags the
lines within 26 dB of the encoder's floor (:func:`quantisation_floor`).
"""

from servogantry.frequency.frf.data import frf_from_log
from servogantry.frequency.frf.estimate import PeriodicEstimate, detect_period, estimate_periodic
from servogantry.frequency.frf.excitation import Multisine, Traverse, shaped_multisine, tone_bins
from servogantry.frequency.frf.experiment import (
    DEFAULT_LOOP,
    FrfSettings,
    measure_frf,
    measure_loop,
)
from servogantry.frequency.frf.margins import Margins, frd, loop_margins
from servogantry.frequency.frf.output import write_frf
from servogantry.frequency.frf.quantisation import QUANTISATION_MARGIN, quantisation_floor
from servogantry.frequency.frf.result import FrfResult
from servogantry.frequency.frf.stability import (
    GAIN_MARGIN_LIMIT_DB,
    SENSITIVITY_PEAK_LIMIT_DB,
    Oscillation,
    detect_oscillation,
)

__all__ = [
    "DEFAULT_LOOP",
    "GAIN_MARGIN_LIMIT_DB",
    "QUANTISATION_MARGIN",
    "SENSITIVITY_PEAK_LIMIT_DB",
    "FrfResult",
    "FrfSettings",
    "Margins",
    "Multisine",
    "Oscillation",
    "PeriodicEstimate",
    "Traverse",
    "detect_oscillation",
    "detect_period",
    "estimate_periodic",
    "frd",
    "frf_from_log",
    "loop_margins",
    "measure_frf",
    "measure_loop",
    "quantisation_floor",
    "shaped_multisine",
    "tone_bins",
    "write_frf",
]
