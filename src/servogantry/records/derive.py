"""The position a log lacks, from its velocity: stated, without phase shift.

:func:`integrate` is the trapezoidal rule (Tustin's integrator: exact for a
velocity linear between samples, a phase of exactly -90 degrees below the
Nyquist frequency, so no lag beyond the integration itself), from a stated
start (the absolute position is unknown). The opposite direction needs no
helper: the fits differentiate a measured position themselves with zero-phase
Gaussian kernels (:mod:`servogantry.identification.fitting`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["integrate"]


def integrate(t: np.ndarray, v: np.ndarray, start: float = 0.0) -> tuple[np.ndarray, str]:
    """Position [m] from velocity [m/s], and the sentence that states it.

    Parameters
    ----------
    t : ndarray
        Time [s], strictly increasing.
    v : ndarray
        Velocity [m/s].
    start : float
        Position at ``t[0]`` [m].

    Returns
    -------
    (ndarray, str)
    """
    from scipy.integrate import cumulative_trapezoid

    y = start + cumulative_trapezoid(v, t, initial=0.0)
    return y, (
        f"position = {start:g} m + the trapezoidal integral of velocity (no filter, no phase "
        "shift); the absolute position is unknown"
    )
