"""Many closed-loop runs in one compiled, parallel call (Monte Carlo, sweeps).

:func:`simulate_batch` takes a list of :func:`~servogantry.simulation.simulate`
keyword sets (parameter sets, seeds, controllers, trajectories), packs each
chunk of runs into padded arrays and runs them with ``numba.prange`` across
the cores. Each run executes exactly the single run's sample step
(:func:`~servogantry.simulation.engine.control_sample` and
:func:`~servogantry.simulation.engine.advance`), accumulates its metrics in
the loop instead of logging every signal (:mod:`.metrics`), optionally keeps
a decimated trace, and stops on its own at divergence with a recorded
status, so one bad run never poisons the batch.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from contextlib import contextmanager

import numba as nb
import numpy as np

from servogantry.compiled import HOT
from servogantry.controllers.base import CUSTOM_KIND
from servogantry.controllers.velocity import VELOCITY_STATE_SIZE
from servogantry.models.base import ParameterError
from servogantry.models.friction import LuGre
from servogantry.models.parameters import Axis, Disturbance
from servogantry.models.plant import N_STATES, WORK_ROWS
from servogantry.simulation.assessment import (
    Assessment,
    accumulated_stats,
    assess,
    assess_result,
    reference_amplitude,
)
from servogantry.simulation.engine import (
    AxisRun,
    Integrator,
    advance,
    check_command_limit,
    check_timing,
    check_work,
    control_sample,
    minimum_substeps,
    prepare_axis,
    simulate,
)
from servogantry.simulation.engine.arguments import check_arguments, describe
from servogantry.simulation.engine.extended import check_extended, is_extended
from servogantry.simulation.metrics import (
    ACCUMULATOR_SIZE,
    METRIC_NAMES,
    accumulate_metrics,
    finish_metrics,
    new_accumulator,
    steady_start_index,
    tracking_metrics,
)
from servogantry.simulation.results import Status
from servogantry.simulation.trajectories import Sine

#: Keys a run of :func:`simulate_batch` may set (the arguments of ``simulate``).
RUN_KEYS = frozenset({
    "controller", "trajectory", "duration", "Ts", "axis", "friction", "sensor", "disturbance",
    "integrator", "nominal_axis", "nominal_friction", "initial_state", "position_limit",
    "command_limit", "metadata", "dynamics", "command_filters",
})  # fmt: skip
#: ``simulate``'s defaults, which a run's missing keys take.
_DEFAULTS = {name: p.default for name, p in inspect.signature(simulate).parameters.items()}
#: Signals of a decimated trace (besides ``time``), SI units.
TRACE_SIGNALS = ("reference", "position", "error", "command")
#: Controller signal slots per run (every built-in controller logs fewer).
_MAX_SIGNALS = 16

__all__ = ["METRIC_NAMES", "RUN_KEYS", "TRACE_SIGNALS", "simulate_batch"]


@nb.njit(**HOT)
def _run_one(
    r, Ts, n, X0, AP, FP, DP, REF, NOISE, Q, NDELAY, KIND, CP, CS0, VP, METHOD, SUBSTEPS,
    MAX_RATE, POS_LIMIT, CMD_LIMIT, STEADY, trace_every, TRACE, ACC, DONE, STATUS, EVALS,
):  # fmt: skip
    """Run ``r`` of the batch: the sample loop of ``_run_samples`` with metrics
    accumulated (``ACC[r]``) instead of a log. Scratch is allocated once per run."""
    x = X0[r].copy()
    cs = CS0[r].copy()
    vstate = np.zeros(VELOCITY_STATE_SIZE)
    delay_buf = np.zeros(NDELAY[r] + 1)
    sig = np.zeros(_MAX_SIGNALS)
    work = np.empty((WORK_ROWS, N_STATES))
    counters = np.zeros(1, dtype=np.int64)
    acc = ACC[r]
    ts = Ts[r]
    u_prev = 0.0
    done = 0
    code = 0
    for k in range(n[r]):
        u, _, _, code = control_sample(k, ts, x, REF[r, k], NOISE[r], Q[r], delay_buf, KIND[r],
                                       CP[r], cs, VP[r], vstate, sig, AP[r, 4],
                                       CMD_LIMIT[r])  # fmt: skip
        if code != 0:
            break
        e = x[0] - REF[r, k, 0]
        accumulate_metrics(acc, k, e, u, u_prev, STEADY[r])
        u_prev = u
        if trace_every > 0 and k % trace_every == 0:
            row = TRACE[r, k // trace_every]
            row[0] = REF[r, k, 0]
            row[1] = x[0]
            row[2] = e
            row[3] = u
        done = k + 1
        code = advance(k, ts, x, AP[r, 3] * u, AP[r, 3] * u, AP[r], FP[r], DP[r], METHOD[r],
                       SUBSTEPS[r], MAX_RATE[r], POS_LIMIT[r], counters, work)  # fmt: skip
        if code != 0:
            break
    DONE[r] = done
    STATUS[r] = code
    EVALS[r] = counters[0]


@nb.njit(parallel=True, **HOT)
def _run_batch(
    Ts, n, X0, AP, FP, DP, REF, NOISE, Q, NDELAY, KIND, CP, CS0, VP, METHOD, SUBSTEPS,
    MAX_RATE, POS_LIMIT, CMD_LIMIT, STEADY, trace_every, TRACE, ACC, DONE, STATUS, EVALS,
):  # fmt: skip
    """Every run of the chunk, in parallel over the cores (one run per iteration)."""
    for r in nb.prange(X0.shape[0]):
        _run_one(r, Ts, n, X0, AP, FP, DP, REF, NOISE, Q, NDELAY, KIND, CP, CS0, VP, METHOD,
                 SUBSTEPS, MAX_RATE, POS_LIMIT, CMD_LIMIT, STEADY, trace_every, TRACE, ACC,
                 DONE, STATUS, EVALS)  # fmt: skip


def _is_extended(run: dict) -> bool:
    """A run with flexible dynamics or command filters (the compiled batch loop has the
    rigid plant only: such runs go through :func:`simulate`, one at a time)."""
    return is_extended(run.get("dynamics"), run.get("command_filters"), None)


def _extended_row(run: dict, command_limit, steady_after: float, trace_every: int) -> dict:
    """The row of a run through :func:`simulate` (its metrics are those of the log)."""
    kwargs = {k: v for k, v in run.items() if k != "metadata"}
    kwargs["command_limit"] = None if math.isinf(command_limit) else command_limit
    result = simulate(**kwargs)
    done = result.time.size
    verdict = assess_result(result, steady_after)
    row = {
        **_status_columns(verdict, "" if result.status == Status.OK else result.message),
        "samples": done,
        **tracking_metrics(result, steady_after),
        "rhs_evaluations": int(result.stats["rhs_evaluations"]),
    }
    if trace_every > 0:
        trace = {"time": result.time[::trace_every].copy()}
        for name in TRACE_SIGNALS:
            trace[name] = np.ascontiguousarray(result[name][::trace_every])
        row["trace"] = trace
    return row


def _status_columns(verdict: Assessment, stop_reason: str) -> dict:
    """A row's ``status`` (lower case), ``reason`` ("" when ok) and the assessment's
    numbers (:mod:`~servogantry.simulation.assessment`)."""
    reasons = [r for r in (stop_reason, *verdict.reasons) if r]
    return {
        "status": verdict.status.lower(),
        "reason": "; ".join(reasons),
        "clip_share": verdict.clip_share,
        "error_ratio": verdict.error_ratio,
        "growth": verdict.growth,
    }


def _padded(rows: list[np.ndarray], dtype=np.float64) -> np.ndarray:
    """Stack 1-D arrays of different lengths, zero-padded on the right."""
    out = np.zeros((len(rows), max(len(a) for a in rows)), dtype=dtype)
    for i, a in enumerate(rows):
        out[i, : len(a)] = a
    return out


def _check_types(i: int, run: dict) -> dict:
    """Run ``i`` with every argument type-checked (mappings made parameter sets)."""
    names = ("controller", "trajectory", "axis", "friction", "sensor", "disturbance",
             "integrator", "nominal_axis", "nominal_friction", "initial_state")  # fmt: skip
    given = {k: run[k] for k in names if k in run}
    checked = check_arguments(
        "simulate_batch", controller_required=True, prefix=f"runs[{i}].", **given
    )
    return {**run, **{k: checked[k] for k in given}}


def _check_run(i: int, run: dict, command_limit: float | None) -> tuple[int, float, float, float]:
    """Validate run ``i``'s keys and timing; returns (samples, Ts, command limit,
    position limit)."""
    if not isinstance(run, dict):
        raise ParameterError(
            f"simulate_batch: runs[{i}] must be a dict of simulate's keyword arguments, "
            f"got {describe(run)}"
        )
    unknown = set(run) - RUN_KEYS
    if unknown:
        raise ParameterError(
            f"simulate_batch: runs[{i}] has unknown key(s) {sorted(unknown)}; "
            f"allowed: {', '.join(sorted(RUN_KEYS))}"
        )
    if "controller" not in run:
        raise ParameterError(f"simulate_batch: runs[{i}] needs a 'controller'")
    Ts = run.get("Ts", _DEFAULTS["Ts"])
    position_limit = run.get("position_limit", _DEFAULTS["position_limit"])
    position_limit = 1.0 if position_limit is None else position_limit  # closed loop: 1 m
    try:
        n = check_timing(run.get("duration", _DEFAULTS["duration"]), Ts, position_limit)
        limit = check_command_limit(run.get("command_limit", command_limit))
    except ParameterError as err:
        raise ParameterError(f"simulate_batch: runs[{i}]: {err}") from None
    return n, float(Ts), limit, float(position_limit)


def _prepare(i: int, run: dict, n: int, Ts: float) -> AxisRun:
    kwargs = {k: run[k] for k in ("axis", "friction", "sensor", "disturbance", "integrator",
                                   "nominal_axis", "nominal_friction") if k in run}  # fmt: skip
    try:
        prepared = prepare_axis(
            run["controller"], run.get("trajectory") or Sine(), n, Ts,
            initial_state=run.get("initial_state", _DEFAULTS["initial_state"]), with_log=False,
            **kwargs,
        )  # fmt: skip
    except ParameterError as err:
        raise ParameterError(f"simulate_batch: runs[{i}]: {err}") from None
    if prepared.compiled is None or prepared.kind == CUSTOM_KIND:
        raise ParameterError(
            f"simulate_batch: runs[{i}]: batch runs take built-in controllers only "
            "(run a custom kernel with simulate)"
        )
    if len(prepared.compiled.signal_names) > _MAX_SIGNALS:
        raise ParameterError(f"simulate_batch: runs[{i}]: more than {_MAX_SIGNALS} signals")
    return prepared


def check_run_size(
    what: str,
    n: int,
    Ts: float,
    run: dict,
    chunk: int | None = None,
    trace_every: int = 0,
    hint: str = "or give a smaller chunk_size",
) -> None:
    """Refuse a batch run of ``n`` samples when a chunk of ``chunk`` runs like it
    (default 4 per numba thread) needs more memory (packed reference and noise,
    trace) or the run more slope evaluations than the limits of
    :func:`~servogantry.simulation.engine.check_work` allow. ``run``: the keywords
    of ``simulate`` (``integrator``, ``axis``, ``friction``, ``disturbance``)."""
    chunk = chunk or 4 * nb.get_num_threads()
    integrator = run.get("integrator") or Integrator()
    friction = run.get("friction") or LuGre()
    disturbance = run.get("disturbance")
    disturbance = Disturbance() if disturbance is None else disturbance
    substeps = minimum_substeps(integrator, run.get("axis") or Axis(), friction, Ts)
    what = f"{what} (duration {n * Ts:.6g} s at Ts = {Ts:.6g} s)"
    per_sample = 4 * chunk + (len(TRACE_SIGNALS) * chunk / trace_every if trace_every else 0)
    check_work(f"{what}, a chunk of {chunk} runs", samples=n, values=per_sample,
               hint=hint)  # fmt: skip
    check_work(what, samples=n, values=0, substeps=substeps,
               evaluations_per_substep=4 if integrator.method == "rk4" else 7,
               sines=int(disturbance.to_array()[0]))  # fmt: skip


@contextmanager
def _numba_threads(threads: int | None):
    if threads is None:
        yield
        return
    if not (isinstance(threads, int) and 1 <= threads <= nb.config.NUMBA_NUM_THREADS):
        raise ParameterError(
            f"simulate_batch: threads = {threads!r}: an integer in 1..{nb.config.NUMBA_NUM_THREADS}"
        )
    before = nb.get_num_threads()
    nb.set_num_threads(threads)
    try:
        yield
    finally:
        nb.set_num_threads(before)


def _run_chunk(
    prepare: Callable[[int], AxisRun], Ts, n, limits, position_limits, steady_after, trace_every
) -> list[dict]:
    """Prepare and pack the chunk's runs one by one (only the packed reference
    and noise stay in memory), run them compiled, unpack one row per run."""
    R = len(n)
    n_max = int(n.max())
    REF = np.zeros((R, n_max, 3))
    NOISE = np.zeros((R, n_max))
    ACC = np.zeros((R, ACCUMULATOR_SIZE))
    small: dict[str, list] = {key: [] for key in (
        "x", "ap", "fp", "dp", "q", "delay", "kind", "cp", "cs", "vp", "method", "substeps",
        "max_rate", "steady",
    )}  # fmt: skip
    for r in range(R):
        run = prepare(r)
        REF[r, : n[r]] = run.ref
        NOISE[r, : n[r]] = run.noise
        ap, fp, dp = run.plant_arrays()
        for key, value in (
            ("x", run.x), ("ap", ap), ("fp", fp), ("dp", dp), ("q", run.sensor.resolution),
            ("delay", run.sensor.delay_samples), ("kind", run.kind), ("cp", run.cp),
            ("cs", run.cs), ("vp", run.vp), ("method", run.method),
            ("substeps", run.substeps), ("max_rate", run.integrator.max_rate_step),
            ("steady", steady_start_index(run.times, steady_after)),
        ):  # fmt: skip
            small[key].append(value)
        ACC[r] = new_accumulator(int(n[r]), small["steady"][-1], float(ap[4]))
        del run
    n_trace = (n_max + trace_every - 1) // trace_every if trace_every > 0 else 0
    TRACE = np.full((R, max(n_trace, 1), len(TRACE_SIGNALS)), np.nan)
    DONE = np.zeros(R, dtype=np.int64)
    STATUS = np.zeros(R, dtype=np.int64)
    EVALS = np.zeros(R, dtype=np.int64)
    ints = {key: np.array(small[key], np.int64) for key in ("delay", "kind", "method",
                                                             "substeps", "steady")}  # fmt: skip
    _run_batch(
        Ts, n, np.array(small["x"]), _padded(small["ap"]), _padded(small["fp"]),
        _padded(small["dp"]), REF, NOISE, np.array(small["q"]), ints["delay"], ints["kind"],
        _padded(small["cp"]), _padded(small["cs"]), _padded(small["vp"]), ints["method"],
        ints["substeps"], np.array(small["max_rate"]), position_limits, limits, ints["steady"],
        trace_every, TRACE, ACC, DONE, STATUS, EVALS,
    )  # fmt: skip
    rows = []
    for r in range(R):
        status = Status(int(STATUS[r]))
        done = int(DONE[r])
        stop = "" if status == Status.OK else f"{status.message} at t = {done * Ts[r]:.6g} s"
        amplitude = reference_amplitude(REF[r, :done, 0])  # over what ran, as from a log
        verdict = assess(accumulated_stats(ACC[r], amplitude), status.name)
        row = {
            **_status_columns(verdict, stop),
            "samples": done,
            **finish_metrics(ACC[r], done, float(Ts[r])),
            "rhs_evaluations": int(EVALS[r]),
        }
        if trace_every > 0:
            m = (done + trace_every - 1) // trace_every
            trace = {"time": np.arange(m) * trace_every * Ts[r]}
            for j, name in enumerate(TRACE_SIGNALS):
                trace[name] = TRACE[r, :m, j].copy()
            row["trace"] = trace
        rows.append(row)
    return rows


def simulate_batch(
    runs: Sequence[dict],
    *,
    steady_after: float = 1.0,
    command_limit: float | None = 1e3,
    trace_every: int = 0,
    threads: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[dict]:
    """Run many single-axis closed loops, in parallel across the cores.

    Parameters
    ----------
    runs : sequence of dict
        Each the keyword arguments of :func:`~servogantry.simulation.simulate`
        for one run (keys :data:`RUN_KEYS`; ``controller`` required, a
        built-in :class:`~servogantry.controllers.Controller`). ``metadata``
        is ignored; ``command_limit`` overrides the batch's for that run.
    steady_after : float
        Start of the steady window of ``rms_error_steady`` [s]; >= 0.
    command_limit : float or None
        A run stops as diverged (``command_limit``) when its controller asks
        for ``|u|`` beyond this [V] before clipping; None: no limit. Default
        1e3 V (100 x the amplifier's default 10 V).
    trace_every : int
        > 0: keep every ``trace_every``-th sample of :data:`TRACE_SIGNALS`.
    threads : int, optional
        numba threads (default: all cores).
    chunk_size : int, optional
        Runs packed per compiled call (default 4 per thread): bounds the
        memory of the packed references and noise (32 bytes per sample and run).
    progress : callable, optional
        Called with the finished fraction after each chunk.

    Returns
    -------
    list of dict
        One row per run, in order: ``status`` (``Status`` name, lower case),
        ``reason`` ("" when ok), ``samples`` done, the metrics of
        :data:`METRIC_NAMES` over them (SI units) and ``rhs_evaluations``;
        with ``trace_every``, ``trace``: arrays ``time`` and
        :data:`TRACE_SIGNALS`. A run's metrics equal
        ``tracking_metrics(simulate(**run))`` exactly.
    """
    if not (isinstance(steady_after, int | float) and math.isfinite(steady_after)
            and steady_after >= 0):  # fmt: skip
        raise ParameterError(f"simulate_batch: steady_after = {steady_after!r}: a number >= 0 s")
    if not (isinstance(trace_every, int) and trace_every >= 0):
        raise ParameterError(f"simulate_batch: trace_every = {trace_every!r}: an integer >= 0")
    if not isinstance(runs, Sequence) or isinstance(runs, str | bytes):
        raise ParameterError(
            f"simulate_batch: runs must be a list of dicts (simulate's keyword arguments), "
            f"got {describe(runs)}"
        )
    checked = [_check_run(i, run, command_limit) for i, run in enumerate(runs)]
    runs = [_check_types(i, run) for i, run in enumerate(runs)]
    for i, (run, check) in enumerate(zip(runs, checked, strict=True)):
        _prepare(i, run, 1, check[1])  # validate every run before anything runs
        if _is_extended(run):
            what = f"simulate_batch: runs[{i}]"
            dyn = check_extended(what, run.get("dynamics"), run.get("command_filters"), None, 1,
                                 check[1])[0]  # fmt: skip
            dyn.check_axis(run.get("axis") or Axis(), f"runs[{i}].axis")
    with _numba_threads(threads):
        size = chunk_size or 4 * nb.get_num_threads()
        if not (isinstance(size, int) and size >= 1):
            raise ParameterError(f"simulate_batch: chunk_size = {chunk_size!r}: an integer >= 1")
        for i, (run, check) in enumerate(zip(runs, checked, strict=True)):
            check_run_size(f"simulate_batch: runs[{i}]", check[0], check[1], run, size,
                           trace_every)  # fmt: skip
        rows: list[dict] = []
        for start in range(0, len(runs), size):
            stop = min(len(runs), start + size)
            if any(_is_extended(run) for run in runs[start:stop]):
                pairs = zip(runs[start:stop], checked[start:stop], strict=True)
                rows += [_extended_row(run, c[2], steady_after, trace_every) for run, c in pairs]
                if progress is not None:
                    progress(stop / len(runs))
                continue
            part = checked[start:stop]

            def prepare(r, start=start, part=part):
                return _prepare(start + r, runs[start + r], part[r][0], part[r][1])

            rows += _run_chunk(
                prepare, np.array([c[1] for c in part]),
                np.array([c[0] for c in part], np.int64), np.array([c[2] for c in part]),
                np.array([c[3] for c in part]), float(steady_after), trace_every,
            )  # fmt: skip
            if progress is not None:
                progress(stop / len(runs))
    return rows
