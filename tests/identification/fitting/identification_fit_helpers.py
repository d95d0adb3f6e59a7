"""Helpers of the fit tests: relative error, warnings caught as messages.

In a module of its own (not conftest.py) so that test files can import it by
a name no other test folder uses.
"""

from __future__ import annotations

import warnings

from servogantry.identification import IdentifiabilityWarning


def _rel(value: float, true: float) -> float:
    return abs(value / true - 1.0)


def _quiet(fn, *args, **kwargs):
    """Call ``fn`` and return (result, identifiability messages issued)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, [str(w.message) for w in caught if issubclass(w.category, IdentifiabilityWarning)]
