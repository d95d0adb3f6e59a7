"""The short virtual experiments of the record tests (run once per session, < 1 s)."""

from __future__ import annotations

import pytest
from records_helpers import plant_record, static_record


@pytest.fixture(scope="session")
def short_plant():
    """1 s of the plant experiment at 2 kHz: time, measured position, command."""
    return plant_record()


@pytest.fixture(scope="session")
def short_static():
    """The static experiment at six speeds, 2 kHz."""
    return static_record()
