"""Helpers shared by the fits: Gaussian kernels, actuator force, record check."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import signal

from servogantry.identification.data import DataWarning, ExperimentData
from servogantry.models.parameters import Axis


def _gaussian_kernels(sigma: float, Ts: float, shift: float = 0.0):
    """Sampled Gaussian of width ``sigma`` [s] and its first two derivatives (times Ts).

    Support ``+- 8 sigma`` (truncation error ~ exp(-32)); ``shift`` [samples]
    moves the centre (``0.5``: a zero-order-held signal, whose sample ``u_k``
    acts over ``[t_k, t_k + Ts)``).
    """
    m = int(math.ceil(8.0 * sigma / Ts))
    tau = (np.arange(-m, m + 1) - shift) * Ts
    g = np.exp(-0.5 * (tau / sigma) ** 2) / (math.sqrt(2.0 * math.pi) * sigma)
    g1 = -tau / sigma**2 * g
    g2 = (tau**2 / sigma**4 - 1.0 / sigma**2) * g
    return g * Ts, g1 * Ts, g2 * Ts, m


def _filter(x: np.ndarray, h: np.ndarray, mode: str = "valid") -> np.ndarray:
    return signal.fftconvolve(x, h, mode=mode)


def _force(data: ExperimentData, axis: Axis) -> np.ndarray:
    """Actuator force [N]: the ``force`` column, else ``K_F K_u u`` (eq. (1))."""
    if data.force is not None:
        return data.force
    return axis.K_F * axis.K_u * data.command


def _check_experiment(data: ExperimentData, expected: str, context: str) -> list[str]:
    found = data.experiment
    if found is not None and found != expected:
        msg = (
            f"{context}: {data.source} was recorded as a {found!r} experiment, not "
            f"{expected!r}: the fit may be meaningless"
        )
        warnings.warn(msg, DataWarning, stacklevel=3)
        return [msg]
    return []
