"""Run settings shared by the engine and the result tests."""

from __future__ import annotations

import dataclasses

from servogantry import PD
from servogantry.controllers import ControlContext

TS = 1e-4


def positive_feedback():
    """PD with the sign of b flipped: unstable, runs into position_limit."""
    compiled = PD().compile(ControlContext(Ts=TS))
    params = compiled.params.copy()
    params[0] = -params[0]
    return {"controller": dataclasses.replace(compiled, params=params), "position_limit": 0.1}
