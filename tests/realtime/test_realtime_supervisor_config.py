"""The supervisor's configuration: safe defaults, packing, validation of every field."""

from __future__ import annotations

import pytest
from supervisor_helpers import TS

from servogantry.models.base import ParameterError
from servogantry.models.parameters import Axis
from servogantry.realtime.supervisor import (
    PARAM_LAYOUT,
    STATE_LAYOUT,
    SupervisorConfig,
    initial_state,
)

# --- configuration ------------------------------------------------------------------------------


def test_safe_defaults_and_packing():
    cfg = SupervisorConfig()
    assert (cfg.position_min, cfg.position_max) == (-0.02, 0.02)
    assert cfg.safe_state == "stop"
    p = cfg.to_array(TS, Axis(u_max=7.0))
    assert p.shape == (len(PARAM_LAYOUT),)
    assert p[PARAM_LAYOUT.index("u_max")] == 7.0  # None: the stage's u_max
    # rate_max Ts: one rounded product
    assert p[PARAM_LAYOUT.index("du_max")] == pytest.approx(2000.0 * TS, rel=1e-15)
    assert SupervisorConfig(u_max=3.0).to_array(TS, Axis(u_max=7.0))[0] == 3.0
    assert initial_state().shape == (len(STATE_LAYOUT),)


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"position_min": 0.01, "position_max": 0.0}, ["position_min", "position_max"]),
        ({"following_error_max": 0.0}, ["following_error_max", "greater than 0"]),
        ({"rate_max": -1.0}, ["rate_max"]),
        ({"safe_state": "coast"}, ["safe_state", "stop", "zero"]),
        ({"stale_timeout": float("nan")}, ["stale_timeout"]),
        ({"brake": 1.0}, ["brake", "unknown key"]),
    ],
)
def test_bad_configuration_names_field_and_range(kw, words):
    with pytest.raises(ParameterError) as err:
        SupervisorConfig(**kw)
    for w in words:
        assert w in str(err.value)


def test_period_must_fit_the_watchdog():
    with pytest.raises(ParameterError, match="stale_timeout"):
        SupervisorConfig(stale_timeout=1e-4).to_array(1e-3)
    with pytest.raises(ParameterError, match="Ts"):
        SupervisorConfig().to_array(0.0)
