"""Fixtures shared by the simulation tests.

Plain helpers live in ``reference_helpers`` and ``engine_runs`` beside this
file; pytest puts this directory on ``sys.path`` when it loads the conftest,
so the tests in the subdirectories import them too.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_helpers import _write_csv


@pytest.fixture
def sine_csv(tmp_path):
    """1 mm, 0.5 Hz sine, phase 0.7 rad, sampled at 1 kHz for 4 s; columns t, x, y."""
    t = np.arange(4001) * 1e-3
    x = 1e-3 * np.sin(np.pi * t + 0.7)
    y = 1e-3 * np.cos(np.pi * t + 0.7)
    return _write_csv(tmp_path / "sine.csv", {"t": t, "x": x, "y": y})
