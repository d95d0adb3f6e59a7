"""Sweep file cases shared by the tests of the sweep spec.

In a module of its own (not conftest.py) so that test files can import it by
a name no other test folder uses.
"""

from __future__ import annotations

import pytest
from text import flat

from servogantry.models.base import ParameterError
from servogantry.sweeps.spec import parse_sweep

BASE = {"scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1}


def _error(data: dict) -> str:
    with pytest.raises(ParameterError) as info:
        parse_sweep({**BASE, **data})
    return flat(str(info.value))
