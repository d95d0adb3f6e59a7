"""Console output shared by the commands: one console, errors and warnings;
the check of an output path before the work starts; the work limits' options.

Messages are printed literally (rich markup escaped): error texts name
ranges such as ``[0.1, 3]`` and units such as ``[µm]``, which rich would
otherwise read as style tags and drop.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

console = Console()


#: Longest error message printed [characters].
MAX_MESSAGE = 4000


def fail(message: str) -> None:
    """Print ``error: message`` and exit with code 2 (bad input); a message that quotes
    a huge input is cut at ``MAX_MESSAGE`` characters."""
    if len(message) > MAX_MESSAGE:
        message = message[:MAX_MESSAGE] + f" ... ({len(message) - MAX_MESSAGE} characters cut)"
    console.print(f"[red]error:[/red] {escape(message)}", highlight=False)
    raise typer.Exit(code=2)


def warn(message: str) -> None:
    """Print ``warning: message``."""
    console.print(f"[yellow]warning:[/yellow] {escape(message)}", highlight=False)


#: Folders no output may go under (devices and kernel views, not files).
_SPECIAL = (Path("/dev"), Path("/proc"), Path("/sys"))


def _under(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def _writable(folder: Path) -> str | None:
    """Why nothing can be written in the existing ``folder`` (None: it can):
    a temporary file is created and removed there."""
    try:
        fd, name = tempfile.mkstemp(prefix=".servogantry-check-", dir=folder)
    except OSError as err:
        return err.strerror or type(err).__name__
    os.close(fd)
    os.unlink(name)
    return None


def output_problem(path: Path | str, kind: str = "file") -> str | None:
    """Why ``path`` cannot be written as a ``kind`` (``"file"`` or ``"dir"``),
    or None: not under /dev, /proc or /sys; not an existing folder where a file
    is wanted (nor a file where a folder is); the nearest existing folder above
    it is a folder and writable (checked by creating and removing a temporary
    file). Creates nothing that stays."""
    path = Path(path)
    absolute = Path(os.path.abspath(path))
    resolved = absolute.resolve()
    for root in _SPECIAL:
        if _under(absolute, root) or _under(resolved, root):
            return f"is under {root}: choose a path in an ordinary folder"
    if kind == "dir" and path.exists() and not path.is_dir():
        return "exists and is not a folder (a folder is wanted)"
    if kind == "file" and path.is_dir():
        return "is a folder (a file is wanted)"
    if kind == "file" and path.exists() and not os.access(path, os.W_OK):
        return "exists and is read-only"
    folder = absolute if kind == "dir" and path.is_dir() else absolute.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        return f"cannot be created: {folder} is a file, not a folder"
    why = _writable(folder)
    return None if why is None else f"cannot be written: {folder}: {why}"


def check_output_path(path: Path | str, kind: str = "file", option: str = "--out") -> Path:
    """:func:`output_problem`, before the work starts: exit 2 naming ``option`` on a
    problem; returns ``path``."""
    why = output_problem(path, kind)
    if why is not None:
        fail(f"{option} {str(path)!r}: {why}")
    return Path(path)


@contextmanager
def write_errors(option: str, path: Path | str) -> Iterator[None]:
    """Turn an error writing ``path`` (disk full, folder removed meanwhile, ...) into
    a clear exit 2 naming ``option``."""
    try:
        yield
    except OSError as err:
        where = err.filename or path
        fail(f"{option} {str(path)!r}: writing {where} failed: {err.strerror or err}")


#: ``--max-memory`` of the commands that run work: GiB.
MAX_MEMORY_HELP = "memory a run or loop may allocate [GiB] (default 2)"
#: ``--max-evaluations``: weighted slope evaluations per run.
MAX_EVALUATIONS_HELP = "slope evaluations a run may take (time limit; default 1e10)"


@contextmanager
def limits(
    max_memory: float | None = None, max_evaluations: float | None = None,
    max_runs: int | None = None,
) -> Iterator[None]:  # fmt: skip
    """The work limits of ``--max-memory`` [GiB], ``--max-evaluations`` and
    ``--max-runs`` in force (exit 2 on a bad value)."""
    from servogantry.simulation.engine import work_limits

    memory = None if max_memory is None else max_memory * 1024**3
    for option, value in (("--max-memory", max_memory), ("--max-evaluations", max_evaluations),
                          ("--max-runs", max_runs)):  # fmt: skip
        if value is not None and not (math.isfinite(value) and value > 0):
            fail(f"{option} = {value!r}: must be a finite number > 0")
    with work_limits(memory=memory, evaluations=max_evaluations, runs=max_runs):
        yield
