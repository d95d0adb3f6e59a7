"""Console output shared by the commands: one console, errors and warnings.

Messages are printed literally (rich markup escaped): error texts name
ranges such as ``[0.1, 3]`` and units such as ``[um]``, which rich would
otherwise read as style tags and drop.
"""

from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape

console = Console()


def fail(message: str) -> None:
    """Print ``error: message`` and exit with code 2 (bad input)."""
    console.print(f"[red]error:[/red] {escape(message)}", highlight=False)
    raise typer.Exit(code=2)


def warn(message: str) -> None:
    """Print ``warning: message``."""
    console.print(f"[yellow]warning:[/yellow] {escape(message)}", highlight=False)
