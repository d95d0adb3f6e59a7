"""``servogantry realtime`` and ``servogantry recover-log``: run a controller against hardware.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`
(``servogantry virtual-hw``, the stage on the other side: :mod:`servogantry.cli.virtual_hw`).

``realtime`` exits with 0 when the run finished, 1 when the safety
supervisor tripped, 130 when interrupted (Ctrl-C) and 2 on a usage error
or unreachable hardware. The log (``--log``) keeps every sample in every case.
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

_EXIT = {"finished": 0, "tripped": 1, "interrupted": 130}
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
    limit = summary["max_consecutive_misses"]
    rows = [
        ("samples / releases", f"{summary['samples']} / {summary['ticks']}"),
        ("rate requested / achieved [Hz]",
         f"{summary['rate']:g} / {_num(summary['rate_achieved'], spec='.2f')}"),
        ("jitter p50 / p99 / max [us]", _triple(summary, "jitter")),
        ("compute p50 / p99 / max [us]", _triple(summary, "compute")),
        ("deadline misses", str(summary["deadline_misses"])),
        ("skipped releases", str(summary["skipped_ticks"])),
        ("longest miss streak / trip at",
         f"{summary['longest_miss_streak']} / {limit if limit else 'never'}"),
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
    max_consecutive_misses: Annotated[
        int,
        typer.Option(
            help="trip OVERRUN after this many consecutive missed releases (count; 0: never; "
            "0-1000000)"
        ),
    ] = 10,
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
    from servogantry.controllers import controller_class
    from servogantry.realtime.hardware import HardwareError, UdpHardware, connect_udp, parse_hw_url
    from servogantry.realtime.lockstep_hw import LockstepUdpHardware
    from servogantry.realtime.loop import (
        MAX_RATE,
        CommandChain,
        FileSink,
        RealtimeLoop,
        check_loop_work,
    )
    from servogantry.realtime.loop.logfile import check_log_path
    from servogantry.realtime.loop.runner import MAX_CONSECUTIVE_MISSES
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
    if not 0 <= max_consecutive_misses <= MAX_CONSECUTIVE_MISSES:
        _fail(f"--max-consecutive-misses = {max_consecutive_misses}: must be an integer in "
              f"0-{MAX_CONSECUTIVE_MISSES} (0: never trip on missed deadlines)")  # fmt: skip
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
        compiled = compile_for(sc, controller, T)
        supervisor = Supervisor(config, T, sc.axis)
        chain = CommandChain(sc.command_filters, T, compiled, supervisor.u_max)  # checked here
        import numpy as np

        reference = sc.trajectory.sample(np.arange(n) * T)
        metadata = {
            "scenario": sc.name, "controller": controller, "rate": rate, "duration": n * T,
            "design_rate": plan.design_rate, "rate_plan": plan.record(),
            "hw": hw, "supervisor": config.model_dump(mode="json"),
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
                                max_consecutive_misses=max_consecutive_misses,
                                command_filters=sc.command_filters)  # fmt: skip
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
    summary = {**result.summary(), "design_rate": plan.design_rate, "rate_plan": plan.record()}
    if json_output:
        typer.echo(json.dumps(summary, allow_nan=False))
    else:
        console.print(_summary_table(summary))
        if result.log_path is not None:
            console.print(f"log written to {result.log_path.resolve()}", highlight=False)
    raise typer.Exit(code=_EXIT[summary["status"]])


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
