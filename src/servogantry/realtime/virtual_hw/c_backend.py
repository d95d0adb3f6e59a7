"""The virtual stage in C (``servogantry virtual-hw --backend c``): the realtime side.

What the C stage supports (:func:`check_supported`), the plain values a
:class:`VirtualStage` is generated from (:func:`c_stage_values`), its socket
(:func:`bind_socket`) and process (:func:`run_stage`). The C itself is
generated and built by :func:`servogantry.codegen.stage.build_stage` (the
plant C of :mod:`servogantry.codegen.plant_c`, the one the plant FMU is
built from): protocol version 2 as
:class:`~servogantry.realtime.virtual_hw.VirtualHardwareServer` speaks it
(sessions, REFUSE busy and version, zero-order hold, ENABLE, the drive's
command watchdog, ``u_applied``), the stage advanced to absolute deadlines
at its sample rate (``clock_nanosleep``, TIMER_ABSTIME). The CLI composes
the two layers (:mod:`servogantry.cli.virtual_hw`).

Differences from the Python server: no fault injection and no encoder noise
(refused: :func:`check_supported`); position packets carry the nominal
sample instant ``k / rate`` of the session's clock as ``t_sample`` (the
plant is integrated exactly to it), not the instant the server woke; a
command is placed in the stage's time at its kernel receive time stamp.

In lockstep (``run_stage(..., lockstep=True)``, ``--lockstep``) the stage has
no sample clock: one sample per command (``protocol.FLAG_LOCKSTEP``).

A gantry scenario's stage (:func:`c_gantry_values`) simulates both axes in one
program, as :func:`servogantry.simulation.gantry.simulate_gantry` does: each
axis' plant, friction, disturbance and encoder, the coupling ``c_xy``, ``c_yx``
(both axes then integrated together by RK4), protocol version 3.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import threading
from pathlib import Path

from servogantry.models.base import ParameterError
from servogantry.realtime.faults import FaultSchedule
from servogantry.realtime.virtual_hw.stage import DEFAULT_COMMAND_TIMEOUT, VirtualStage


def check_supported(stage: VirtualStage, faults: FaultSchedule | None = None) -> None:
    """Raise :class:`ParameterError` for what the C stage does not do.

    Parameters
    ----------
    stage : VirtualStage
        The stage to translate.
    faults : FaultSchedule, optional
        Must be empty: fault injection is Python-only.
    """
    check_supported_faults(faults)
    if stage.noise_rms > 0.0:
        raise ParameterError(
            f"scenario {stage.scenario.name!r}: sensor.noise_rms = {stage.noise_rms:g} m: the "
            "C stage has no encoder noise (the Python stage draws it from numpy's generator, "
            "which the C does not reproduce); set noise_rms: 0 or use --backend python"
        )


#: The values of one axis (of :func:`c_stage_values`) that a gantry's y axis has its own of.
_AXIS_KEYS = ("axis", "friction", "disturbance", "force_per_volt", "u_max", "resolution",
              "initial_state")  # fmt: skip


def check_supported_faults(faults: FaultSchedule | None) -> None:
    """Raise :class:`ParameterError` for faults: the C stage injects none.

    Parameters
    ----------
    faults : FaultSchedule, optional
        Must be empty: fault injection is Python-only.
    """
    if faults is not None and faults.faults:
        raise ParameterError(
            f"--backend c injects no faults (given: {faults.describe()}): fault injection "
            "(--fault, --faults) is Python-only; use --backend python"
        )


def c_stage_values(stage: VirtualStage, command_timeout: float = DEFAULT_COMMAND_TIMEOUT) -> dict:
    """The plain values the C stage is generated from (checked: :func:`check_supported`).

    Parameters
    ----------
    stage : VirtualStage
        Its scenario's axis, friction, disturbance, encoder resolution, its
        step, sub-steps and initial state are compiled in.
    command_timeout : float
        Default of the program's ``--command-timeout`` [s].

    Returns
    -------
    dict
        The keyword arguments of :func:`servogantry.codegen.stage.build_stage`
        (and ``stage_source``): numbers, tuples, a name and the axis by field.
    """
    check_supported(stage)
    return {
        "scenario": stage.scenario.name,
        "axis": dict(stage.axis.model_dump()),
        "friction": tuple(float(v) for v in stage.fp),
        "disturbance": tuple(float(v) for v in stage.dp),
        "substeps": stage.scenario.integrator.as_rk4().substeps,  # the stage: RK4
        "max_rate_step": stage.max_rate_step,
        "step": stage.step,
        "force_per_volt": float(stage.ap[3]),
        "u_max": float(stage.ap[4]),
        "resolution": stage.resolution,
        "initial_state": tuple(stage.initial_state),
        "command_timeout": float(command_timeout),
    }


def c_gantry_values(scenario, step: float = 1e-4,
                    command_timeout: float = DEFAULT_COMMAND_TIMEOUT) -> dict:  # fmt: skip
    """The plain values of a gantry scenario's two-axis C stage (both axes checked).

    Parameters
    ----------
    scenario : Scenario
        A gantry scenario (two axes; its ``coupling`` compiled in).
    step : float
        Longest RK4 step [s]; > 0.
    command_timeout : float
        Default of the program's ``--command-timeout`` [s].

    Returns
    -------
    dict
        The keyword arguments of :func:`servogantry.codegen.stage.build_stage`, with
        ``second`` (the y axis) and ``coupling``.
    """
    from servogantry.simulation.gantry import Coupling

    if not scenario.is_gantry:
        raise ParameterError(f"scenario {scenario.name!r} has one axis: not a gantry")
    coupling = scenario.coupling
    plain = scenario.replace(coupling=Coupling()) if coupling.active else scenario
    x, y = (c_stage_values(VirtualStage(plain, step=step, axis=a), command_timeout)
            for a in ("x", "y"))  # fmt: skip
    return {**x, "second": {k: y[k] for k in _AXIS_KEYS},
            "coupling": (float(coupling.xy), float(coupling.yx))}  # fmt: skip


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
    lockstep: bool = False,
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
        From :func:`servogantry.codegen.stage.build_stage`.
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
    lockstep : bool
        No sample clock: one sample per command (``protocol.FLAG_LOCKSTEP``),
        the position latched at the next sample instant ``(k + 1) / rate``.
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
    if lockstep:
        args.append("--lockstep")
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
