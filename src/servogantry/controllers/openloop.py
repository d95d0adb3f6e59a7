"""Open-loop command: a prescribed voltage sequence, held per sample.

Packed params: the command at each sample [V]; state ``[k]``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numba as nb
import numpy as np

from servogantry.compiled import HOT
from servogantry.controllers.base import ControlContext, Controller

KIND = 0


@nb.njit(**HOT)
def open_loop_step(p, s, y, v, t, ref, sig):
    """Return the next stored command [V] (the last one once exhausted)."""
    k = int(s[0])
    if k >= p.shape[0]:
        k = p.shape[0] - 1
    s[0] += 1.0
    return p[k]


class OpenLoopCommand(Controller):
    """A prescribed command sequence ``u_k`` [V], one value per control sample.

    Parameters
    ----------
    command : array, shape (N,)
        Command at the sample instants [V]; finite.
    """

    name: ClassVar[str] = "open_loop"
    kind: ClassVar[int] = KIND
    kernel: ClassVar[Callable] = staticmethod(open_loop_step)
    command: tuple[float, ...]

    def _pack(self, ctx: ControlContext):
        return np.asarray(self.command, dtype=np.float64), np.zeros(1), ()
