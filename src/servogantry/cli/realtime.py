"""``servogantry realtime`` and ``servogantry recover-log``: run a controller against hardware.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`
(``servogantry virtual-hw``, the stage on the other side: :mod:`servogantry.cli.virtual_hw`).

``realtime`` exits with 0 when the run finished, 1 when the safety
supervisor tripped, 130 when interrupted (Ctrl-C), 2 on a usage error or
unreachable hardware and 5 when the platform pre-check refused the run
(:mod:`servogantry.realtime.platform_check`: the machine's wake-up latency
exceeds the hold budget ``--max-late``, by default the controller's tolerated
hold, :mod:`servogantry.realtime.hold_budget`). The log (``--log``) keeps
every sample in every case.
A scenario's ``command_filters`` run in the loop, discretised for ``--rate``,
as the simulator runs them; its ``dynamics`` describe the machine, which the
loop drives as it is. The loop runs at the controller's design rate unless
``--rate`` says otherwise (:mod:`servogantry.realtime.rate_plan`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from servogantry.cli.output import MAX_MEMORY_HELP, check_output_path, console, limits, write_errors
from servogantry.cli.output import fail as _fail
from servogantry.errors import ParameterError

_EXIT = {"finished": 0, "tripped": 1, "interrupted": 130, "refused": 5}
#: The loop's CPU affinity and memory lock (``realtime``, ``rt-check``).
CpuOption = Annotated[
    str | None, typer.Option(help="pin the loop to these CPUs (e.g. 1, 0,1 or 0-1)")
]
LockMemoryOption = Annotated[
    bool, typer.Option("--lock-memory", help="lock the process's memory in RAM (mlockall)")
]
_US = 1e6


def _num(value, scale: float = 1.0, spec: str = ".1f") -> str:
    """A figure of the summary, or ``n/a`` when it could not be computed (None)."""
    return "n/a" if value is None else format(value * scale, spec)


def _triple(summary: dict, key: str) -> str:
    return " / ".join(_num(summary[f"{key}_{q}"], _US) for q in ("p50", "p99", "max"))


def _summary_table(summary: dict) -> Table:
    table = Table(title=f"realtime: {summary['status']}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    hw = summary["hardware"]
    limit = summary["max_late"]
    rows = [
        ("samples / releases", f"{summary['samples']} / {summary['ticks']}"),
        ("rate requested / achieved [Hz]",
         f"{summary['rate']:g} / {_num(summary['rate_achieved'], spec='.2f')}"),
        ("jitter p50 / p99 / max [us]", _triple(summary, "jitter")),
        ("compute p50 / p99 / max [us]", _triple(summary, "compute")),
        ("deadline misses", str(summary["deadline_misses"])),
        ("skipped releases", str(summary["skipped_ticks"])),
        ("stale periods (share)",
         f"{summary['stale_samples']} ({_num(summary['stale_share'], 100, '.2f')} %)"),
        ("longest hold / budget [ms]", f"{_num(summary['longest_hold'], 1e3, '.3f')} / "
         + ("never" if limit is None else f"{(summary['period'] + limit) * 1e3:.3f}")),
        ("log rows dropped", str(summary["log_dropped"])),
        ("tracking error RMS / max [µm]",
         f"{_num(summary['rms_error'], _US, '.3f')} / {_num(summary['max_error'], _US, '.3f')}"),
        ("position packets received / lost",
         f"{hw.get('packets_received', 0)} / {hw.get('packets_lost', 0)}"),
        ("supervisor", summary["trip_message"]),
    ]  # fmt: skip
    for name, value in rows:
        table.add_row(escape(name), escape(value))
    return table


def _check_rate(rate: float, what: str, highest: float) -> None:
    """A loop rate the loop can schedule: finite, > 0, at most ``highest`` [Hz]."""
    finite_positive(what, rate)
    if rate > highest:
        _fail(f"{what} = {rate:g} Hz: beyond the limit of {highest:g} Hz (a period of "
              f"{1e6 / highest:g} us): the loop cannot be scheduled that fast")  # fmt: skip


def finite_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        _fail(f"{name} = {value!r}: must be a finite number > 0")


def realtime(
    scenario: Annotated[
        str, typer.Argument(help="built-in name or FILE.yaml (may hold a supervisor: section)")
    ],
    hw: Annotated[str, typer.Option("--hw", help="hardware address udp://HOST:PORT")],
    controller: Annotated[str, typer.Option(help="controller (pid, pd, smc, asmc, ...)")] = "pid",
    rate: Annotated[
        float | None,
        typer.Option(
            help="loop rate [Hz] (default the design rate 1 / Ts of the scenario; another rate "
            "is simulated first and refused where the controller fails)"
        ),
    ] = None,
    force_rate: Annotated[
        bool, typer.Option("--force-rate", help="run at --rate even where its simulation fails")
    ] = False,
    duration: Annotated[
        float | None, typer.Option(help="run time (s; default: the scenario's duration)")
    ] = None,
    log: Annotated[
        Path | None, typer.Option(help="log every sample to FILE.parquet or FILE.csv")
    ] = None,
    spin: Annotated[float, typer.Option(help="busy-wait before each release (s)")] = 2e-4,
    json_output: Annotated[
        bool, typer.Option("--json", help="print the summary as JSON instead of a table")
    ] = False,
    connect_timeout: Annotated[
        float, typer.Option(help="wait this long for the hardware's first position (s; <= 3600)")
    ] = 3.0,
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
    max_late: Annotated[
        float | None,
        typer.Option(
            help="hold budget [s]: trip OVERRUN when the command is held longer than one period "
            "plus this (>= 0; inf: never; default the controller's tolerated hold, simulated)"
        ),
    ] = None,
    max_consecutive_misses: Annotated[
        int | None, typer.Option(hidden=True, help="removed: give --max-late")
    ] = None,
    sync: Annotated[
        str,
        typer.Option(
            help="what releases a period: hardware (the arrival of each sample; hardware that "
            "streams at --rate) or clock (the loop's own clock, the newest sample read)"
        ),
    ] = "hardware",
    stale: Annotated[
        str, typer.Option(help="a period without a new sample: hold (the last command)")
    ] = "hold",
    platform_check: Annotated[
        float,
        typer.Option(
            help="measure this machine's wake-up latency at --rate for this long before the "
            "run, refuse (exit 5) when it exceeds --max-late (s; 0: off)"
        ),
    ] = 0.5,
    force_platform: Annotated[
        bool,
        typer.Option("--force-platform", help="run even where the platform pre-check refuses"),
    ] = False,
    priority: Annotated[
        int | None,
        typer.Option(help="run the loop at real-time priority SCHED_FIFO (1-99; Linux)"),
    ] = None,
    cpu: CpuOption = None,
    lock_memory: LockMemoryOption = False,
    lockstep: Annotated[
        bool,
        typer.Option(
            "--lockstep",
            help="advance with a virtual-hw --lockstep stage, one sample per command, whatever "
            "the wall clock (reproduces simulate)",
        ),
    ] = False,
    if_refused: Annotated[
        str,
        typer.Option(
            help="when the OS refuses --priority, --cpu or --lock-memory: fail (exit 2) or "
            "warn (and run without it)"
        ),
    ] = "fail",
) -> None:
    """Run a controller at a fixed rate against hardware, behind the safety supervisor."""
    from servogantry.cli.supervisor_limits import supervisor_limits
    from servogantry.controllers import controller_class
    from servogantry.realtime.hardware import HardwareError, UdpHardware, connect_udp, parse_hw_url
    from servogantry.realtime.lockstep_hw import LockstepUdpHardware
    from servogantry.realtime.loop import (
        MAX_RATE,
        STALE_POLICIES,
        SYNC_MODES,
        CommandChain,
        FileSink,
        RealtimeLoop,
        check_loop_work,
    )
    from servogantry.realtime.loop.logfile import check_log_path
    from servogantry.realtime.loop.overrun import platform_figures
    from servogantry.realtime.loop.result import json_ready
    from servogantry.realtime.rate_plan import design_rate, plan_rate
    from servogantry.realtime.scheduling import (
        RealtimeSetupError,
        apply_realtime_setup,
        parse_cpus,
        priority_range,
    )
    from servogantry.realtime.simulate import compile_for, load_supervised_scenario
    from servogantry.realtime.supervisor import Supervisor
    from servogantry.simulation.results import package_version

    try:
        host, port = parse_hw_url(hw)
    except ValueError as err:
        _fail(str(err))
    try:
        controller_class(controller, "--controller")
    except ParameterError as err:
        _fail(str(err))
    if rate is not None:
        _check_rate(rate, "--rate", MAX_RATE)
    if duration is not None:
        finite_positive("--duration", duration)
    if not (math.isfinite(spin) and spin >= 0):
        _fail(f"--spin = {spin!r}: must be a finite number >= 0 s")
    finite_positive("--connect-timeout", connect_timeout)
    if connect_timeout > 3600:  # the C runner's bound: a typo must not wait for ever
        _fail(f"--connect-timeout = {connect_timeout:g} s: must be in (0, 3600] s")
    if max_consecutive_misses is not None:
        _fail("--max-consecutive-misses was removed: the miss budget is a time, give --max-late "
              "SECONDS (the longest the command may be held beyond one period)")  # fmt: skip
    if max_late is not None and not max_late >= 0:
        _fail(f"--max-late = {max_late!r}: must be a number >= 0 s (inf: never trip)")
    if sync not in SYNC_MODES:
        _fail(f"--sync = {sync!r}: must be one of {', '.join(SYNC_MODES)}")
    if stale not in STALE_POLICIES:
        _fail(f"--stale = {stale!r}: must be one of {', '.join(STALE_POLICIES)}")
    if not (math.isfinite(platform_check) and 0 <= platform_check <= 60):
        _fail(f"--platform-check = {platform_check!r}: must be in 0-60 s (0: off)")
    lo, hi = priority_range()
    if priority is not None and not lo <= priority <= hi:
        _fail(f"--priority = {priority}: must be an integer in {lo}-{hi} (SCHED_FIFO)")
    if if_refused not in ("fail", "warn"):
        _fail(f"--if-refused = {if_refused!r}: must be fail or warn")
    try:
        cpus = parse_cpus(cpu) if cpu is not None else None
    except ParameterError as err:
        _fail(str(err))
    if log is not None and log.suffix.lower() not in FileSink.SUFFIXES:
        _fail(f"--log {str(log)!r}: the file must end in .parquet or .csv")
    if log is not None:
        check_output_path(log, "file", "--log")
        try:
            check_log_path(log)  # a FIFO would block the writer
        except ParameterError as err:
            _fail(str(err))
    try:  # an address the OS refuses (a subnet's broadcast x.x.x.255), before the work
        connect_udp(host, port, hw).close()
    except HardwareError as err:
        _fail(str(err))
    try:
        sc, config = load_supervised_scenario(scenario)
        if sc.is_gantry:
            raise ParameterError(
                f"scenario {sc.name!r} has a 2-D trajectory: realtime runs one axis"
            )
        if rate is None:
            rate = design_rate(sc)
            _check_rate(rate, f"the design rate 1 / Ts of {sc.name!r}", MAX_RATE)
        T = 1.0 / rate
        run_time = duration if duration is not None else sc.duration
        n = int(round(min(run_time * rate, 1e15)))
        if n < 1:
            raise ParameterError(f"--duration {run_time!r} s is shorter than one period 1/rate")
        with limits(max_memory):
            check_loop_work(rate, n, in_memory=False)  # before the simulation and reference
        plan = plan_rate(sc, controller, rate, following_error_max=config.following_error_max,
                         force=force_rate)  # fmt: skip
        # unset limits derived from the simulation, given ones checked, the hold budget
        checked = supervisor_limits(sc, config, controller, rate, max_late, ("x",))
        config, budget = checked.config, checked.budget
        for warning in checked.check.warnings:
            typer.echo(f"warning: {warning}", err=True)
        compiled = compile_for(sc, controller, T)
        supervisor = Supervisor(config, T, sc.axis)
        chain = CommandChain(sc.command_filters, T, compiled, supervisor.u_max)  # checked here
        import numpy as np

        reference = sc.trajectory.sample(np.arange(n) * T)
        metadata = {
            "scenario": sc.name, "controller": controller, "rate": rate, "duration": n * T,
            "design_rate": plan.design_rate, "rate_plan": plan.record(),
            "hw": hw, "supervisor": config.model_dump(mode="json"),
            "supervisor_check": checked.check.record(),
            **({"command_filters": chain.record()} if len(chain) else {}),
            "version": package_version(),
        }  # fmt: skip
        if log is not None:
            with write_errors("--log", log):
                log.parent.mkdir(parents=True, exist_ok=True)
        hardware = (LockstepUdpHardware(host, port, T, connect_timeout) if lockstep
                    else UdpHardware(host, port, connect_timeout=connect_timeout))  # fmt: skip
        with limits(max_memory), write_errors("--log", log or ""):
            loop = RealtimeLoop(hardware, compiled, supervisor, reference, rate, log=log,
                                spin=spin, metadata=metadata,
                                command_filters=sc.command_filters,
                                max_late=budget["max_late"], stale=stale,
                                sync="clock" if lockstep else sync)  # fmt: skip
    except ParameterError as err:
        _fail(str(err))
    try:  # before connecting: a refusal fails without holding the hardware's session
        setup = apply_realtime_setup(priority, cpus, lock_memory, strict=if_refused == "fail")
    except RealtimeSetupError as err:
        _fail(f"{err} (give --if-refused warn to run without it)")
    for warning in setup.warnings:
        typer.echo(f"warning: {warning}; running without it", err=True)
    if setup.applied:
        typer.echo(f"realtime: {', '.join(setup.applied)}", err=True)
    typer.echo(f"realtime: hold budget: {budget['statement']}", err=True)
    check = {"seconds": 0.0, "held": None, "forced": False}
    if platform_check > 0 and not lockstep:
        check = _platform_check(rate, platform_check, budget["max_late"], force_platform)
        if not check["held"] and not force_platform:
            setup.restore()
            _refuse(check, budget, json_output)
        verdict = ("within the budget" if check["held"]
                   else "beyond the budget: --force-platform, running anyway")  # fmt: skip
        typer.echo(f"realtime: {platform_figures(check)}, {verdict}", err=True)
    try:
        hardware.open()
    except HardwareError as err:
        setup.restore()
        _fail(str(err))
    typer.echo(f"realtime: {plan.statement}", err=True)
    filters = f" through {len(chain)} command filter(s)" if len(chain) else ""
    typer.echo(
        f"realtime: running {sc.name} with {controller}{filters} at {rate:g} Hz for "
        f"{n * T:g} s against {hardware.url} (Ctrl-C stops)",
        err=True,
    )
    try:
        result = loop.run()
    finally:
        hardware.close()
        setup.restore()
    summary = {**result.summary(), "design_rate": plan.design_rate, "rate_plan": plan.record(),
               "period": T, "max_late_source": budget["source"], "hold_budget": budget,
               "platform_check": check}  # fmt: skip
    if result.overrun_message and check["held"] is not None:
        summary["trip_message"] += f"; {platform_figures(check)}"
    summary = json_ready(summary)  # a budget of inf: null
    if json_output:
        typer.echo(json.dumps(summary, allow_nan=False))
    else:
        console.print(_summary_table(summary))
        if result.log_path is not None:
            console.print(f"log written to {result.log_path.resolve()}", highlight=False)
    raise typer.Exit(code=_EXIT[summary["status"]])


def _platform_check(rate: float, seconds: float, max_late: float, forced: bool) -> dict:
    """The pre-check: this machine's wake-up latency at ``rate`` [Hz] for ``seconds`` [s]
    (a bare ``clock_nanosleep`` loop, :func:`~servogantry.realtime.platform_check.measure_wakeups`,
    under the priority, affinity and memory lock already applied) against ``max_late`` [s]."""
    from servogantry.realtime import platform_check as pc

    try:
        stats = pc.measure_wakeups(rate, seconds)
    except pc.PlatformCheckError as err:
        _fail(f"--platform-check {seconds:g}: {err} (give --platform-check 0 to skip it)")
    return {"seconds": seconds, "p50": stats.latency_p50, "p99": stats.latency_p99,
            "max": stats.latency_max, "extra_hold": stats.extra_hold,
            "late_periods": stats.late_periods, "periods": stats.periods,
            "held": stats.extra_hold <= max_late,
            "forced": forced and stats.extra_hold > max_late}  # fmt: skip


def _refuse(check: dict, budget: dict, json_output: bool) -> None:
    """Exit 5: the platform's longest extra hold exceeds the budget (nothing touched)."""
    from servogantry.realtime.platform_check import REMEDIES

    us = 1e6
    message = (
        f"refused: this platform does not hold the rate: in {check['seconds']:g} s its wake-up "
        f"latency was p50 {check['p50'] * us:.0f} µs, p99 {check['p99'] * us:.0f} µs, max "
        f"{check['max'] * us:.0f} µs, and its longest hold beyond one period, "
        f"{check['extra_hold'] * us:.0f} µs, exceeds the budget --max-late = "
        f"{budget['max_late'] * us:.0f} µs ({budget['source']}). What helps: "
        f"{'; '.join(REMEDIES)}. Give --force-platform to run anyway"
    )
    if json_output:
        typer.echo(json.dumps({"status": "refused", "message": message, "platform_check": check,
                               "max_late": budget["max_late"],
                               "max_late_source": budget["source"]}, allow_nan=False))  # fmt: skip
    else:
        typer.echo(f"realtime: {message}", err=True)
    raise typer.Exit(code=_EXIT["refused"])


def recover_log(
    log: Annotated[Path, typer.Argument(help="the --log file of servogantry realtime")],
    max_memory: Annotated[float | None, typer.Option(help=MAX_MEMORY_HELP)] = None,
) -> None:
    """Finish the log of a killed realtime run (Parquet: from its journal); print its rows."""
    from servogantry.realtime.loop import read_log
    from servogantry.realtime.loop import recover_log as recover

    try:
        with limits(max_memory):  # a log's rows are checked against it before reading
            rows = recover(log) if log.suffix.lower() == ".parquet" else None
            frame = read_log(log, columns=("seq",))  # the count and the last seq only
        rows = len(frame) if rows is None else rows
    except ParameterError as err:
        _fail(str(err))
    last = int(frame["seq"].iloc[-1]) if rows else -1
    typer.echo(f"{log}: {rows} rows, seq 0..{last}")
