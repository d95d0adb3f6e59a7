"""How long a controller tolerates its command being held: the default hold budget ``max_late``.

A period without a fresh sample, or a loop that runs late, holds the last
command (the stale policy of :mod:`servogantry.realtime.loop.overrun`: zero-order
hold, the controller not stepped). :func:`tolerated_hold` finds, by
simulation, the longest hold ``H`` after which the stage's error still stays
within the supervisor's following-error limit:

1. the loop is simulated in simulated time as the deployed loop runs it
   (the scenario's stage, :class:`~servogantry.realtime.virtual_hw.stage.VirtualStage`;
   the loop's compiled kernels ``control_sample`` / ``filtered_control_sample``; the
   supervisor's clamp and rate limit; ``sync="clock"`` at ``rate``);
2. the hold starts at the *worst instants* of the reference: the first instant of
   largest ``|reference acceleration|`` and the first two velocity reversals
   (:data:`MAX_INSTANTS` at most; ``t = 0`` for a reference that never moves).
   From a snapshot of the run at each instant, ``k`` periods are stale (the frozen
   sample, the supervisor stepped with the held controller output), then the loop
   goes on for :data:`RECOVERY` seconds;
3. the error is the true position minus the reference over the hold and the
   recovery; ``k`` doubles from 1 until the error leaves the limit, then a
   bisection finds the largest ``k`` that keeps it (to one period), for the worst
   of the instants; the search stops at :data:`MAX_HOLD` seconds.

``H = (k + 1) T`` (the command's own period plus ``k`` stale ones) and
``max_late = H - T = k T``; 0 when a single stale period already breaks the
bound (or the run without a hold does). Results are cached per process.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from servogantry.controllers.base import CUSTOM_KIND, ControlContext
from servogantry.controllers.velocity import bridge_gap, gap_periods
from servogantry.models.base import ParameterError
from servogantry.realtime.loop.kernels import CommandChain, control_sample, filtered_control_sample
from servogantry.realtime.simulate import compile_for
from servogantry.realtime.supervisor import Supervisor, SupervisorConfig, supervisor_step
from servogantry.realtime.virtual_hw.stage import VirtualStage
from servogantry.simulation.scenario import Scenario

__all__ = ["HoldBudget", "run_hold_budget", "tolerated_hold"]

#: Most hold instants tried.
MAX_INSTANTS = 3
#: Time simulated after each hold [s] (the error peaks within a few closed-loop time constants).
RECOVERY = 0.05
#: Longest hold searched [s] (twice the virtual drive's 50-ms command watchdog): a controller
#: that tolerates more gets this (``capped``).
MAX_HOLD = 0.1
#: Limits of the simulated supervisor that must not trip (only the error is judged).
_UNREACHED = {"position_min": -1e9, "position_max": 1e9, "following_error_max": 1e9,
              "stale_timeout": 1e9, "max_speed": 1e9, "amplifier_tolerance": None}  # fmt: skip
_CACHE: dict = {}


@dataclass(frozen=True)
class HoldBudget:
    """:func:`tolerated_hold`'s answer.

    Parameters
    ----------
    hold : float
        ``H`` [s]: the longest the command may stay unchanged (one period included).
    max_late : float
        ``H - period`` [s], >= 0: the hold budget beyond one period.
    period : float
        The loop period ``T`` [s].
    held_periods : int
        Stale periods tolerated, ``max_late / T``.
    following_error_max : float
        The bound [m].
    instants : tuple of float
        Where holds started [s].
    worst_error : float
        Largest error [m] with the tolerated hold (at the worst instant).
    capped : bool
        The search reached :data:`MAX_HOLD` (or the run's end) without leaving the bound.
    statement : str
        One sentence with the numbers.
    """

    hold: float
    max_late: float
    period: float
    held_periods: int
    following_error_max: float
    instants: tuple[float, ...]
    worst_error: float
    capped: bool
    statement: str

    def record(self) -> dict:
        """Plain mapping (seconds, metres) for JSON."""
        return {"hold": self.hold, "max_late": self.max_late, "period": self.period,
                "held_periods": self.held_periods, "following_error_max": self.following_error_max,
                "instants": list(self.instants), "worst_error": self.worst_error,
                "capped": self.capped, "statement": self.statement}  # fmt: skip


def hold_instants(reference: np.ndarray) -> list[int]:
    """Sample indices where a hold hurts most: the first largest ``|acceleration|``, then the
    first two velocity reversals (those within 10 periods of one already taken dropped).

    Parameters
    ----------
    reference : ndarray, shape (n, 3)
        ``[yd, yd', yd'']`` [m, m/s, m/s^2] at the samples.
    """
    acc = np.abs(reference[:, 2])
    vel = reference[:, 1]
    candidates = []
    if acc.max() > 0.0:
        candidates.append(int(np.argmax(acc)))
    moving = np.flatnonzero(vel != 0.0)
    if moving.size:
        sign = np.sign(vel[moving])
        candidates.extend(int(moving[i + 1]) for i in np.flatnonzero(np.diff(sign) != 0)[:2])
    picked: list[int] = []
    for k in sorted(candidates):
        if all(abs(k - p) > 10 for p in picked):
            picked.append(k)
    return picked[:MAX_INSTANTS] or [0]


class _HeldLoop:
    """The loop of ``sync="clock"`` in simulated time, with snapshots and stale periods."""

    def __init__(self, scenario, controller, period, config, axis):
        suffix = "_y" if scenario.is_gantry and axis == "y" else ""
        if scenario.is_gantry and isinstance(controller, str):
            nominal = {f: getattr(scenario, f"nominal_{f}{suffix}") or getattr(scenario, f + suffix)
                       for f in ("axis", "friction")}  # fmt: skip
            ctx = ControlContext(Ts=period, **nominal)
            compiled = scenario.controller(controller).compile(ctx)
        else:
            compiled = compile_for(scenario, controller, period)
        self.stage = VirtualStage(scenario, step=period, axis=axis if scenario.is_gantry else None)
        n = int(round(scenario.duration / period))
        ref = np.asarray(scenario.trajectory.sample(np.arange(n) * period), dtype=np.float64)
        self.ref = np.ascontiguousarray(ref[:, 1 if suffix else 0, :] if ref.ndim == 3 else ref)
        self.T = period
        self.rt = compiled.runtime()
        limits = {**config.model_dump(), **_UNREACHED}
        self.sup = Supervisor(SupervisorConfig(**limits), period, self.stage.axis)
        self.chain = CommandChain(scenario.command_filters, period, compiled, self.sup.u_max)
        self.out = np.zeros(2)
        self.k = 0
        self.uc = 0.0
        self.m = (0.0, -math.inf)
        self.stage.apply(0.0)  # enable

    def snapshot(self):
        return copy.deepcopy((self.stage, self.rt, self.sup.state, self.chain.state, self.k,
                              self.uc, self.m))  # fmt: skip

    def restore(self, snap) -> None:
        stage, rt, ss, fs, self.k, self.uc, self.m = copy.deepcopy(snap)
        self.stage, self.rt = stage, rt
        self.sup.state[:] = ss
        self.chain.state[:] = fs

    def run(self, until: int, stale: int = 0) -> float:
        """Run samples up to ``until`` (exclusive), the first ``stale`` of them stale;
        returns the largest ``|true position - reference|`` [m] over them."""
        stage, rt, ch, sp, ss, out, T = self.stage, self.rt, self.chain, self.sup.params, \
            self.sup.state, self.out, self.T  # fmt: skip
        c = rt.compiled
        worst = 0.0
        stale_until = self.k + stale
        while self.k < min(until, len(self.ref)):
            k = self.k
            t = k * T
            stage.advance(t)
            row = self.ref[k]
            if not math.isfinite(stage.x[0]):  # diverged: beyond any bound
                return math.inf
            worst = max(worst, abs(stage.x[0] - row[0]))
            if k < stale_until:  # the frozen sample, the controller not stepped
                u = supervisor_step(sp, ss, t, self.m[0], self.m[1], row[0], self.uc, math.nan)
            else:
                y = stage.measure()
                if t - self.m[1] > 1.5 * T:  # after the hold, as the deployed loop does
                    bridge_gap(c.velocity_params, rt.velocity_state, y,
                               gap_periods(t, self.m[1], T))  # fmt: skip
                self.m = (y, t)
                if c.kind == CUSTOM_KIND:
                    self.uc = ch.custom_step(rt, y, t, row) if len(ch) else rt.step(y, t, row)
                    u = supervisor_step(sp, ss, t, y, t, row[0], self.uc, math.nan)
                elif len(ch):
                    u = filtered_control_sample(c.kind, c.params, rt.state, ch.window_index,
                                                ch.u_law, ch.packed, ch.state, c.velocity_params,
                                                rt.velocity_state, rt.signals, sp, ss, y, t, row,
                                                t, t, out, math.nan)  # fmt: skip
                    self.uc = out[0]
                else:
                    u = control_sample(c.kind, c.params, rt.state, c.velocity_params,
                                       rt.velocity_state, rt.signals, sp, ss, y, t, row, t, t,
                                       out, math.nan)  # fmt: skip
                    self.uc = out[0]
            stage.apply(u)
            self.k += 1
        return worst


def _check(scenario, rate, following_error_max, axis) -> None:
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"tolerated_hold: scenario must be a Scenario, got {scenario!r}")
    if rate is not None and not (isinstance(rate, int | float) and math.isfinite(rate)
                                 and 0 < rate <= 1e5):  # fmt: skip
        raise ParameterError(f"tolerated_hold: rate = {rate!r}: must be a number in (0, 1e5] Hz")
    fe = following_error_max
    if fe is not None and not (isinstance(fe, int | float) and math.isfinite(fe) and fe > 0):
        raise ParameterError(f"tolerated_hold: following_error_max = {fe!r}: must be > 0 m")
    if axis not in ("x", "y") or (axis == "y" and not scenario.is_gantry):
        raise ParameterError(f"tolerated_hold: axis = {axis!r}: must be x (or y on a gantry)")


def tolerated_hold(
    scenario: Scenario,
    controller="pid",
    rate: float | None = None,
    *,
    following_error_max: float | None = None,
    axis: str = "x",
    supervisor: SupervisorConfig | None = None,
) -> HoldBudget:
    """The longest command hold ``controller`` tolerates on ``scenario`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario (stage, reference, gains, command filters); rigid dynamics.
    controller : str, Controller, CustomController or CompiledController
        The control law (a name: the scenario's gains).
    rate : float, optional
        Loop rate [Hz], in (0, 1e5]; default the design rate ``1 / Ts``.
    following_error_max : float, optional
        The bound [m], > 0; default the supervisor's (``supervisor`` or
        ``SupervisorConfig()``).
    axis : {"x", "y"}
        The axis of a gantry scenario.
    supervisor : SupervisorConfig, optional
        The deployed supervisor: its clamp and rate limit shape the simulated command.
    """
    _check(scenario, rate, following_error_max, axis)
    config = supervisor or SupervisorConfig()
    fe = float(following_error_max if following_error_max is not None
               else config.following_error_max)  # fmt: skip
    period = 1.0 / float(rate) if rate is not None else float(scenario.Ts)
    key = None
    if isinstance(controller, str):
        key = (scenario.model_dump_json(), controller, period, fe, axis, config.model_dump_json())
        if key in _CACHE:
            return _CACHE[key]
    loop = _HeldLoop(scenario, controller, period, config, axis)
    instants = hold_instants(loop.ref)
    recovery = int(math.ceil(RECOVERY / period))
    cap = max(1, int(MAX_HOLD / period))
    best, base_error = cap, 0.0
    snaps = []

    def error(i: int, k: int) -> float:
        loop.restore(snaps[i])
        return loop.run(instants[i] + k + recovery, stale=k)

    def search(i: int, upper: int) -> int:
        """The largest k <= upper keeping the bound at instant i (the error taken to grow
        with k: doubling, then bisection)."""
        if upper <= 0 or error(i, upper) <= fe:
            return max(upper, 0)
        lo, k = 0, 1
        while k < upper and error(i, k) <= fe:
            lo, k = k, 2 * k
        hi = min(upper, k)
        while hi - lo > 1:  # lo keeps the bound, hi breaks it
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if error(i, mid) <= fe else (lo, mid)
        return lo

    for i, start in enumerate(instants):
        if snaps:
            loop.restore(snaps[-1])
        loop.run(start)
        snaps.append(loop.snapshot())
        best = min(best, len(loop.ref) - start)
        base_error = error(i, 0)
        if base_error > fe:  # out of the bound without any hold
            best = 0
            break
        best = search(i, best)
    # the error need not grow with the hold: the result is verified at every instant
    while best and (bad := [i for i in range(len(snaps)) if error(i, best) > fe]):
        best = search(bad[0], best - 1)
    capped = best > 0 and best == min(cap, len(loop.ref) - instants[-1])
    if best or base_error <= fe:  # the error of the tolerated hold, or of the first that breaks
        worst = max(error(i, max(best, 1)) for i in range(len(snaps)))
    else:
        worst = base_error
    budget = _budget(
        period, fe, [k * period for k in instants], best, worst, capped, unheld=base_error > fe
    )
    if key is not None:
        _CACHE[key] = budget
    return budget


def _budget(period, fe, instants, k, worst, capped, unheld) -> HoldBudget:
    us = 1e6
    at = ", ".join(f"{t:g}" for t in instants)
    if unheld:
        statement = (
            f"At {1 / period:g} Hz the error leaves the following-error limit {fe * us:.4g} µm "
            f"even without a hold (largest {worst * us:.4g} µm from t = {at} s): no late period "
            "is tolerated, max_late = 0"
        )
    elif k == 0:
        statement = (
            f"A single held period at {1 / period:g} Hz already takes the error beyond the "
            f"following-error limit {fe * us:.4g} µm (largest {worst * us:.4g} µm, holds from t = "
            f"{at} s): the controller tolerates no late period, max_late = 0"
        )
    else:
        bound = "at least " if capped else ""
        statement = (
            f"The controller tolerates {bound}{k} held period(s) at {1 / period:g} Hz: a hold of "
            f"{(k + 1) * period * 1e3:.4g} ms from t = {at} s keeps the error at {worst * us:.4g} "
            f"µm at most, within the following-error limit {fe * us:.4g} µm, so max_late = "
            f"{k * period * 1e3:.4g} ms"
        )
    return HoldBudget(hold=(k + 1) * period, max_late=k * period, period=period, held_periods=k,
                      following_error_max=fe, instants=tuple(instants), worst_error=worst,
                      capped=capped, statement=statement)  # fmt: skip


def run_hold_budget(scenario, controller: str, rate: float, config, given=None, *,
                    axis: str = "x") -> dict:  # fmt: skip
    """A run's hold budget: ``given`` [s] (``--max-late``) when not None, else the controller's
    :func:`tolerated_hold` at ``rate`` [Hz] under the supervisor ``config`` (its
    following-error limit the bound), else, where the stage cannot be simulated (e.g.
    non-rigid dynamics), :data:`~servogantry.realtime.loop.overrun.DEFAULT_MAX_LATE_PERIODS`
    periods. Returns a plain mapping with ``max_late`` [s], ``source`` (``"given"``,
    ``"simulation"`` or ``"default"``) and ``statement``."""
    from servogantry.realtime.loop.overrun import DEFAULT_MAX_LATE_PERIODS, default_max_late

    if given is not None:
        return {"max_late": given, "source": "given", "statement": f"--max-late {given:g} s"}
    try:
        hold = tolerated_hold(scenario, controller, rate, axis=axis,
                              following_error_max=config.following_error_max,
                              supervisor=config)  # fmt: skip
    except ParameterError as err:  # e.g. non-rigid dynamics: the virtual stage cannot run them
        late = default_max_late(1.0 / rate)
        return {"max_late": late, "source": "default",
                "statement": f"{DEFAULT_MAX_LATE_PERIODS} periods, {late * 1e3:.4g} ms (the "
                             f"tolerated hold cannot be simulated: {err})"}  # fmt: skip
    return {**hold.record(), "source": "simulation"}
