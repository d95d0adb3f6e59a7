"""Pages generated at build time (mkdocs-gen-files): API, scenario file, examples.

Run by ``mkdocs build`` / ``mkdocs serve`` (plugin ``gen-files`` in
``mkdocs.yml``); nothing it writes is stored in the repository.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))

import examples_page
import reference
from hooks import unescape_table_pipes

BENCHMARKS_NOTE = """

## About this page

This page is the repository's `benchmarks/README.md`, included as it is when
the site is built. The benchmarks are scripts under `benchmarks/`, run on
demand (`python benchmarks/NAME.py`). They are not part of CI: the figures
above were measured on the machine they name. The accuracy and the sign of
every equation are checked in CI by the test suite. For the error of the
controllers against the design bandwidth, computed while the site is built,
see [Theory, section 10.5](theory.md#section-10-5).
"""


def _write_text(path: str, text: str) -> None:
    with mkdocs_gen_files.open(path, "w") as f:
        f.write(text)


def _write_bytes(path: str, data: bytes) -> None:
    with mkdocs_gen_files.open(path, "wb") as f:
        f.write(data)


log = logging.getLogger("mkdocs.plugins.servogantry.gen_pages")
started = time.perf_counter()
for page, text in reference.api_pages().items():
    _write_text(page, text)
_write_text("reference/scenario-file.md", reference.scenario_file_reference())
readme = (reference.ROOT / "benchmarks" / "README.md").read_text()
_write_text("benchmarks.md", unescape_table_pipes(readme).rstrip() + "\n" + BENCHMARKS_NOTE)
log.info(f"API, scenario-file, benchmarks pages made in {time.perf_counter() - started:.1f} s")
started = time.perf_counter()
_write_text("examples.md", examples_page.examples_markdown(_write_bytes))
log.info(f"examples run in {time.perf_counter() - started:.1f} s")
