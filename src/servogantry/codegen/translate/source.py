"""The Python side of a kernel: its function and its comments.

The translator reads the source of the plain function behind a numba
dispatcher; the ``#`` comments of that source travel into the C code.
"""

from __future__ import annotations

import io
import tokenize
from collections.abc import Callable


def _kernel_function(func: Callable) -> Callable:
    """The Python function behind a numba dispatcher (or ``func`` itself)."""
    return getattr(func, "py_func", func)


def _comments(source: str) -> dict[int, str]:
    """``#`` comments of ``source`` by (1-based) line, formatter directives dropped."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            text = tok.string.lstrip("#").strip()
            if text and not text.startswith(("fmt:", "noqa", "type:", "pragma")):
                out[tok.start[0]] = text
    return out


def _c_comment(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")
