"""Compiled dispatch from a controller's integer id to its step kernel.

Integer dispatch (rather than passing kernels as first-class functions)
keeps the simulation loop cacheable by numba.
"""

from __future__ import annotations

import numba as nb

from servogantry.compiled import INLINE
from servogantry.controllers import asmc, openloop, pd, pid, pid_lugre

#: Every id :func:`controller_step` knows.
KNOWN_KINDS = frozenset({openloop.KIND, pd.KIND, pid.KIND, asmc.KIND, pid_lugre.KIND})


@nb.njit(**INLINE)
def controller_step(kind, p, s, y, v, t, ref, sig):
    """Run the step kernel of controller ``kind``; returns the command [V]."""
    if kind == asmc.KIND:
        return asmc.asmc_step(p, s, y, v, t, ref, sig)
    if kind == pid.KIND:
        return pid.pid_step(p, s, y, v, t, ref, sig)
    if kind == pid_lugre.KIND:
        return pid_lugre.pid_lugre_step(p, s, y, v, t, ref, sig)
    if kind == pd.KIND:
        return pd.pd_step(p, s, y, v, t, ref, sig)
    if kind == openloop.KIND:
        return openloop.open_loop_step(p, s, y, v, t, ref, sig)
    return 0.0
