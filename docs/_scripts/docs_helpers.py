"""Helpers for the executed code blocks of the docs (hidden blocks import them).

- :func:`figure_html`: a matplotlib figure made by a block, shown inline, so
  every figure of the user guide comes from the build's own run;
- :func:`cli`: a ``servogantry`` command run in the build process (typer's
  test runner), its output shown as a console block; a non-zero exit code
  fails the build.
"""

from __future__ import annotations

import base64
import inspect
import io
import os
import re
import shlex

_ROLE = re.compile(r":(?:class|func|mod|meth|data|attr|obj|exc|const):`~?([^`]+)`")


def summary(obj) -> str:
    """The first paragraph of an object's docstring, as one line of Markdown."""
    text = (inspect.getdoc(obj) or "").split("\n\n")[0]
    text = _ROLE.sub(lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", text).replace("``", "`")
    return " ".join(text.split()).replace("|", "\\|")


def figure_html(fig, alt: str, dpi: int = 90) -> str:
    """The figure as an ``<img>`` tag with an inline PNG; closes the figure."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    data = base64.b64encode(buffer.getvalue()).decode()
    return f'<img alt="{alt}" src="data:image/png;base64,{data}">'


def cli(command: str, expect: int = 0) -> str:
    """Run ``servogantry <command>``; a Markdown console block of what it printed."""
    from typer.testing import CliRunner

    from servogantry.cli.main import app

    result = CliRunner().invoke(app, shlex.split(command))
    if result.exit_code != expect:
        raise RuntimeError(
            f"servogantry {command}: exit code {result.exit_code}, expected {expect}\n"
            f"{result.output}"
        ) from result.exception
    # paths of the build's temporary working folder, shown relative to it
    output = result.output.replace(os.getcwd() + os.sep, "").rstrip()
    return f"```console\n$ servogantry {command}\n{output}\n```\n"
