"""``servogantry realtime`` and ``servogantry virtual-hw``: run a controller against hardware.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`.

``realtime`` exits with 0 when the run finished, 1 when the safety
supervisor tripped, 130 when interrupted (Ctrl-C) and 2 on a usage error
or unreachable hardware. The log (``--log``) keeps every sample in every case.
A scenario's ``command_filters`` run in the loop, discretised for ``--rate``,
as the simulator runs them; its ``dynamics`` describe the machine, which the
loop drives as it is. ``virtual-hw`` simulates the rigid stage: it refuses a
scenario with non-rigid ``dynamics`` (exit 2).
"""

from __future__ import annotations

import json
import math
import signal
import sys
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


def _finite_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        _fail(f"{name} = {value!r}: must be a finite number > 0")


def realtime(
    scenario: Annotated[
        str, typer.Argument(help="built-in name or FILE.yaml (may hold a supervisor: section)")
    ],
    hw: Annotated[str, typer.Option("--hw", help="hardware address udp://HOST:PORT")],
    controller: Annotated[str, typer.Option(help="controller (pid, pd, smc, asmc, ...)")] = "pid",
    rate: Annotated[float, typer.Option(help="loop rate [Hz]")] = 1000.0,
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
    lockstep: Annotated[bool, typer.Option("--lockstep", help="lockstep with the stage")] = False,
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
    _finite_positive("--rate", rate)
    if rate > MAX_RATE:
        _fail(f"--rate = {rate:g} Hz: beyond the limit of {MAX_RATE:g} Hz (a period of "
              f"{1e6 / MAX_RATE:g} us): the loop cannot be scheduled that fast")  # fmt: skip
    if duration is not None:
        _finite_positive("--duration", duration)
    if not (math.isfinite(spin) and spin >= 0):
        _fail(f"--spin = {spin!r}: must be a finite number >= 0 s")
    _finite_positive("--connect-timeout", connect_timeout)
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
        T = 1.0 / rate
        run_time = duration if duration is not None else sc.duration
        n = int(round(min(run_time * rate, 1e15)))
        if n < 1:
            raise ParameterError(f"--duration {run_time!r} s is shorter than one period 1/rate")
        with limits(max_memory):
            check_loop_work(rate, n, in_memory=False)  # before the reference is sampled
        compiled = compile_for(sc, controller, T)
        supervisor = Supervisor(config, T, sc.axis)
        chain = CommandChain(sc.command_filters, T, compiled, supervisor.u_max)  # checked here
        import numpy as np

        reference = sc.trajectory.sample(np.arange(n) * T)
        metadata = {
            "scenario": sc.name, "controller": controller, "rate": rate, "duration": n * T,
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
    summary = result.summary()
    if json_output:
        typer.echo(json.dumps(summary, allow_nan=False))
    else:
        console.print(_summary_table(summary))
        if result.log_path is not None:
            console.print(f"log written to {result.log_path.resolve()}", highlight=False)
    raise typer.Exit(code=_EXIT[summary["status"]])


def _is_loopback(host: str) -> bool:
    import ipaddress

    if host.lower().rstrip(".") == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _check_host(host: str, allow_remote: bool) -> None:
    """Refuse to expose the unauthenticated actuator protocol beyond loopback unless asked."""
    if _is_loopback(host):
        return
    shown = "'' (every interface)" if not host else repr(host[:100])
    if not allow_remote:
        _fail(f"--host = {shown}: not a loopback address (127.0.0.1, ::1, localhost); the UDP "
              "protocol has no authentication, so anyone who reaches the port can drive the "
              "stage: give --allow-remote to bind it anyway")  # fmt: skip
    typer.echo(f"warning: --host = {shown}: binding beyond loopback; anyone who reaches this "
               "port can drive the stage (no authentication)", err=True)  # fmt: skip


#: The ``virtual-hw --backend`` choices.
_BACKENDS = ("python", "c")


def _virtual_hw_c(stage, schedule, host, port, rate, out, command_timeout, session_timeout,
                  duration, exit_on_bye, lockstep=False) -> int:  # fmt: skip
    """``virtual-hw --backend c``: build the C stage, run it on a socket bound here."""
    from servogantry.codegen.build import CompilerError
    from servogantry.codegen.stage import build_stage
    from servogantry.realtime.virtual_hw import c_backend

    c_backend.check_supported(stage, schedule)  # ParameterError: the caller fails with it
    if out is not None:
        check_output_path(out, "folder", "--out")
    values = c_backend.c_stage_values(stage, command_timeout)
    try:
        program = build_stage(**values, out=out)
    except (CompilerError, OSError) as err:
        _fail(f"--backend c: cannot build the C stage: {err}")
    sock = c_backend.bind_socket(host, port)
    return c_backend.run_stage(program, sock, rate, command_timeout=command_timeout,
                               session_timeout=session_timeout, duration=duration,
                               exit_on_bye=exit_on_bye, lockstep=lockstep)  # fmt: skip


def virtual_hw(
    port: Annotated[
        int, typer.Option(min=0, max=65535, help="UDP port (0: a free one, printed at start)")
    ],
    host: Annotated[
        str,
        typer.Option(
            help="address to bind: loopback (127.0.0.1, ::1, localhost) unless --allow-remote"
        ),
    ] = "127.0.0.1",
    allow_remote: Annotated[
        bool,
        typer.Option(
            "--allow-remote",
            help="allow a non-loopback --host (the protocol has no authentication: anyone "
            "on that network can drive the stage)",
        ),
    ] = False,
    scenario: Annotated[
        str, typer.Option(help="built-in name or FILE.yaml: the simulated stage")
    ] = "sine",
    rate: Annotated[float, typer.Option(help="encoder sample and position packet rate [Hz]")] = (
        2000.0
    ),
    faults: Annotated[
        Path | None, typer.Option(help="fault file (YAML: faults: [...], seed:)")
    ] = None,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            "--fault",
            help="KIND[:VALUE]@START[-END], repeatable; KIND loss, delay, stale, jump, nan, "
            "amplifier; times in s since the first enable",
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="seed of loss and delay draws")] = None,
    duration: Annotated[float | None, typer.Option(help="exit after this many seconds")] = None,
    exit_on_bye: Annotated[
        bool, typer.Option("--exit-on-bye", help="exit when the client disconnects")
    ] = False,
    step: Annotated[float, typer.Option(help="longest plant integration step (s)")] = 1e-4,
    command_timeout: Annotated[
        float, typer.Option(help="amplifier off after this long without a command (s; 0: never)")
    ] = 0.05,
    session_timeout: Annotated[
        float,
        typer.Option(
            help="a client silent this long loses its session; another may then connect (s; > 0)"
        ),
    ] = 1.0,
    backend: Annotated[
        str,
        typer.Option(
            help="python (faults, encoder noise) or c (the stage generated in C and built with "
            "gcc: answers within a period at 10 kHz; no faults, no noise)"
        ),
    ] = "python",
    out: Annotated[
        Path | None,
        typer.Option(
            help="--backend c: write virtual_stage.c and the program to DIR (default: a cache "
            "folder)"
        ),
    ] = None,
    lockstep: Annotated[bool, typer.Option("--lockstep", help="one sample per command")] = False,
    axis: Annotated[str | None, typer.Option(help="a gantry scenario's axis: x or y")] = None,
) -> None:
    """Simulate the stage in wall-clock time behind the UDP protocol (faults: Python backend)."""
    from servogantry.realtime.faults import FaultSchedule, load_faults, parse_fault
    from servogantry.realtime.loop import MAX_RATE
    from servogantry.realtime.simulate import load_supervised_scenario
    from servogantry.realtime.virtual_hw import VirtualHardwareServer, VirtualStage
    from servogantry.realtime.virtual_hw.stage import _check_timeout

    _check_host(host, allow_remote)
    if backend not in _BACKENDS:
        _fail(f"--backend = {backend!r}: must be one of {', '.join(_BACKENDS)}")
    if out is not None and backend != "c":
        _fail("--out is the build folder of --backend c")
    _finite_positive("--rate", rate)
    if rate > MAX_RATE:
        _fail(f"--rate = {rate:g} Hz: the virtual stage serves at most {MAX_RATE:g} Hz")
    _finite_positive("--step", step)
    _finite_positive("--session-timeout", session_timeout)
    if duration is not None:
        _finite_positive("--duration", duration)
    try:
        schedule = load_faults(faults) if faults is not None else FaultSchedule()
        extra = tuple(parse_fault(text) for text in fault or ())
        schedule = FaultSchedule(
            faults=schedule.faults + extra, seed=seed if seed is not None else schedule.seed
        )
        sc, _ = load_supervised_scenario(scenario)
        stage = VirtualStage(sc, step=step, axis=axis)
        if backend == "c":
            _check_timeout(command_timeout)
            raise typer.Exit(_virtual_hw_c(stage, schedule, host, port, rate, out,
                                           command_timeout, session_timeout, duration,
                                           exit_on_bye, lockstep))  # fmt: skip
        server = VirtualHardwareServer(stage, host=host, port=port, rate=rate, faults=schedule,
                                       command_timeout=command_timeout,
                                       session_timeout=session_timeout,
                                       lockstep=lockstep)  # fmt: skip
    except ParameterError as err:
        _fail(str(err))
    bound_host, bound_port = server.address
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: server.stop())
    typer.echo(
        f"virtual-hw listening on udp://{bound_host}:{bound_port} (scenario {sc.name}, "
        f"{rate:g} Hz{', lockstep' if lockstep else ''}, faults: {schedule.describe()})"
    )
    sys.stdout.flush()
    try:
        stats = server.serve(duration=duration, exit_on_bye=exit_on_bye)
    finally:
        server.close()
    typer.echo(f"virtual-hw stopped: {json.dumps(stats)}")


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
