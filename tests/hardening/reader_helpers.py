"""Adversarial user files and the readers they go to (shared by the reader suites).

A "reader" takes a path and either returns or raises the project's clear error
(``ParameterError``; ``DataError`` and ``ValueError`` for data files). Anything
else (``TypeError``, ``RecursionError``, ``UnicodeDecodeError``, ...) is the
traceback the hardening forbids.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from servogantry.identification.data import DataError, load_data
from servogantry.identification.fitting.parameter_files import read_parameter_file
from servogantry.models.base import ParameterError
from servogantry.models.files import read_yaml_mapping
from servogantry.realtime.faults import load_faults
from servogantry.realtime.simulate import load_supervised_scenario
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, apply_parameter_file, load_scenario
from servogantry.simulation.trajectories.from_csv import fit_csv
from servogantry.sweeps.spec import load_sweep

#: Errors a reader may raise: the clear, message-carrying ones.
CLEAR_ERRORS = (ParameterError, DataError)

YAML_READERS = {
    "scenario": load_scenario,
    "params": lambda p: apply_parameter_file(BUILTIN_SCENARIOS["sine"], p),
    "parameter-file": read_parameter_file,
    "sweep": load_sweep,
    "faults": load_faults,
    "supervised-scenario": load_supervised_scenario,
    "mapping": lambda p: read_yaml_mapping(p, "file"),
}
DATA_READERS = {
    "identification-data": load_data,
    "csv-reference": lambda p: fit_csv(str(p), ("x",), 0.0),
}


def alias_bomb(levels: int = 9, width: int = 9, key: str = "description") -> str:
    """A "billion laughs" YAML document: ``width ** levels`` values from a few hundred bytes,
    used as the value of ``key``."""
    lines = ["a0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    lines.append(f"{key}: *a{levels - 1}")
    return "\n".join(lines) + "\n"


def call_reader(reader, path: Path) -> str:
    """``"ok"`` or ``"error: <message>"``; any other exception propagates (the test fails)."""
    try:
        reader(path)
    except CLEAR_ERRORS as err:
        message = str(err)
        assert message.strip(), "an error without a message"
        return f"error: {message}"
    except ValueError as err:  # the CSV reference reader's documented error type
        if reader is not DATA_READERS["csv-reference"]:
            raise
        return f"error: {err}"
    return "ok"


#: Generous limits of one command-line case.
CLI_TIMEOUT = 120.0
CLI_MAX_RSS = 1.5 * 2**30


def run_cli(args: list[str], cwd: Path, timeout: float = CLI_TIMEOUT) -> tuple[int, str, float]:
    """Run ``servogantry ARGS`` in a subprocess; (exit code, output, peak resident bytes).

    The peak resident memory is polled from ``/proc/PID/status`` (``VmHWM``), and
    the process is killed beyond ``CLI_MAX_RSS`` or ``timeout`` (the test then fails).
    """
    code = "import sys; from servogantry.cli.main import app; sys.argv[0] = 'servogantry'; app()"
    env = {**os.environ, "COLUMNS": "400", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args], cwd=cwd, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip
    peak, start = 0, time.monotonic()
    status = Path(f"/proc/{proc.pid}/status")
    while proc.poll() is None:
        try:
            for line in status.read_text().splitlines():
                if line.startswith("VmHWM:"):
                    peak = max(peak, int(line.split()[1]) * 1024)
        except OSError:
            pass
        if peak > CLI_MAX_RSS or time.monotonic() - start > timeout:
            proc.kill()
            proc.wait()
            out = proc.stdout.read().decode("utf-8", "replace")
            raise AssertionError(
                f"servogantry {args}: killed after {time.monotonic() - start:.0f} s at "
                f"{peak / 2**20:.0f} MiB resident\n{out[-2000:]}"
            )
        time.sleep(0.05)
    out = proc.stdout.read().decode("utf-8", "replace")
    return proc.returncode, out, peak
