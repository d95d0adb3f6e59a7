"""``servogantry codegen``: the C99 pair of a controller, for a scenario's model and Ts.

With ``--runner`` also the standalone C real-time runner around it
(:mod:`servogantry.codegen.runner`, ``docs/runner.md``); ``servogantry
runner-log`` converts the runner's binary log to Parquet or CSV.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`.
The scenario's ``command_filters`` chain is generated into the step (the
runner's discretised for its rate). Everything is validated before anything
is written: an unknown controller, an invalid scenario, parameter file or
gain, or parameters that cannot be deployed exit with code 2 and a message
naming the key and the allowed values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from servogantry.cli.output import MAX_MEMORY_HELP, check_output_path, limits, write_errors
from servogantry.cli.output import fail as _fail
from servogantry.errors import ParameterError


def _scenario_context(scenario: str, params: Path | None, axis: str):
    """``(scenario, ControlContext, source record)`` of ``--scenario``, ``--params``, ``--axis``."""
    from servogantry.controllers import ControlContext
    from servogantry.simulation.scenario import apply_parameter_file, load_scenario

    sc = load_scenario(scenario)
    if params is not None:
        sc = apply_parameter_file(sc, params)
    suffix = "_y" if axis == "y" else ""
    if suffix and not sc.is_gantry:
        raise ParameterError(f"--axis y: scenario {sc.name!r} has one axis (x)")
    stage = getattr(sc, f"axis{suffix}")
    friction = getattr(sc, f"friction{suffix}")
    ctx = ControlContext(
        Ts=sc.Ts,
        axis=getattr(sc, f"nominal_axis{suffix}") or stage,
        friction=getattr(sc, f"nominal_friction{suffix}") or friction,
    )
    source = {"scenario": sc.name, "axis": axis}
    if params is not None:
        source["parameter_file"] = str(params)
    return sc, ctx, source


def codegen(
    controller: Annotated[
        str, typer.Argument(help="pid, smc, asmc (also pd, pid-lugre, asmc-fixed, cascade)")
    ],
    out: Annotated[Path, typer.Option(help="output folder for <name>.h and <name>.c")],
    params: Annotated[
        Path | None, typer.Option(help="parameter file (YAML: axis, friction, ...) for the model")
    ] = None,
    scenario: Annotated[
        str,
        typer.Option(help="built-in name or FILE.yaml: Ts, nominal model, gains, command_filters"),
    ] = "sine",
    float32: Annotated[bool, typer.Option("--float32", help="single precision")] = False,
    axis: Annotated[
        str | None,
        typer.Option(
            help="axis of a gantry scenario: x or y (default x; --runner: both axes in one program)"
        ),
    ] = None,
    name: Annotated[str | None, typer.Option(help="C prefix [controller name]")] = None,
    runner: Annotated[
        bool,
        typer.Option(
            "--runner",
            help="also a standalone C real-time runner (supervisor, UDP client, Makefile)",
        ),
    ] = False,
    rate: Annotated[
        float | None,
        typer.Option(
            help="--runner: loop rate [Hz] (0-100000; default the design rate 1 / Ts of the "
            "scenario; another rate is simulated first and refused where the controller fails)"
        ),
    ] = None,
    force_rate: Annotated[
        bool,
        typer.Option(
            "--force-rate", help="--runner: generate at --rate even where its simulation fails"
        ),
    ] = False,
    duration: Annotated[
        float | None,
        typer.Option(help="--runner: length of the reference (s; default the scenario's)"),
    ] = None,
    hw: Annotated[
        str | None,
        typer.Option("--hw", help="--runner: default hardware address udp://HOST:PORT"),
    ] = None,
    max_late: Annotated[
        float | None,
        typer.Option(
            help="--runner: default hold beyond one period that trips OVERRUN (s, 0-3600; "
            "default 10 periods)"
        ),
    ] = None,
    max_consecutive_misses: Annotated[
        str | None, typer.Option(hidden=True, help="removed: give --max-late")
    ] = None,
    max_memory: Annotated[
        float | None,
        typer.Option(help=f"--runner: {MAX_MEMORY_HELP}; the program holds its log in memory"),
    ] = None,
) -> None:
    """Generate C99 code of a controller (with its velocity estimator) for deployment."""
    from servogantry.codegen.generate import generate
    from servogantry.codegen.translate import TranslationError
    from servogantry.controllers import controller_class

    try:
        controller_class(controller, "CONTROLLER")
    except ParameterError as err:
        _fail(str(err))
    if axis not in ("x", "y", None):
        _fail(f"--axis = {axis!r}: must be x or y")
    if max_consecutive_misses is not None:
        _fail("--max-consecutive-misses was removed: the overrun budget is a time, give "
              "--max-late SECONDS (the hold beyond one period that trips OVERRUN)")  # fmt: skip
    check_output_path(out, "dir")
    if runner:
        with limits(max_memory):  # --max-memory checked here, before the work
            _runner(controller, out, params, scenario, float32, axis, name, rate, duration, hw,
                    max_late, force_rate)  # fmt: skip
        return
    for option, value in (("--rate", rate), ("--duration", duration), ("--hw", hw),
                          ("--max-late", max_late),
                          ("--max-memory", max_memory),
                          ("--force-rate", force_rate or None)):  # fmt: skip
        if value is not None:
            _fail(f"{option}: an option of the runner: give --runner too")
    try:
        sc, ctx, source = _scenario_context(scenario, params, axis or "x")
        code = generate(sc.controller(controller), ctx, float32=float32, name=name,
                        source=source, command_filters=sc.command_filters)  # fmt: skip
    except (ParameterError, TranslationError) as err:
        _fail(str(err))
    with write_errors("--out", out):
        header, c_file = code.write(out)
    precision = "float32" if float32 else "float64"
    typer.echo(f"{header}\n{c_file}\n({controller}, {precision}, Ts = {ctx.Ts:g} s)")


def build_runner(
    controller: str,
    scenario: str | Path = "sine",
    *,
    rate: float | None = None,
    duration: float | None = None,
    params: str | Path | None = None,
    name: str | None = None,
    hw: str = "udp://127.0.0.1:5555",
    max_late: float | None = None,
    axis: str | None = None,
    force_rate: bool = False,
):
    """The runner of a controller for a scenario and a rate (``codegen --runner``).

    Composes :func:`servogantry.codegen.runner.generate_runner` from the
    realtime side (scenario with its ``supervisor:`` section, the supervisor
    kernels) and the codegen side (the controller's C), as ``servogantry
    realtime`` composes the Python loop: the controller and the supervisor are
    compiled for ``Ts = 1 / rate`` on the scenario's nominal model, the
    reference sampled at the releases ``k / rate``.

    Parameters
    ----------
    controller : str
        A name of ``servogantry.controllers.CONTROLLERS`` with a C kernel; its
        gains from the scenario's ``gains:``.
    scenario : str or Path
        Built-in name or YAML file (optional ``supervisor:`` section, with
        ``contour_error`` [m] for a gantry); of a gantry scenario the runner
        drives both axes (one program, protocol version 3, a contour check:
        ``circle`` paths), or one axis with ``axis``.
    rate : float, optional
        Loop rate [Hz], in (0, 100 000]; default the design rate ``1 / Ts`` of the
        scenario. Another rate re-discretises the controller after a simulation at it
        (:func:`servogantry.realtime.rate_plan.plan_rate`), recorded in ``runner.json``.
    duration : float, optional
        Length of the reference [s] (default the scenario's duration).
    params : str or Path, optional
        Parameter file applied to the scenario first.
    name : str, optional
        C prefix of the controller.
    hw : str
        Default hardware address ``udp://HOST:PORT`` of the program.
    max_late : float, optional
        Default ``--max-late`` of the program [s], in [0, 3600]: the hold beyond one period
        that trips ``OVERRUN`` (default 10 periods).
    axis : {"x", "y"}, optional
        One axis of a gantry scenario: its stage, nominal model, supervisor
        limits and its component of the path; None (default): both axes of a
        gantry scenario, the one axis ``x`` of the others.
    force_rate : bool
        Generate at ``rate`` even where its simulation is not ``OK``.

    Returns
    -------
    servogantry.codegen.runner.RunnerCode

    Raises
    ------
    ParameterError
        An invalid controller, scenario, rate, duration, address or limit, or a rate at
        which the re-discretised controller's simulation is not ``OK``.
    TranslationError
        A kernel outside the translatable subset.
    """
    import math

    import numpy as np

    from servogantry.cli.runner_axes import axis_parts, contour_c, gantry_spec
    from servogantry.cli.supervisor_limits import supervisor_limits
    from servogantry.codegen.runner import (
        SupervisorSpec,
        check_max_late,
        check_rate,
        generate_runner,
    )
    from servogantry.controllers import controller_class
    from servogantry.realtime.hardware import parse_hw_url
    from servogantry.realtime.platform_check import REMEDIES
    from servogantry.realtime.rate_plan import design_rate
    from servogantry.realtime.simulate import load_supervised_scenario
    from servogantry.realtime.supervisor import (
        PARAM_LAYOUT,
        STATE_LAYOUT,
        TripReason,
        initial_state,
        supervisor_step,
        supervisor_trip,
    )
    from servogantry.simulation.engine import check_work
    from servogantry.simulation.scenario import apply_parameter_file

    controller_class(controller, "CONTROLLER")
    if rate is not None:
        check_rate(rate)
    try:
        parse_hw_url(hw)
    except ValueError as err:
        raise ParameterError(str(err)) from None
    sc, config = load_supervised_scenario(scenario)
    if params is not None:
        sc = apply_parameter_file(sc, params)
    if axis not in ("x", "y", None):
        raise ParameterError(f"--axis = {axis!r}: must be x or y")
    if axis == "y" and not sc.is_gantry:
        raise ParameterError(f"--axis y: scenario {sc.name!r} has one axis (x)")
    both = sc.is_gantry and axis is None
    axis = axis or "x"
    if rate is None:
        rate = check_rate(design_rate(sc), f"the design rate 1 / Ts of {sc.name!r}")
    check_max_late(max_late, rate)  # before the rate's simulation
    run_time = sc.duration if duration is None else duration
    if not (isinstance(run_time, int | float) and math.isfinite(run_time) and run_time > 0):
        raise ParameterError(f"--duration = {run_time!r}: must be a finite number > 0 s")
    n = int(round(min(run_time * rate, 1e15)))
    if n < 1:
        raise ParameterError(f"--duration = {run_time!r} s is shorter than one period 1/rate")
    # the memory limit checked before the rate's simulation and the reference
    check_work(f"runner: {n / rate:.6g} s at {rate:.6g} Hz", samples=n, values=24 * (1 + both),
               hint="give a shorter --duration")  # fmt: skip
    if both:
        contour_c(sc.trajectory)  # a path without a contour check refused before the work
    source = {"scenario": sc.name, "rate": rate, "runner": True}
    if params is not None:
        source["parameter_file"] = str(params)
    # unset limits derived from the controller's simulation, the hold budget (--max-late)
    checked = supervisor_limits(
        sc, config, controller, rate, max_late, ("x", "y") if both else (axis,)
    )
    config, max_late = checked.config, checked.budget["max_late"]
    parts = axis_parts(sc, config, controller, rate, axis, name=name, source=source,
                       force_rate=force_rate)  # fmt: skip
    gantry = None
    if both:
        y = axis_parts(sc, config, controller, rate, "y", name=name, source=source,
                       force_rate=force_rate)  # fmt: skip
        gantry = gantry_spec(sc, config, y)
    spec = SupervisorSpec(
        step=supervisor_step,
        trip=supervisor_trip,
        param_layout=PARAM_LAYOUT,
        state_layout=STATE_LAYOUT,
        params=parts.supervisor_params,
        initial_state=initial_state(),
        reasons=tuple((int(r), r.name, r.message) for r in TripReason),
        stop_code=int(TripReason.STOP_REQUESTED),
        overrun_code=int(TripReason.OVERRUN),
    )
    reference = sc.trajectory.sample(np.arange(n) * (1.0 / rate))
    if sc.is_gantry:  # (n, 2, 3): this axis' (or both axes') position, velocity, acceleration
        reference = reference.reshape(n, 6) if both else reference[:, 1 if axis == "y" else 0, :]
    record = {"supervisor": config.model_dump(mode="json"), "axis": "xy" if both else axis,
              "design_rate": parts.plan.design_rate, "rate_plan": parts.plan.record(),
              **checked.record()}  # fmt: skip
    if both:
        record["rate_plan_y"] = y.plan.record()
    if params is not None:
        record["parameter_file"] = str(params)
    return generate_runner(parts.code, spec, np.ascontiguousarray(reference), rate=rate,
                           scenario=sc.name, hw=hw, max_late=max_late,
                           remedies=REMEDIES,
                           record=record, gantry=gantry)  # fmt: skip


def _runner(controller, out, params, scenario, float32, axis, name, rate, duration, hw,
            max_late, force_rate) -> None:  # fmt: skip
    """``codegen --runner``: validate, then write the runner folder."""
    from servogantry.codegen.runner import DEFAULT_HW
    from servogantry.codegen.translate import TranslationError

    if float32:
        _fail("--float32: the runner is float64 (its supervisor and log are); drop --float32")
    try:
        code = build_runner(
            controller,
            scenario,
            rate=rate,
            duration=duration,
            params=params,
            name=name,
            hw=DEFAULT_HW if hw is None else hw,
            max_late=max_late,
            axis=axis,
            force_rate=force_rate,
        )
    except (ParameterError, TranslationError) as err:
        _fail(str(err))
    with write_errors("--out", out):
        paths = code.write(out)
    typer.echo("\n".join(str(p) for p in paths))
    typer.echo(code.record["rate_plan"]["statement"])
    for warning in code.record["supervisor_check"]["warnings"]:
        typer.echo(f"warning: {warning}", err=True)
    hold = code.record["supervisor_check"]["hold_budget"]
    typer.echo(f"hold budget --max-late {hold['max_late']:.6g} s ({hold['source']}): "
               f"{hold['statement']}")  # fmt: skip
    typer.echo(
        f"({controller} runner at {code.rate:g} Hz, {code.samples} samples; "
        f"build: make -C {out}; run: {Path(out) / code.program} --help)"
    )


def runner_log(
    log: Annotated[Path, typer.Argument(help="the --log file of a generated C runner")],
    out: Annotated[Path, typer.Option(help="FILE.parquet or FILE.csv to write")],
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
) -> None:
    """Convert the binary log of a generated C runner to Parquet (or CSV).

    The log of a run that did not end (killed, crashed) or is still running is
    read as far as it was written: the message says how many rows were recovered.
    """
    from servogantry.codegen.runner import read_runner_log

    if out.suffix.lower() not in (".parquet", ".csv"):
        _fail(f"--out {str(out)!r}: the file must end in .parquet or .csv")
    check_output_path(out, "file")
    if out.exists() and not out.is_file():  # a FIFO would block the write
        _fail(f"--out {str(out)!r}: exists and is not a regular file (a FIFO or device)")
    try:
        with limits(max_memory):  # the log's rows are checked against it before reading
            frame = read_runner_log(log)
    except ParameterError as err:
        _fail(str(err))
    with write_errors("--out", out):
        if out.suffix.lower() == ".csv":
            frame.to_csv(out, index=False)
        else:
            frame.to_parquet(out, index=False)
    typer.echo(f"{out}: {len(frame)} rows, {len(frame.columns)} columns")
    if not frame.attrs["closed"]:
        partial = frame.attrs["partial_row_bytes"]
        cut = f"; a partial last row ({partial} bytes) left out" if partial else ""
        seq = frame["seq"] if "seq" in frame and len(frame) else None
        span = f" (seq {seq.iloc[0]}..{seq.iloc[-1]})" if seq is not None else ""
        typer.echo(
            f"{log}: the log was not closed (its run was killed, crashed or is still running): "
            f"recovered {len(frame)} rows{span}{cut}"
        )
