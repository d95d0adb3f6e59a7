"""MkDocs hooks of the servogantry docs (``hooks:`` in ``mkdocs.yml``).

- Every Python code block of a hand-written page must be executed: a
  ```` ```python ```` fence without ``exec="on"`` is a build warning (an
  error with ``--strict``), so no example can escape CI.
- Executed blocks run in a temporary working folder (files they write, such
  as ``asmc.parquet``, never land in the repository), with matplotlib's
  non-interactive backend and ``docs/_scripts`` importable (``docs_helpers``).
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

log = logging.getLogger("mkdocs.hooks.servogantry")

HERE = Path(__file__).resolve().parent
_FENCE = re.compile(r"^(?P<indent>\s*)(?P<ticks>`{3,}|~{3,})\s*(?P<lang>[\w-]+)(?P<attrs>[^\n]*)$")
_WORKDIR: Path | None = None
_STARTED: dict[str, float] = {}


def on_config(config, **kwargs):
    global _WORKDIR
    os.environ.setdefault("MPLBACKEND", "Agg")
    os.environ.setdefault("COLUMNS", "100")  # rich tables of the CLI output
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    _WORKDIR = Path(tempfile.mkdtemp(prefix="servogantry-docs-"))
    return config


def python_fences(markdown: str) -> list[tuple[int, str, str]]:
    """(line number, language, attributes) of every Python fence opening a block."""
    found = []
    inside: str | None = None
    for number, line in enumerate(markdown.splitlines(), start=1):
        m = _FENCE.match(line)
        if inside is not None:
            if line.strip().startswith(inside) and line.strip().strip(inside[0]) == "":
                inside = None
            continue
        if m:
            inside = m.group("ticks")
            if m.group("lang") in ("python", "py"):
                found.append((number, m.group("lang"), m.group("attrs")))
        elif line.strip().startswith(("```", "~~~")):
            inside = line.strip()[:3]
    return found


def _executed(attrs: str) -> bool:
    return re.search(r'\bexec="(on|true|yes|1)"', attrs) is not None


def on_page_markdown(markdown, page, config, files, **kwargs):
    _STARTED[page.file.src_uri] = time.perf_counter()
    docs_dir = Path(config["docs_dir"]).resolve()
    source = Path(page.file.abs_src_path or "").resolve()
    if not source.is_relative_to(docs_dir):
        return markdown  # generated page (mkdocs-gen-files)
    for number, _, attrs in python_fences(markdown):
        if not _executed(attrs):
            log.warning(
                f"{page.file.src_uri}:{number}: Python code block is not executed; "
                'add exec="on" (every Python block of the docs runs at build time)'
            )
    workdir = f' workdir="{_WORKDIR.as_posix()}"'

    def add_workdir(m: re.Match) -> str:
        line = m.group(0)
        if m.group("lang") in ("python", "py") and _executed(line) and "workdir=" not in line:
            return line + workdir
        return line

    return unescape_table_pipes(re.sub(_FENCE.pattern, add_workdir, markdown, flags=re.M))


def unescape_table_pipes(markdown: str) -> str:
    """Every table row of ``markdown`` through :func:`_unescape_pipes_in_code`."""
    return re.sub(r"^\|.*\|\s*$", _unescape_pipes_in_code, markdown, flags=re.M)


def _unescape_pipes_in_code(m: re.Match) -> str:
    """In a table row, ``\\|`` inside a code span becomes ``|``.

    GitHub's Markdown needs the escape even inside code spans of a table;
    Python-Markdown splits cells outside code spans only and would show the
    backslash. The pages stay written for GitHub; the site gets them right.
    """
    parts = re.split(r"(`[^`]*`)", m.group(0))
    return "".join(p.replace("\\|", "|") if p.startswith("`") else p for p in parts)


def on_page_content(html, page, **kwargs):
    started = _STARTED.pop(page.file.src_uri, None)
    if started is not None and time.perf_counter() - started > 2.0:
        log.info(f"{page.file.src_uri}: rendered in {time.perf_counter() - started:.1f} s")
    return html


def on_post_build(config, **kwargs):
    if _WORKDIR is not None:
        shutil.rmtree(_WORKDIR, ignore_errors=True)
