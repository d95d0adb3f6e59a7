"""Helpers of the reference tests: finite differences, CSV files."""

from __future__ import annotations

import numpy as np


def _central_differences(f, t, h):
    """(f(t + h) - f(t - h)) / 2h of a sampler returning arrays with time first."""
    return (f(t + h) - f(t - h)) / (2.0 * h)


def _write_csv(path, columns: dict[str, np.ndarray]):
    header = ",".join(columns)
    np.savetxt(
        path, np.column_stack(list(columns.values())), delimiter=",", header=header, comments=""
    )
    return path
