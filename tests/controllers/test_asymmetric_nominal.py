"""The friction-compensating laws with a nominal friction that has an offset and
direction-dependent levels (``F0``, ``Fc_neg``, ``Fs_neg``, ``sigma2_neg``).

Checked through the laws' runtimes on prescribed encoder readings: moving one
way, an asymmetric nominal model acts exactly as the symmetric model with that
direction's levels; the offset shifts the ASMC's and PID-LuGre's command by
``F0 / (K_F K_u)`` and their friction estimate by ``F0``; the SMC ignores it.
"""

from __future__ import annotations

import numpy as np
import pytest

from servogantry.controllers import ASMC, SMC, ControlContext
from servogantry.controllers.pid_lugre import PIDLuGre
from servogantry.models import Axis, LuGre

TS = 1e-4
N = 3000
#: An asymmetric nominal friction with an offset, and the symmetric models of each side.
ASYM = LuGre(Fc=1.0, Fs=1.5, sigma2=0.4, F0=0.3, Fc_neg=0.7, Fs_neg=1.1, sigma2_neg=0.8)
UP = LuGre(Fc=1.0, Fs=1.5, sigma2=0.4, F0=0.3)
DOWN = LuGre(Fc=0.7, Fs=1.1, sigma2=0.8, F0=0.3)
#: SI gains: the per-unit ones scale with Fs, which differs between the models compared.
GAINS = {"adaptation": "si", "gamma1": 1e9, "gamma2": 1e4, "gamma3": 1e9, "gammaD": 1e2}


def _run(ctrl, friction, direction: float):
    """Commands and friction estimates for readings moving at 5 vs in ``direction``,
    the reference a little ahead."""
    runtime = ctrl.compile(ControlContext(Ts=TS, friction=friction)).runtime()
    t = np.arange(N) * TS
    v = direction * 5e-3
    y = v * t
    ref = np.column_stack([y + direction * 2e-6, np.full(N, v), np.zeros(N)])
    u, estimate = np.empty(N), np.empty(N)
    for k in range(N):
        u[k] = runtime.step(y[k], t[k], ref[k])
        estimate[k] = runtime.signal("friction_estimate")
    return u, estimate


@pytest.mark.parametrize("make", [lambda: ASMC(**GAINS), PIDLuGre], ids=["asmc", "pid-lugre"])
@pytest.mark.parametrize(("direction", "side"), [(1.0, UP), (-1.0, DOWN)], ids=["up", "down"])
def test_each_direction_uses_its_own_levels(make, direction, side):
    u, estimate = _run(make(), ASYM, direction)
    u_side, estimate_side = _run(make(), side, direction)
    # the same operations on the same numbers: identical
    np.testing.assert_array_equal(u, u_side)
    np.testing.assert_array_equal(estimate, estimate_side)
    # and not vacuous: the other side's levels give another command
    other = DOWN if side is UP else UP
    assert not np.array_equal(u, _run(make(), other, direction)[0])


@pytest.mark.parametrize("make", [lambda: ASMC(**GAINS), PIDLuGre], ids=["asmc", "pid-lugre"])
def test_the_offset_is_fed_forward(make):
    axis = Axis()
    u0, est0 = _run(make(), ASYM.replace(F0=0.0), 1.0)
    u1, est1 = _run(make(), ASYM, 1.0)
    assert np.max(np.abs(u0)) < axis.u_max  # no clipping: the shift is all there is
    # F0/M added to the friction acceleration, divided by b = K_F K_u / M
    np.testing.assert_allclose(u1 - u0, ASYM.F0 / (axis.K_F * axis.K_u), rtol=1e-9)
    np.testing.assert_allclose(est1 - est0, ASYM.F0, rtol=1e-9)


def test_smc_compensates_no_offset():
    u0, _ = _run(SMC(), ASYM.replace(F0=0.0), 1.0)
    u1, _ = _run(SMC(), ASYM, 1.0)
    np.testing.assert_array_equal(u0, u1)
