"""Starting points of the nonlinear fits: ``"inverse"``, a parameter file, ``NAME=VALUE``.

The default start of the static curve fit and of the output-error refinement
is the inverse-dynamics fit of the same record (:func:`.fit_inverse_dynamics`),
which has a global linear part and needs no guess.
"""

from __future__ import annotations

import warnings
from typing import Any

from servogantry.identification.fitting.inverse_dynamics import fit_inverse_dynamics
from servogantry.identification.fitting.report import UnusableFitError
from servogantry.identification.fitting.start_values import parse_start, resolve_given
from servogantry.models.base import ParameterError

__all__ = ["parse_start", "resolve_start"]


def resolve_start(start: Any, data=None, axis=None, what: str = "start") -> dict[str, float] | None:
    """A start as a mapping name -> value [SI], or None.

    Parameters
    ----------
    start : None, "inverse", str, Path, mapping or FitReport
        ``"inverse"``: the inverse-dynamics fit of ``data`` (symmetric levels with
        an offset, the mass of ``axis`` when given; None when the record has too
        little motion for it); a ``.yaml`` path: a parameter file's values; a text
        ``"Fc=20,viscous=100"``; a mapping; a report's estimates.
    """
    if start == "inverse":
        if data is None:
            raise ParameterError(f"{what} = 'inverse' needs the record")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                rep = fit_inverse_dynamics(
                    data, axis=axis, mass=axis.M if axis is not None else None,
                    asymmetric=False, offset=True, split=False,
                )  # fmt: skip
            except UnusableFitError:
                return None
        return {k: float(e.value) for k, e in rep.estimates.items()}
    return resolve_given(start, what)
