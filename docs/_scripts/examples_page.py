"""Run every example script at build time and make the Examples page from the runs.

Each ``examples/NN_*.py`` runs in the build process (so the numba kernels are
compiled once for the whole build) with a temporary output folder as its
argument, exactly as ``tests/test_examples.py`` runs it in a subprocess. The
page shows the script's source as it is in the repository, what it printed and
the figures it wrote. An example that raises fails the build.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import runpy
import sys
import tempfile
import time
from pathlib import Path

from reference import ROOT, example_scripts

log = logging.getLogger("mkdocs.plugins.servogantry.examples")

#: Text files an example writes that are small enough to show in full [bytes].
SHOW_TEXT_UP_TO = 4000
TEXT_SUFFIXES = (".yaml", ".yml", ".json", ".txt")


def run_example(script: Path) -> tuple[str, dict[str, bytes], float]:
    """Run one example in this process; (stdout, files written, seconds)."""
    import matplotlib.pyplot as plt

    argv, cwd = sys.argv, os.getcwd()
    buffer = io.StringIO()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="servogantry-example-") as tmp:
        out = Path(tmp) / "out"
        out.mkdir()
        sys.argv = [str(script), str(out)]
        os.chdir(tmp)
        try:
            with contextlib.redirect_stdout(buffer):
                runpy.run_path(str(script), run_name="__main__")
        finally:
            sys.argv = argv
            os.chdir(cwd)
            plt.close("all")
        files = {
            p.relative_to(out).as_posix(): p.read_bytes()
            for p in sorted(out.rglob("*"))
            if p.is_file()
        }
    return buffer.getvalue(), files, time.perf_counter() - start


def _docstring(script: Path) -> tuple[str, str]:
    """(title, the rest of the module docstring) of an example."""
    import ast

    doc = ast.get_docstring(ast.parse(script.read_text())) or script.stem
    title, _, rest = doc.partition("\n")
    return title.strip().rstrip("."), rest.strip()


def examples_markdown(write_file) -> str:
    """Run every example; ``write_file(docs_path, bytes)`` stores its figures."""
    lines = [
        "# Examples",
        "",
        "The numbered scripts of the repository's `examples/` folder. Each one runs",
        "twice in CI: in `tests/test_examples.py` (as a subprocess, as a user runs",
        "it) and while this site is built. The output and figures below come from",
        "the build's run, so they always match the code. Run one yourself with",
        "`python examples/NAME.py [OUT_DIR]`.",
        "",
    ]
    for script in example_scripts():
        title, rest = _docstring(script)
        stdout, files, seconds = run_example(script)
        log.info(f"{script.name}: {seconds:.1f} s")
        rel = script.relative_to(ROOT).as_posix()
        lines += [f"## {title}", "", f"`{rel}`", ""]
        if rest:
            lines += [rest, ""]
        lines += [
            f'??? example "Source: {rel}"',
            "",
            "    ```py",
            *("    " + line if line else "" for line in script.read_text().splitlines()),
            "    ```",
            "",
            "Output of this build's run:",
            "",
            "```text",
            stdout.rstrip() or "(nothing printed)",
            "```",
            "",
        ]
        shown, listed = [], []
        for name, data in files.items():
            if name.endswith(".png"):
                target = f"examples/{script.stem}/{name}"
                write_file(target, data)
                shown.append((name, target))
            elif name.endswith(TEXT_SUFFIXES) and len(data) <= SHOW_TEXT_UP_TO:
                lang = "json" if name.endswith(".json") else "yaml"
                lines += [f"`{name}`:", "", f"```{lang}", data.decode().rstrip(), "```", ""]
            else:
                listed.append(f"`{name}` ({len(data) / 1024:.0f} KiB)")
        for name, target in shown:
            lines += [f"![{script.stem}: {name}]({target})", "", f"*{name}*", ""]
        if listed:
            lines += ["Also written: " + ", ".join(listed) + ".", ""]
    return "\n".join(lines)
