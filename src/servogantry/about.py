"""What this installation is: the package's version, read from its metadata."""

from __future__ import annotations

import functools


@functools.cache
def package_version() -> str:
    """The installed servogantry's version ("unknown" when run from a source tree)."""
    from importlib.metadata import PackageNotFoundError, version  # 30 ms: on first use

    try:
        return version("servogantry")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"
