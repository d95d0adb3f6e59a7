"""Helpers shared by the fits: Gaussian kernels, actuator force, record checks."""

from __future__ import annotations

import math
import warnings

import numpy as np

from servogantry.identification.data import MIN_ROWS, DataError, DataWarning, ExperimentData
from servogantry.lazy import lazy_module
from servogantry.models.parameters import Axis

signal = lazy_module("scipy.signal")  # imported on first use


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


def _check_signals(data: ExperimentData, context: str) -> None:
    """Refuse a record a fit can learn nothing from, before it runs (:class:`DataError`).

    At least ``MIN_ROWS`` samples, every signal of the same length and finite
    (a record built in Python skips the checks of :func:`~.data.validate_frame`),
    a command or a force, an excitation that changes (the force the fit uses,
    else the command) and a position that changes.
    """
    where = f"{context}: {data.source}"
    try:
        time = np.asarray(data.time, dtype=np.float64)
    except (TypeError, ValueError):
        raise DataError(f"{where}: time is not numeric: one number per sample") from None
    if time.ndim != 1 or time.size < MIN_ROWS:
        raise DataError(f"{where}: {time.size} samples; at least {MIN_ROWS} are needed")
    if data.command is None and data.force is None:
        raise DataError(f"{where}: no command and no force: the fit needs one of them")
    for name in ("time", "position", "command", "velocity", "force"):
        values = getattr(data, name)
        if values is None:
            continue
        try:
            values = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{where}: {name} is not numeric: one number per sample") from None
        if values.shape != time.shape:
            raise DataError(
                f"{where}: {name} has shape {values.shape}, time {time.shape}: one value per "
                "sample is needed"
            )
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            what = "every value" if bad.size == values.size else f"{bad.size} values"
            raise DataError(
                f"{where}: {name} is NaN or inf in {what} (first at sample {bad[0]}): every "
                "value must be finite"
            )
    if np.any(np.diff(time) <= 0):
        raise DataError(f"{where}: time is not strictly increasing")
    name, unit = ("force", "N") if data.force is not None else ("command", "V")
    excitation = np.asarray(getattr(data, name), dtype=np.float64)
    if np.ptp(excitation) == 0.0:
        raise DataError(
            f"{where}: {name} is constant ({excitation[0]:.6g} {unit} in all {excitation.size} "
            "samples): the record carries no excitation; an experiment drives the stage with a "
            "changing command (docs/identification.md)"
        )
    position = np.asarray(data.position, dtype=np.float64)
    if np.ptp(position) == 0.0:
        raise DataError(
            f"{where}: position never changes ({position[0]:.6g} m in all {position.size} "
            "samples): nothing moved (or the encoder is not logged); the fit has nothing to fit"
        )
