"""The extended single-axis run: flexible dynamics, command filters, excitation.

:func:`~servogantry.simulation.engine.single_axis.simulate` takes this path
when the run has any of ``dynamics`` (a two-mass stage, further modes, an
actuator lag or delay: :mod:`servogantry.models.dynamics`),
``command_filters`` (:mod:`servogantry.controllers.filters`) or an
``excitation`` (volts added at the plant input, after the filters and before
the clip: the input of a frequency-response measurement). Without them the
rigid plant's loops run, bit for bit as before.

One sample at ``t_k``: the encoder reads the load or the motor (plus the
further modes); the velocity estimate; the clip window of the filter chain
(with the excitation ``r_k``) into the law's state; the law; window limit,
filter, ``+ r_k``, clip (the applied command ``u``, logged); the log row
(``position``/``velocity`` are those the encoder reads); the plant over
``[t_k, t_k + Ts]`` with the delayed, lagged force
(:mod:`servogantry.models.flexible_plant`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from servogantry.compiled import HOT, INLINE
from servogantry.controllers.base import CUSTOM_KIND
from servogantry.controllers.filters import (
    filter_from_dict,
    pack_filters,
    set_window,
    shape_command,
)
from servogantry.controllers.registry import controller_step
from servogantry.controllers.velocity import estimate_velocity
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.models.flexible_plant import EXT_WORK_ROWS, encoder_point, ext_advance
from servogantry.models.friction import friction_force, friction_state_rate
from servogantry.models.plant import MAX_SUBSTEPS, disturbance_force, substep_count
from servogantry.simulation.engine.arguments import check_params, describe
from servogantry.simulation.engine.integrator import minimum_substeps
from servogantry.simulation.engine.sample_steps import N_CORE, log_row, sense_value

CLOSED_LOOP = 0


@nb.njit(**INLINE)
def sense_extended(k, x, xp, xv, noise, q, delay_buf, vp, vstate):
    """Encoder sample and velocity estimate at ``t_k``; ``xv`` gets the encoder
    point's position and velocity and the bristle deflection (the logged state)."""
    yt, vt = encoder_point(x, xp)
    xv[0] = yt
    xv[1] = vt
    xv[2] = x[2]
    y = sense_value(k, yt, noise, q, delay_buf)
    return y, estimate_velocity(vp, vstate, y, vt)


@nb.njit(**INLINE)
def log_and_advance(k, Ts, x, xv, u, y, v_est, ap, fp, dp, xp, ref, hist, linear, method,
                     substeps, max_rate_step, position_limit, log, counters, work):  # fmt: skip
    """Log row ``k`` (state at ``t_k``), then one period of the plant; returns a
    ``Status`` code (1 diverged, 2 beyond the position limit)."""
    if log.shape[0] > 0:
        zdot = friction_state_rate(x[1], x[2], fp)
        ff = friction_force(x[1], x[2], zdot, fp)
        log_row(k, xv, u, y, v_est, ff, disturbance_force(k * Ts, x[0], dp), ref, log)
    n = substep_count(x, fp, Ts, substeps, max_rate_step)
    counters[0] += ext_advance(k, Ts, x, hist, linear, ap, fp, dp, xp, method, n, work)
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return 1
    yt, _ = encoder_point(x, xp)
    if abs(yt) > position_limit or abs(x[0]) > position_limit:
        return 2
    return 0


@nb.njit(**HOT)
def _run_extended(
    k0, k1, Ts, x, ap, fp, dp, xp, ref, noise, q, delay_buf, kind, cp, cs, window_index,
    u_law, ffp, ffs, excitation, vp, vstate, mode, hist, method, substeps, max_rate_step,
    position_limit, command_limit, log, counters,
):  # fmt: skip
    """Samples ``k0 <= k < k1`` of a built-in controller (``mode`` 0) or of the
    open-loop force table ``hist`` (``mode`` 1); returns (samples done, status)."""
    work = np.empty((EXT_WORK_ROWS, x.shape[0]))
    xv = np.empty(3)
    for k in range(k0, k1):
        y, v_est = sense_extended(k, x, xp, xv, noise, q, delay_buf, vp, vstate)
        if mode == CLOSED_LOOP:
            r = excitation[k] if excitation.shape[0] > 0 else 0.0
            lo, hi = set_window(cs, window_index, ffp, ffs, u_law, r)
            c = controller_step(kind, cp, cs, y, v_est, k * Ts, ref[k], log[k, N_CORE:])
            if not math.isfinite(c):
                return k - k0, 3
            if abs(c) > command_limit:
                return k - k0, 4
            u = shape_command(c, lo, hi, ffp, ffs, r, ap[4])
            hist[k] = ap[3] * u
        else:
            u = hist[k] / ap[3]
        code = log_and_advance(k, Ts, x, xv, u, y, v_est, ap, fp, dp, xp, ref, hist,
                                mode != CLOSED_LOOP, method, substeps, max_rate_step,
                                position_limit, log, counters, work)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


@nb.njit
def _run_extended_custom(
    step, k0, k1, Ts, x, ap, fp, dp, xp, ref, noise, q, delay_buf, cp, cs, ffp, ffs,
    excitation, vp, vstate, hist, method, substeps, max_rate_step, position_limit,
    command_limit, log, counters,
):  # fmt: skip
    """:func:`_run_extended` for a user kernel ``step`` (compiled per process):
    the filters follow its command, which it clips (or not) itself."""
    work = np.empty((EXT_WORK_ROWS, x.shape[0]))
    xv = np.empty(3)
    for k in range(k0, k1):
        y, v_est = sense_extended(k, x, xp, xv, noise, q, delay_buf, vp, vstate)
        r = excitation[k] if excitation.shape[0] > 0 else 0.0
        lo, hi = set_window(cs, -1, ffp, ffs, ap[4], r)
        c = step(cp, cs, y, v_est, k * Ts, ref[k], log[k, N_CORE:])
        if not math.isfinite(c):
            return k - k0, 3
        if abs(c) > command_limit:
            return k - k0, 4
        u = shape_command(c, lo, hi, ffp, ffs, r, ap[4])
        hist[k] = ap[3] * u
        code = log_and_advance(k, Ts, x, xv, u, y, v_est, ap, fp, dp, xp, ref, hist, False,
                                method, substeps, max_rate_step, position_limit, log,
                                counters, work)  # fmt: skip
        if code != 0:
            return k + 1 - k0, code
    return k1 - k0, 0


def _iterable(value) -> bool:
    try:
        iter(value or ())
    except TypeError:
        return False
    return True


def is_extended(dynamics, command_filters, excitation) -> bool:
    """Whether a run needs this path (anything beyond the rigid plant's loop)."""
    rigid = dynamics is None or (isinstance(dynamics, Dynamics) and dynamics.is_rigid)
    return not rigid or bool(command_filters) or excitation is not None


def check_extended(context: str, dynamics, command_filters, excitation, n: int, Ts: float):
    """Convert and check the three inputs of this path before anything runs:
    ``(Dynamics, packed filters, their state, excitation array)``."""
    dyn = check_params(context, "dynamics", dynamics, Dynamics) or Dynamics()
    if isinstance(command_filters, str | bytes | dict) or not _iterable(command_filters):
        raise ParameterError(
            f"{context}: command_filters must be a list of filters (Notch, LowPass or "
            f"mappings {{kind: ...}}), got {describe(command_filters)}"
        )
    ffp, ffs = pack_filters(list(command_filters or ()), Ts)
    if excitation is None:
        exc = np.zeros(0)
    else:
        if np.iscomplexobj(excitation):
            raise ParameterError(f"{context}: excitation must be real volts, got complex values")
        try:
            exc = np.ascontiguousarray(excitation, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{context}: excitation must be a 1-D array of volts, got {describe(excitation)}"
            ) from None
        if exc.ndim != 1 or exc.size != n:
            raise ParameterError(
                f"{context}: excitation must have one value per sample ({n}), got shape {exc.shape}"
            )
        if not np.all(np.isfinite(exc)):
            raise ParameterError(f"{context}: excitation must be finite (no NaN or inf)")
    return dyn, ffp, ffs, exc


def extended_substeps(dyn: Dynamics, integrator, Ts: float, substeps: int) -> int:
    """At least ``substeps``; more when the added dynamics' fastest rate times the
    sub-step exceeds ``integrator.max_rate_step`` (refused beyond the limit)."""
    if integrator.max_rate_step == 0.0:
        return substeps
    steps = dyn.fastest_rate() * Ts / integrator.max_rate_step
    if not steps <= MAX_SUBSTEPS:
        raise ParameterError(
            f"dynamics: the fastest rate ({dyn.fastest_rate():.6g} 1/s: the coupling mode, a "
            f"further mode or actuator.bandwidth_hz) needs {steps:.4g} sub-steps per sample "
            f"(Ts = {Ts:g} s), beyond the limit of {MAX_SUBSTEPS}: check the units of "
            "two_mass.stiffness and the masses, modes[i].frequency_hz and "
            "actuator.bandwidth_hz"
        )
    return max(substeps, math.ceil(steps))


def initial_extended_state(dyn: Dynamics, initial_state) -> np.ndarray:
    """The extended state from ``(x1, x2, z)``: the load at the motor, at rest
    relative to it; no actuator force, modes at rest."""
    x = np.zeros(dyn.n_states)
    x[0], x[1], x[2] = initial_state
    x[3], x[4] = initial_state[0], initial_state[1]
    return x


def prepare_extended(run, Ts: float, dyn: Dynamics) -> tuple[np.ndarray, int, int, float]:
    """The prepared axis ``run`` (:func:`~servogantry.simulation.engine.axis_run.prepare_axis`)
    made ready for this path: ``run.x`` the extended state and ``run.substeps`` those the
    added dynamics need; returns ``(plant parameters xp, sub-steps, the law's window
    index or -1, the window's bound u_law [V])``."""
    xp = dyn.to_array(Ts)
    run.x = initial_extended_state(dyn, run.initial_state)
    substeps = extended_substeps(dyn, run.integrator, Ts, run.substeps)
    if dyn.two_mass is not None:  # the sticking bristle mode acts on the motor mass alone
        motor = run.axis.replace(M=dyn.two_mass.motor_mass)
        substeps = max(substeps, minimum_substeps(run.integrator, motor, run.friction, Ts))
    run.substeps = substeps
    wi = run.compiled.window_index if run.compiled is not None else -1
    u_law = float(run.cs[wi + 1]) if wi >= 0 else float(run.axis.u_max)
    return xp, substeps, wi, u_law


def extended_span(run, Ts, dyn, ffp, ffs, exc, mode, force_table, position_limit, command_limit):
    """``run_span(k0, k1)`` of this path for the prepared axis ``run``
    (:func:`~servogantry.simulation.engine.axis_run.prepare_axis`); the state
    ``run.x`` becomes the extended one."""
    n = run.times.size
    xp, substeps, wi, u_law = prepare_extended(run, Ts, dyn)
    x = run.x
    ap, fp, dp = run.plant_arrays()
    hist = np.zeros(n + 1) if force_table is None else force_table
    q = run.sensor.resolution
    max_rate = run.integrator.max_rate_step
    if run.kind == CUSTOM_KIND:

        def span(k0, k1):
            return _run_extended_custom(
                run.compiled.kernel, k0, k1, Ts, x, ap, fp, dp, xp, run.ref, run.noise, q,
                run.delay_buf, run.cp, run.cs, ffp, ffs, exc, run.vp, run.vstate, hist,
                run.method, substeps, max_rate, position_limit, command_limit, run.log,
                run.counters,
            )  # fmt: skip

        return span

    def span(k0, k1):
        return _run_extended(
            k0, k1, Ts, x, ap, fp, dp, xp, run.ref, run.noise, q, run.delay_buf, run.kind,
            run.cp, run.cs, wi, u_law, ffp, ffs, exc, run.vp, run.vstate, mode, hist,
            run.method, substeps, max_rate, position_limit, command_limit, run.log, run.counters,
        )  # fmt: skip

    return span


def filters_record(command_filters) -> list[dict]:
    """The filter chain as JSON-ready mappings ``{kind: ..., ...}``."""
    chain = [filter_from_dict(f, f"command_filters[{i}]") for i, f in
             enumerate(command_filters or ())]  # fmt: skip
    return [{"kind": f.kind, **f.model_dump(mode="json")} for f in chain]
