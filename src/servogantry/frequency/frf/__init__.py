"""Frequency-response (FRF) measurement with a periodic multisine, as on a machine.

:func:`measure_frf` runs the experiment on the simulator (excitation at the
plant input of a stabilising loop, sliding or presliding regime) and
returns an :class:`FrfResult`: the plant ``P``, the open loop ``L``, the
sensitivity ``S`` and ``T`` as python-control frequency data, the coherence
and the margins. :func:`measure_loop` is the same for a given controller
(``result.sensitivity_peak_db`` is ``Ms``); :func:`frf_from_log` estimates
the same from a measured log. :func:`write_frf` writes ``frf.csv``,
``frf.json`` and ``bode.png``.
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
from servogantry.frequency.frf.result import FrfResult

__all__ = [
    "DEFAULT_LOOP",
    "FrfResult",
    "FrfSettings",
    "Margins",
    "Multisine",
    "PeriodicEstimate",
    "Traverse",
    "detect_period",
    "estimate_periodic",
    "frd",
    "frf_from_log",
    "loop_margins",
    "measure_frf",
    "measure_loop",
    "shaped_multisine",
    "tone_bins",
    "write_frf",
]
