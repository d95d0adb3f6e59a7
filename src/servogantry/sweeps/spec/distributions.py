"""Random keys of a sweep file: the distributions and their draws."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.sweeps.spec.checks import _integer, _number, _scalar

DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "integers", "choice")


@dataclass(frozen=True)
class Distribution:
    """One random key: ``{uniform: [low, high]}`` and the like (docs/sweeps.md).

    Parameters
    ----------
    kind : str
        One of ``DISTRIBUTIONS``.
    args : tuple
        ``uniform``/``log-uniform``: (low, high); ``normal``: (mean, std);
        ``integers``: (low, high), both included; ``choice``: the values.
    clip : (low, high) or None
        Optional bounds the draws are clipped to (``None`` on a side: open).
    """

    kind: str
    args: tuple
    clip: tuple[float | None, float | None] | None = None

    @property
    def is_float(self) -> bool:
        return self.kind in ("uniform", "normal", "log-uniform")

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """``n`` draws as plain Python values."""
        a = self.args
        if self.kind == "uniform":
            x = rng.uniform(a[0], a[1], n)
        elif self.kind == "normal":
            x = rng.normal(a[0], a[1], n)
        elif self.kind == "log-uniform":
            x = np.exp(rng.uniform(math.log(a[0]), math.log(a[1]), n))
        elif self.kind == "integers":
            x = rng.integers(a[0], a[1], n, endpoint=True)
        else:
            return [a[i] for i in rng.integers(0, len(a), n).tolist()]
        if self.clip is not None:
            low, high = self.clip
            x = np.clip(x, -np.inf if low is None else low, np.inf if high is None else high)
        return x.tolist()


def parse_distribution(value: Any, key: str) -> Distribution:
    """Parse ``{name: args[, clip: [low, high]]}``."""
    if not isinstance(value, dict):
        raise ParameterError(
            f"{key} = {value!r}: must be a mapping like {{uniform: [low, high]}}; "
            f"distributions: {', '.join(DISTRIBUTIONS)}"
        )
    data = dict(value)
    clip = data.pop("clip", None)
    names = list(data)
    if len(names) != 1 or names[0] not in DISTRIBUTIONS:
        bad = [n for n in names if n not in DISTRIBUTIONS]
        what = f"unknown distribution {bad[0]!r}" if bad else "give exactly one distribution"
        raise ParameterError(
            f"{key}: {what}; must be one of {', '.join(DISTRIBUTIONS)} (plus optional clip)"
        )
    kind = names[0]
    args = data[kind]
    where = f"{key}.{kind}"
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise ParameterError(f"{where} = {args!r}: must be a non-empty list of values")
        if clip is not None:
            raise ParameterError(f"{key}.clip: not available for choice")
        return Distribution(kind, tuple(_scalar(v, f"{where}[{i}]") for i, v in enumerate(args)))
    if not isinstance(args, list) or len(args) != 2:
        meaning = "[mean, std]" if kind == "normal" else "[low, high]"
        raise ParameterError(f"{where} = {args!r}: must be a list of two numbers {meaning}")
    if kind == "integers":
        low, high = (_integer(v, f"{where}[{i}]", -(2**62), 2**62) for i, v in enumerate(args))
        if high < low:
            raise ParameterError(f"{where} = {args!r}: need low <= high (both included)")
        if clip is not None:
            raise ParameterError(f"{key}.clip: not available for integers")
        return Distribution(kind, (low, high))
    a, b = (_number(v, f"{where}[{i}]") for i, v in enumerate(args))
    if kind == "normal" and b < 0:
        raise ParameterError(f"{where}[1] = {args[1]!r}: the standard deviation must be >= 0")
    if kind in ("uniform", "log-uniform") and not a < b:
        raise ParameterError(f"{where} = {args!r}: need low < high")
    if kind == "log-uniform" and a <= 0:
        raise ParameterError(f"{where}[0] = {args[0]!r}: log-uniform bounds must be > 0")
    bounds = None
    if clip is not None:
        if not isinstance(clip, list) or len(clip) != 2:
            raise ParameterError(f"{key}.clip = {clip!r}: must be [low, high] (null: open side)")
        bounds = tuple(
            None if c is None else _number(c, f"{key}.clip[{i}]") for i, c in enumerate(clip)
        )
        if None not in bounds and bounds[1] < bounds[0]:
            raise ParameterError(f"{key}.clip = {clip!r}: need low <= high")
    return Distribution(kind, (a, b), bounds)
