"""Lockstep hardware-in-the-loop: the generated runner against the virtual stage.

The runner (``servogantry codegen --runner``, run with ``--lockstep``) and the
virtual stage (``servogantry virtual-hw --lockstep``) advance together, one
sample per command (``protocol.FLAG_LOCKSTEP``), whatever the wall clock: the
stage answers command k with the position latched at ``(k + 1) T``. At the
scenario's design period ``T = Ts`` and with the stage's RK4 step equal to
``Ts``, that is the sampled-data loop of :func:`servogantry.simulate` (RK4
scenarios): :func:`simulate_reference` gives what the run must reproduce.

A gantry scenario built without an axis (``axis=None``) is one runner and one
C stage for both axes (protocol version 3): they reproduce
:func:`servogantry.simulate_gantry` (:func:`simulate_gantry_reference`).

Used by the tests and ``benchmarks/lockstep.py``; see docs/runner.md, Lockstep.
"""

from __future__ import annotations

import json
import socket
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.cli.codegen import build_runner
from servogantry.codegen import stage as c_stage
from servogantry.codegen.runner import RunnerCode, read_runner_log
from servogantry.realtime.simulate import load_supervised_scenario
from servogantry.realtime.virtual_hw import VirtualHardwareServer, VirtualStage, c_backend
from servogantry.simulation.scenario import Scenario

#: The address of a lockstep run (loopback only).
LOOPBACK = "127.0.0.1"


@dataclass
class LockstepBuild:
    """A built runner folder and C stage program for one controller, scenario and axis
    (``axis`` ``"xy"``: both axes of a gantry)."""

    code: RunnerCode
    folder: Path
    stage_program: Path
    scenario: Scenario
    controller: str
    axis: str
    duration: float

    @property
    def runner(self) -> Path:
        """The runner program."""
        return self.folder / self.code.program

    @property
    def rate(self) -> float:
        """The design rate ``1 / Ts`` [Hz], of the runner and the stage."""
        return 1.0 / self.scenario.Ts

    def stage(self) -> VirtualStage:
        """The Python virtual stage of the same axis (its RK4 step ``Ts``; one axis only)."""
        return VirtualStage(self.scenario, step=self.scenario.Ts, axis=self._axis())

    def _axis(self) -> str | None:
        return self.axis if self.scenario.is_gantry else None


@dataclass
class LockstepRun:
    """What a lockstep run gave: the runner's JSON line and log, the stage's counters."""

    summary: dict
    log: pd.DataFrame
    stage: dict
    wall: float  # [s] of the runner process, start to exit

    @property
    def samples_per_second(self) -> float:
        """Samples per wall-clock second of the loop (the runner's ``rate_achieved``)."""
        return float(self.summary["rate_achieved"])


def build_lockstep(controller: str, scenario: str | Path, out: Path, duration: float,
                   axis: str | None = None) -> LockstepBuild:  # fmt: skip
    """Generate and build the runner (at the design rate) and the C stage into ``out``.

    Parameters
    ----------
    controller : str
        Controller name.
    scenario : str or Path
        Built-in name or YAML file (its ``supervisor:`` section for the runner).
    out : Path
        Folder: the runner's files, the stage's in ``out / "stage"``.
    duration : float
        Reference length [s].
    axis : {"x", "y"}, optional
        One axis of a gantry scenario; None (default): both axes of a gantry (one
        runner, one stage), the one axis of the others.
    """
    sc, _ = load_supervised_scenario(scenario)
    code = build_runner(controller, scenario, rate=1.0 / sc.Ts, duration=duration, axis=axis)
    code.write(out)
    make = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
    if make.returncode != 0:
        raise RuntimeError(f"make -C {out}: {make.stdout}{make.stderr}")
    if sc.is_gantry and axis is None:
        values = c_backend.c_gantry_values(sc, step=sc.Ts)
    else:
        stage = VirtualStage(sc, step=sc.Ts, axis=axis if sc.is_gantry else None)
        values = c_backend.c_stage_values(stage)
    program = c_stage.build_stage(**values, out=out / "stage")
    return LockstepBuild(code, out, program, sc, controller, code.record["axis"],
                         float(duration))  # fmt: skip


def _run_runner(build: LockstepBuild, port: int, log: Path, options: tuple[str, ...]):
    start = time.perf_counter()
    proc = subprocess.run([str(build.runner), "--hw", f"udp://{LOOPBACK}:{port}", "--lockstep",
                           "--log", str(log), *options], capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    wall = time.perf_counter() - start
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode not in (0, 1) or not lines:  # 1: tripped, a reported outcome
        raise RuntimeError(f"runner exit {proc.returncode}: {proc.stdout}{proc.stderr}")
    return json.loads(lines[-1]), wall


def run_lockstep(build: LockstepBuild, log: Path, backend: str = "c",
                 options: tuple[str, ...] = ()) -> LockstepRun:  # fmt: skip
    """Run the runner with ``--lockstep`` against a lockstep stage on loopback.

    Parameters
    ----------
    build : LockstepBuild
        From :func:`build_lockstep`.
    log : Path
        The runner's ``--log``.
    backend : {"c", "python"}
        The stage: the C program, or :class:`VirtualHardwareServer` in a thread.
    options : tuple of str
        More options of the runner.
    """
    if backend == "python":
        server = VirtualHardwareServer(build.stage(), host=LOOPBACK, port=0, rate=build.rate,
                                       lockstep=True)  # fmt: skip
        thread = threading.Thread(target=server.serve, kwargs={"exit_on_bye": True}, daemon=True)
        thread.start()
        try:
            summary, wall = _run_runner(build, server.address[1], log, options)
        finally:
            thread.join(60.0)
            server.stop()
            server.close()
        stats = server.stats()
    else:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((LOOPBACK, 0))
        port = sock.getsockname()[1]
        stage = subprocess.Popen([str(build.stage_program), "--fd", str(sock.fileno()),
                                  "--rate", repr(build.rate), "--lockstep", "--exit-on-bye",
                                  "--session-timeout", "60", "--duration", "600"],
                                 pass_fds=(sock.fileno(),), stdout=subprocess.PIPE,
                                 text=True)  # fmt: skip
        sock.close()
        try:
            summary, wall = _run_runner(build, port, log, options)
            out = stage.communicate(timeout=60)[0]
        finally:
            if stage.poll() is None:
                stage.kill()
                stage.wait()
        stats = json.loads(out.split("virtual-hw stopped: ", 1)[1])
    return LockstepRun(summary, read_runner_log(log), stats, wall)


def simulate_gantry_reference(build: LockstepBuild):
    """:func:`servogantry.simulate_gantry` of a gantry build (``axis`` ``"xy"``): the
    :class:`~servogantry.simulation.gantry.GantryResult` the run must reproduce."""
    from servogantry.simulation import simulate_gantry

    sc = build.scenario
    pair = (sc.controller(build.controller), sc.controller(build.controller))
    return simulate_gantry(pair, **{**sc.gantry_kwargs(), "duration": build.duration})


def simulate_reference(build: LockstepBuild) -> pd.DataFrame:
    """:func:`servogantry.simulate` (a gantry's :func:`simulate_gantry`) of the build's
    scenario, controller and duration: its ``measured_position`` and ``command``."""
    from servogantry.simulation import simulate, simulate_gantry

    sc = build.scenario
    ctrl = sc.controller(build.controller)
    if sc.is_gantry:
        kwargs = {**sc.gantry_kwargs(), "duration": build.duration}
        both = simulate_gantry((ctrl, sc.controller(build.controller)), **kwargs)
        result = both.y if build.axis == "y" else both.x
    else:
        result = simulate(ctrl, **{**sc.simulate_kwargs(), "duration": build.duration})
    return pd.DataFrame({"measured_position": np.asarray(result["measured_position"]),
                         "command": np.asarray(result["command"])})  # fmt: skip
