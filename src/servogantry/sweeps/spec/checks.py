"""Value checks of a sweep file, their messages naming the key."""

from __future__ import annotations

import math
from typing import Any

from servogantry.models.base import ParameterError


def _clean(err: Exception) -> str:
    """A ParameterError's message on one line, without the ``invalid parameters:`` header."""
    lines = [line.strip() for line in str(err).splitlines()]
    return "; ".join(line for line in lines if line and line != "invalid parameters:")


def _number(value: Any, key: str, *, low: float | None = None, strict_low: bool = False) -> float:
    """A finite real number (not a bool), optionally bounded below."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(f"{key} = {value!r}: must be a finite number")
    if low is not None and (value <= low if strict_low else value < low):
        raise ParameterError(f"{key} = {value!r}: must be {'>' if strict_low else '>='} {low:g}")
    return float(value)


def _positive(data: dict, key: str, default: float) -> float:
    return _number(data.get(key, default), key, low=0.0, strict_low=True)


def _integer(value: Any, key: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(f"{key} = {value!r}: must be an integer")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ParameterError(f"{key} = {value!r}: must be {bound}")
    return value


def _scalar(value: Any, key: str) -> Any:
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    raise ParameterError(
        f"{key} = {value!r}: a swept value must be a finite number, a string, a boolean or null"
    )
