"""The error every invalid input raises, how a value is shown in its message, and the
notice of a first compilation.

A base-layer module (no third-party imports): the command line catches
:class:`ParameterError` without loading the parameter types.
"""

from __future__ import annotations

import itertools
from typing import Any


class ParameterError(ValueError):
    """Invalid parameter: the message names the field, the value and the allowed range."""


#: Longest rendering of an input value in an error message [characters].
VALUE_LIMIT = 80


def describe_value(value: Any, limit: int = VALUE_LIMIT) -> str:
    """``repr(value)`` for error messages, at most ``limit`` characters (``...`` marks a cut).

    Walks only as much of a list, tuple, dict or set as fits in ``limit``
    (never the whole of a huge or self-referential structure), and renders
    long strings and huge integers by a prefix or their size.

    Parameters
    ----------
    value : Any
        What to show.
    limit : int
        Most characters returned; >= 8.

    Returns
    -------
    str
    """
    limit = max(int(limit), 8)
    text = _render(value, limit + 1, 0)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _render(value: Any, budget: int, depth: int) -> str:
    """A rendering of about ``budget`` characters (longer only by a closing bracket)."""
    if isinstance(value, str | bytes):
        return repr(value[:budget])
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(value) if value.bit_length() <= 128 else f"<int of {value.bit_length()} bits>"
    if isinstance(value, float):
        return repr(value)
    brackets = {list: "[]", tuple: "()", dict: "{}", set: "{}", frozenset: "{}"}
    kind = next((k for k in brackets if isinstance(value, k)), None)
    if kind is None:
        try:
            text = repr(value)
        except Exception:  # a broken __repr__ must not hide the error being reported
            text = f"<{type(value).__name__}>"
        return text[:budget]
    if depth > 20:
        return brackets[kind][0] + "..." + brackets[kind][1]
    items = value.items() if kind is dict else value
    parts, used = [], 2
    for item in itertools.islice(items, budget):
        if used >= budget:
            parts.append("...")
            break
        if kind is dict:
            k = _render(item[0], budget - used, depth + 1)
            text = f"{k}: {_render(item[1], max(budget - used - len(k) - 2, 1), depth + 1)}"
        else:
            text = _render(item, budget - used, depth + 1)
        parts.append(text)
        used += len(text) + 2
    open_, close = brackets[kind]
    return open_ + ", ".join(parts) + close


#: Most errors listed in one message (the rest are counted), and the longest line.


class CompilationNotice(UserWarning):
    """Issued once per process, when servogantry's compiled code is compiled rather than
    loaded from numba's on-disk cache (the first use after an install or an upgrade): that
    call takes seconds. Silence it with ``warnings.simplefilter("ignore",
    servogantry.CompilationNotice)``; the time each compilation took is logged at INFO
    level by the ``servogantry`` logger."""
