"""The error and the warning of the reading layer.

:class:`DataError` is raised for a record that cannot be used as it is (the
message names the file, the line or column, and what was expected);
:class:`DataWarning` reports data that was used with a caveat or a repair.
"""

from __future__ import annotations

__all__ = ["DataError", "DataWarning"]


class DataError(ValueError):
    """Unusable data or record file; the message says where and why."""


class DataWarning(UserWarning):
    """Data that was used, with a caveat or a repair (e.g. resampled)."""
