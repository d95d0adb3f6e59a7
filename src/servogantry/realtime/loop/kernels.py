"""The loop's compiled per-sample computation, and its command filter chain.

:func:`control_sample` is one sample without filters: velocity estimate,
controller kernel, supervisor. :func:`filtered_control_sample` is the same
with a scenario's ``command_filters`` chain
(:mod:`servogantry.controllers.filters`) around the law, exactly as the
simulator runs it (``simulation.engine.extended``): the chain's clip window
into the law's state before its step (``set_window``), then window limit,
chain and clip (``shape_command``); the shaped command is the controller
output the supervisor receives, its command path is unchanged. Both are
allocation-free; :class:`CommandChain` holds the chain's packed
coefficients and memory for the loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb

from servogantry.compiled import announce_compilation
from servogantry.controllers.base import CompiledController, ControllerRuntime
from servogantry.controllers.filters import (
    CommandFilter,
    filter_from_dict,
    pack_filters,
    set_window,
    shape_command,
)
from servogantry.controllers.registry import controller_step
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.base import ParameterError
from servogantry.realtime.supervisor import STATE_LAYOUT, supervisor_step

announce_compilation()  # a first compilation of this module's kernels says so

_TRIPPED = STATE_LAYOUT.index("tripped")


@nb.njit(cache=True)
def control_sample(kind, cp, cs, vp, vs, sig, sp, ss, y, t_ctrl, ref, t, t_y, out,
                   u_applied=math.nan):  # fmt: skip
    """One sample's computation in one compiled call; returns the command [V].

    Velocity estimate and controller kernel (the ones the simulator runs;
    skipped while tripped or for a non-finite position), then
    :func:`~servogantry.realtime.supervisor.supervisor_step`. Writes the
    controller output [V] to ``out[0]`` and the velocity estimate [m/s] to
    ``out[1]``; ``u_applied`` is the command the hardware reports applying [V].
    """
    uc = 0.0
    v = vs[1]
    if ss[_TRIPPED] == 0.0 and math.isfinite(y):
        v = estimate_velocity(vp, vs, y, math.nan)
        uc = controller_step(kind, cp, cs, y, v, t_ctrl, ref, sig)
    u = supervisor_step(sp, ss, t, y, t_y, ref[0], uc, u_applied)
    out[0] = uc
    out[1] = v
    return u


@nb.njit(cache=True)
def filtered_control_sample(kind, cp, cs, window_index, u_law, fp, fs, vp, vs, sig, sp, ss, y,
                            t_ctrl, ref, t, t_y, out, u_applied=math.nan):  # fmt: skip
    """:func:`control_sample` with a command filter chain (module docstring).

    ``window_index`` is the law's ``CompiledController.window_index`` (-1:
    none), ``u_law`` [V] the limit its window keeps the filtered command
    within (its nominal ``u_max``), ``fp``/``fs`` the packed chain and its
    memory (:func:`~servogantry.controllers.filters.pack_filters`); the last
    clip is the supervisor's clamp ``u_max``. ``out[0]`` is the shaped
    command (the law's own, not finite, when it diverged: the chain's memory
    is then left as it was and the supervisor trips).
    """
    uc = 0.0
    v = vs[1]
    if ss[_TRIPPED] == 0.0 and math.isfinite(y):
        v = estimate_velocity(vp, vs, y, math.nan)
        lo, hi = set_window(cs, window_index, fp, fs, u_law, 0.0)
        uc = controller_step(kind, cp, cs, y, v, t_ctrl, ref, sig)
        if math.isfinite(uc):
            uc = shape_command(uc, lo, hi, fp, fs, 0.0, sp[0])
    u = supervisor_step(sp, ss, t, y, t_y, ref[0], uc, u_applied)
    out[0] = uc
    out[1] = v
    return u


class CommandChain:
    """A command filter chain discretised for the loop's period, with its memory.

    Parameters
    ----------
    filters : sequence of Notch, LowPass or mappings
        The chain (``{kind: notch|low-pass, ...}`` as a scenario's
        ``command_filters``), in order; empty: none.
    Ts : float
        The loop's period [s]: each filter must lie below ``1 / (2 Ts)``.
    compiled : CompiledController
        The controller (its clip window and nominal ``u_max``).
    u_max : float
        The amplifier's limit [V]: the supervisor's clamp.

    Raises
    ------
    ParameterError
        A filter that is invalid or at or above the Nyquist frequency
        (the message names ``command_filters[i]``).
    """

    def __init__(
        self,
        filters: Sequence[CommandFilter | dict],
        Ts: float,
        compiled: CompiledController,
        u_max: float,
    ) -> None:
        if isinstance(filters, dict | str) or not isinstance(filters, Sequence):
            raise ParameterError(
                f"realtime: command_filters = {filters!r}: must be a list of filters "
                "({kind: notch|low-pass, ...})"
            )
        self.filters = tuple(
            filter_from_dict(f, f"command_filters[{i}]") for i, f in enumerate(filters)
        )
        self.packed, self.state = pack_filters(self.filters, Ts)
        self.window_index = int(compiled.window_index)
        wi = self.window_index
        self.u_law = float(compiled.initial_state[wi + 1]) if wi >= 0 else float(u_max)
        self.u_max = float(u_max)

    def __len__(self) -> int:
        return len(self.filters)

    def reset(self) -> None:
        """Zero the chain's memory."""
        self.state[:] = 0.0

    def record(self) -> list[dict]:
        """The chain as JSON-ready mappings ``{kind: ..., ...}``."""
        return [{"kind": f.kind, **f.model_dump(mode="json")} for f in self.filters]

    @staticmethod
    def plain_step(rt: ControllerRuntime, y: float, t_ctrl: float, ref) -> float:
        """A user kernel's sample without a chain: ``rt.step``."""
        return rt.step(y, t_ctrl, ref)

    def custom_step(self, rt: ControllerRuntime, y: float, t_ctrl: float, ref) -> float:
        """A user kernel's sample through the chain (the simulator's custom path):
        the window (within ``u_max``, not written into its state), its step, the
        shaping; returns the shaped command [V] (the kernel's own if not finite)."""
        lo, hi = set_window(rt.state, -1, self.packed, self.state, self.u_law, 0.0)
        c = rt.step(y, t_ctrl, ref)
        if not math.isfinite(c):
            return c
        return shape_command(c, lo, hi, self.packed, self.state, 0.0, self.u_max)
