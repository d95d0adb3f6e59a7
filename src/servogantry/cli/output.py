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


#: Longest file or folder name [bytes] and whole path [bytes] (Linux, macOS: 255, 4096).
NAME_MAX = 255
PATH_MAX = 4096
#: The kinds of :func:`output_problem` (``"folder"`` is ``"dir"``).
_KINDS = {"file": "file", "dir": "dir", "folder": "dir"}


def _name_problem(path: Path, absolute: Path) -> str | None:
    """Why the text of ``path`` cannot name a file (None: it can): not UTF-8, a NUL
    character, a name longer than :data:`NAME_MAX` bytes or a path longer than
    :data:`PATH_MAX`. Looks at the text only (no file system call)."""
    for text, what in ((str(path), "the name"), (str(absolute), "the current folder")):
        try:
            text.encode("utf-8")
        except UnicodeEncodeError as err:
            raw = os.fsencode(text[err.start : err.end])
            return (
                f"{what} is not valid UTF-8 (byte(s) {raw.hex(' ')} at character "
                f"{err.start}): choose a file name in UTF-8"
            )
    if "\0" in str(path):
        return "contains a NUL character: choose a file name without it"
    for part in absolute.parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            return (
                f"a name in it is {size} bytes long ({part[:24]!r}...); a file or folder "
                f"name may have at most {NAME_MAX} bytes"
            )
    size = len(os.fsencode(str(absolute)))
    if size >= PATH_MAX:
        return f"the path is {size} bytes long; at most {PATH_MAX - 1} bytes"
    return None


def output_problem(path: Path | str, kind: str = "file") -> str | None:
    """Why ``path`` cannot be written as a ``kind`` (``"file"`` or ``"dir"``, also
    ``"folder"``), or None: its name is UTF-8 text without NUL, each file or folder
    name at most :data:`NAME_MAX` bytes and the path under :data:`PATH_MAX`; not
    under /dev, /proc or /sys; not an existing folder where a file is wanted (nor
    a file where a folder is); the nearest existing folder above it is a folder
    and writable (checked by creating and removing a temporary file). Creates
    nothing that stays."""
    if kind not in _KINDS:
        raise ValueError(f"output_problem: kind = {kind!r}: one of {', '.join(_KINDS)}")
    kind = _KINDS[kind]
    path = Path(path)
    try:
        absolute = Path(os.path.abspath(path))
    except OSError as err:  # the current folder was removed
        return f"cannot be checked: the current folder: {err.strerror or err}"
    why = _name_problem(path, absolute)
    if why is not None:
        return why
    try:
        return _place_problem(path, absolute, kind)
    except (OSError, ValueError) as err:  # e.g. a symbolic link loop on the way
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        return f"cannot be checked: {reason}"


def _place_problem(path: Path, absolute: Path, kind: str) -> str | None:
    """The file system part of :func:`output_problem`."""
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
