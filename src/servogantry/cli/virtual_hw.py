"""``servogantry virtual-hw``: the stage of a scenario behind the UDP protocol, in wall-clock time.

Registered on the ``servogantry`` app by :mod:`servogantry.cli.main`. The
Python backend (faults, encoder noise) or the stage generated in C
(``--backend c``); both refuse a scenario with non-rigid ``dynamics`` (exit 2)
and, unless ``--allow-remote``, an address beyond loopback (the protocol has
no authentication).
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer

from servogantry.cli.output import check_output_path
from servogantry.cli.output import fail as _fail
from servogantry.cli.realtime import finite_positive as _finite_positive
from servogantry.errors import ParameterError

#: Default sample rate [Hz] of the Python stage on its own clock (a Python thread's pace).
PYTHON_STAGE_RATE = 2000.0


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
                  duration, exit_on_bye, lockstep=False, step=1e-4) -> int:  # fmt: skip
    """``virtual-hw --backend c``: build the C stage, run it on a socket bound here.

    ``stage`` is a :class:`VirtualStage`, or a gantry scenario: both axes in one program
    (:func:`~servogantry.realtime.virtual_hw.c_backend.c_gantry_values`, RK4 step ``step``).
    """
    from servogantry.codegen.build import CompilerError
    from servogantry.codegen.stage import build_stage
    from servogantry.realtime.virtual_hw import VirtualStage, c_backend

    if isinstance(stage, VirtualStage):
        c_backend.check_supported(stage, schedule)  # ParameterError: the caller fails with it
        values = c_backend.c_stage_values(stage, command_timeout)
    else:
        c_backend.check_supported_faults(schedule)
        values = c_backend.c_gantry_values(stage, step, command_timeout)
    if out is not None:
        check_output_path(out, "folder", "--out")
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
    rate: Annotated[
        float | None,
        typer.Option(
            help="encoder sample and position packet rate [Hz]; default: the scenario's design "
            "rate 1 / Ts with --backend c or --lockstep (the rate its controllers and the "
            f"runner run at), {PYTHON_STAGE_RATE:g} Hz for the Python backend on its own clock"
        ),
    ] = None,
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
    lockstep: Annotated[
        bool,
        typer.Option(
            "--lockstep",
            help="one sample per command: integrate a period per command and answer with the "
            "position latched at the next sample (no clock)",
        ),
    ] = False,
    axis: Annotated[
        str | None,
        typer.Option(help="a gantry scenario's axis: x or y (--backend c: default both axes)"),
    ] = None,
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
    if rate is not None:
        _finite_positive("--rate", rate)
    if rate is not None and rate > MAX_RATE:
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
        if rate is None:
            rate = 1.0 / float(sc.Ts) if backend == "c" or lockstep else PYTHON_STAGE_RATE
        gantry = backend == "c" and sc.is_gantry and axis is None  # both axes, one program
        stage = sc if gantry else VirtualStage(sc, step=step, axis=axis)
        if backend == "c":
            _check_timeout(command_timeout)
            raise typer.Exit(_virtual_hw_c(stage, schedule, host, port, rate, out,
                                           command_timeout, session_timeout, duration,
                                           exit_on_bye, lockstep, step))  # fmt: skip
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
