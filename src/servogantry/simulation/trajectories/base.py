"""The base of every 1-D reference and the sample-time check."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from servogantry.models.base import ParameterError, Params


def check_sample_times(t, owner: str = "sample") -> np.ndarray:
    """Validate sample instants: finite, 1-D, non-decreasing.

    Parameters
    ----------
    t : array_like, shape (n,) or scalar
        Sample instants [s]; a scalar counts as one instant.
    owner : str
        Name used in the error message (e.g. ``"Circle.sample"``).

    Returns
    -------
    ndarray, shape (n,)
        ``t`` as float64.

    Raises
    ------
    ParameterError
        Non-numeric, not 1-D, not finite or decreasing, naming the index
        and the value.
    """
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{owner}: t = {t!r}: must be an array of numbers [s]") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ParameterError(f"{owner}: t has shape {arr.shape}: must be 1-D, shape (n,)")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"{owner}: t[{i}] = {float(arr[i])!r}: sample times must be finite")
    back = np.flatnonzero(np.diff(arr) < 0)
    if back.size:
        i = int(back[0])
        raise ParameterError(
            f"{owner}: t[{i + 1}] = {float(arr[i + 1])!r} < t[{i}] = {float(arr[i])!r}: "
            "sample times must be non-decreasing"
        )
    return arr


class Trajectory(Params):
    """Base of every reference: ``sample(t)`` gives an (n, 3) array
    ``[yd, yd', yd'']`` [m, m/s, m/s^2]."""

    kind: ClassVar[str] = "trajectory"

    def sample(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s].

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        raise NotImplementedError
