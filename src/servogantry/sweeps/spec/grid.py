"""Grid axes of a sweep file: value lists, linspace, geomspace."""

from __future__ import annotations

from typing import Any

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.sweeps.spec.checks import _integer, _number, _scalar

GRID_HELPERS = ("linspace", "geomspace")


def _grid_values(value: Any, key: str) -> list:
    """A grid axis: a non-empty list, or ``{linspace|geomspace: [start, stop, n]}``."""
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in GRID_HELPERS:
            raise ParameterError(
                f"{key} = {value!r}: a grid axis is a list of values or one of "
                f"{{linspace: [start, stop, n]}}, {{geomspace: [start, stop, n]}}"
            )
        helper, args = next(iter(value.items()))
        where = f"{key}.{helper}"
        if not isinstance(args, list) or len(args) != 3:
            raise ParameterError(f"{where} = {args!r}: must be [start, stop, n]")
        start, stop = _number(args[0], f"{where}[0]"), _number(args[1], f"{where}[1]")
        n = _integer(args[2], f"{where}[2]", 1, 100_000)
        if helper == "geomspace" and (start <= 0 or stop <= 0):
            raise ParameterError(f"{where} = {args!r}: geomspace bounds must be > 0")
        fn = np.linspace if helper == "linspace" else np.geomspace
        return fn(start, stop, n).tolist()
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{key} = {value!r}: must be a non-empty list of values")
    return [_scalar(v, f"{key}[{i}]") for i, v in enumerate(value)]
