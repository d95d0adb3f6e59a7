"""The virtual stage in C (``servogantry virtual-hw --backend c``): generate, build, run.

The plant is the C of :func:`servogantry.codegen.plant_c.plant_c` (the one
the plant FMU is built from), with the parameters of a :class:`VirtualStage`
baked in as exact literals; the server is the template of
:mod:`~servogantry.realtime.virtual_hw.c_stage`: protocol version 2 as
:class:`~servogantry.realtime.virtual_hw.VirtualHardwareServer` speaks it
(sessions, REFUSE busy and version, zero-order hold, ENABLE, the drive's
command watchdog, ``u_applied``), the stage advanced to absolute deadlines
at its sample rate (``clock_nanosleep``, TIMER_ABSTIME).

Differences from the Python server: no fault injection and no encoder noise
(refused: :func:`check_supported`); position packets carry the nominal
sample instant ``k / rate`` of the session's clock as ``t_sample`` (the
plant is integrated exactly to it), not the instant the server woke; a
command is placed in the stage's time at its kernel receive time stamp.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import socket
import subprocess
import tempfile
import threading
from pathlib import Path

from servogantry.codegen.build import STRICT_FLAGS, run_compiler
from servogantry.codegen.plant_c import AXIS_FIELDS, c_double, plant_c
from servogantry.models.base import ParameterError
from servogantry.realtime.faults import FaultSchedule
from servogantry.realtime.virtual_hw.c_stage import TEMPLATE
from servogantry.realtime.virtual_hw.stage import DEFAULT_COMMAND_TIMEOUT, VirtualStage

#: Compiler flags of the stage (besides ``STRICT_FLAGS``): float64 operation for operation.
C_FLAGS = ("-O2", "-ffp-contract=off")
#: Name of the generated source and of the program.
SOURCE_NAME = "virtual_stage.c"
PROGRAM_NAME = "virtual_stage"


def check_supported(stage: VirtualStage, faults: FaultSchedule | None = None) -> None:
    """Raise :class:`ParameterError` for what the C stage does not do.

    Parameters
    ----------
    stage : VirtualStage
        The stage to translate.
    faults : FaultSchedule, optional
        Must be empty: fault injection is Python-only.
    """
    if faults is not None and faults.faults:
        raise ParameterError(
            f"--backend c injects no faults (given: {faults.describe()}): fault injection "
            "(--fault, --faults) is Python-only; use --backend python"
        )
    if stage.noise_rms > 0.0:
        raise ParameterError(
            f"scenario {stage.scenario.name!r}: sensor.noise_rms = {stage.noise_rms:g} m: the "
            "C stage has no encoder noise (the Python stage draws it from numpy's generator, "
            "which the C does not reproduce); set noise_rms: 0 or use --backend python"
        )


def _literals(values) -> str:
    return ", ".join(c_double(v) for v in values)


def stage_source(stage: VirtualStage, command_timeout: float = DEFAULT_COMMAND_TIMEOUT) -> str:
    """The C99 program of ``stage`` (server and replay modes, see ``c_stage``).

    Parameters
    ----------
    stage : VirtualStage
        Its scenario's axis, friction, disturbance, encoder resolution, its
        step, sub-steps and initial state are compiled in.
    command_timeout : float
        Default of the program's ``--command-timeout`` [s].

    Returns
    -------
    str
    """
    check_supported(stage)
    axis = stage.scenario.axis
    name = "".join(c if c.isalnum() or c in "-_. " else "?" for c in stage.scenario.name)
    fields = {
        "PLANT": plant_c("model"),
        "SCENARIO": name,
        "DP": _literals(stage.dp),
        "AXIS": _literals(getattr(axis, n) for n in AXIS_FIELDS),
        "FRICTION": _literals(stage.fp),
        "SUBSTEPS": c_double(stage.scenario.integrator.as_rk4().substeps),  # the stage: RK4
        "MAX_RATE_STEP": c_double(stage.max_rate_step),
        "STEP": c_double(stage.step),
        "FORCE_PER_VOLT": c_double(stage.ap[3]),
        "U_MAX": c_double(stage.ap[4]),
        "RESOLUTION": c_double(stage.resolution),
        "INITIAL": _literals(stage.initial_state),
        "COMMAND_TIMEOUT": c_double(command_timeout),
    }
    text = TEMPLATE
    for key, value in fields.items():
        text = text.replace(f"@@{key}@@", value)
    return text


def default_build_dir() -> Path:
    """The cache folder of built stages: ``$XDG_CACHE_HOME/servogantry/virtual-hw-c``
    (default ``~/.cache/...``), else one under the temporary folder."""
    base = os.environ.get("XDG_CACHE_HOME") or (Path.home() / ".cache")
    folder = Path(base) / "servogantry" / "virtual-hw-c"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"servogantry-virtual-hw-c-{os.getuid()}"
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def build_stage(
    stage: VirtualStage,
    out: Path | None = None,
    cc: str = "gcc",
    command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
) -> Path:
    """Generate and compile the C stage; the path of the program.

    With ``out`` the source and program are written there (rebuilt when the
    source changed); without, into a cache folder named by the source's hash
    (:func:`default_build_dir`), built once.

    Parameters
    ----------
    stage : VirtualStage
        The stage.
    out : Path, optional
        Folder of ``virtual_stage.c`` and ``virtual_stage``.
    cc : str
        C compiler (gcc or compatible).
    command_timeout : float
        Default of the program's ``--command-timeout`` [s].

    Returns
    -------
    Path

    Raises
    ------
    CompilerError
        No compiler, or it rejected the code.
    """
    source = stage_source(stage, command_timeout)
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    folder = Path(out) if out is not None else default_build_dir() / digest
    folder.mkdir(parents=True, exist_ok=True)
    c_path, exe = folder / SOURCE_NAME, folder / PROGRAM_NAME
    stamp = folder / f"{PROGRAM_NAME}.sha256"
    if exe.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return exe
    c_path.write_text(source)
    tmp = folder / f".{PROGRAM_NAME}.{os.getpid()}"
    run_compiler([*STRICT_FLAGS, *C_FLAGS, "-o", str(tmp), str(c_path), "-lm"], cc=cc)
    os.replace(tmp, exe)
    stamp.write_text(digest)
    return exe


def bind_socket(host: str, port: int) -> socket.socket:
    """A UDP socket bound to ``(host, port)`` (IPv4, as the Python server).

    Parameters
    ----------
    host : str
        Address to bind.
    port : int
        UDP port; 0 picks a free one.

    Raises
    ------
    ParameterError
        The address cannot be bound.
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, int(port)))
    except OSError as err:
        sock.close()
        raise ParameterError(f"virtual-hw: cannot bind udp://{host}:{port} ({err})") from None
    return sock


def run_stage(
    program: Path,
    sock: socket.socket,
    rate: float,
    command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
    session_timeout: float = 1.0,
    duration: float | None = None,
    exit_on_bye: bool = False,
) -> int:
    """Run the C stage on the bound ``sock`` until it exits; its exit code.

    The program prints the ``virtual-hw listening on ...`` line when ready
    and its counters (``virtual-hw stopped: {...}``) at the end. SIGINT and
    SIGTERM received here are forwarded to it (it stops cleanly, exit 0);
    the socket is closed here once the program holds it; the program stops
    by itself if this process dies (``--parent``).

    Parameters
    ----------
    program : Path
        From :func:`build_stage`.
    sock : socket.socket
        Bound UDP socket (:func:`bind_socket`).
    rate : float
        Sample and position packet rate [Hz].
    command_timeout : float
        Drive-side watchdog [s]; 0 disables it.
    session_timeout : float
        A silent client loses its session after this long [s].
    duration : float, optional
        Exit after this many seconds [s].
    exit_on_bye : bool
        Exit on the client's BYE.
    """
    fd = sock.fileno()
    args = [str(program), "--fd", str(fd), "--parent", str(os.getpid()),
            "--rate", repr(float(rate)),
            "--command-timeout", repr(float(command_timeout)),
            "--session-timeout", repr(float(session_timeout))]  # fmt: skip
    if duration is not None:
        args += ["--duration", repr(float(duration))]
    if exit_on_bye:
        args.append("--exit-on-bye")
    proc = subprocess.Popen(args, pass_fds=(fd,))
    sock.close()

    def forward(sig, _frame) -> None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(sig)

    main = threading.current_thread() is threading.main_thread()
    signals = (signal.SIGINT, signal.SIGTERM) if main else ()
    previous = {s: signal.signal(s, forward) for s in signals}
    try:
        rc = proc.wait()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 128 - rc if rc < 0 else rc
