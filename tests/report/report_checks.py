"""What the report tests check in the browser, and how they start it: with the flags of
tools/report_screenshot.py (imported from there, so the tests and the docs' screenshot
always see the page the same way).

In a module of its own (not conftest.py) so that test files can import it by a name no
other test folder uses.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The sweep of the sweep-result fixture (conftest.py) and its run that did not finish.
SWEEP = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1, "seed": 4,
    "samples": 4, "grid": {"friction.Fs": [1.2, 1.5, 1.8]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}},
}  # fmt: skip
FAILED_RUN = 5


def _tool():
    spec = importlib.util.spec_from_file_location(
        "report_screenshot", ROOT / "tools" / "report_screenshot.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TOOL = _tool()

_FIGURES = """() => [...document.querySelectorAll('figure[data-figure] img')]
    .map(i => ({name: i.closest('figure').dataset.figure, complete: i.complete,
                natural: i.naturalWidth, w: i.getBoundingClientRect().width,
                h: i.getBoundingClientRect().height}))"""
_TABLES = """() => Object.fromEntries([...document.querySelectorAll('table[data-table]')]
    .map(t => [t.dataset.table, {
        headers: [...t.querySelectorAll('thead th')].map(c => c.textContent),
        rows: [...t.querySelectorAll('tbody tr')]
            .map(r => [...r.cells].map(c => c.dataset.value ?? c.textContent))}]))"""


def check_report(context, path: Path, screenshot: Path | None = None) -> dict:
    """Open ``path`` in the browser ``context``: the problems found (console errors, any
    request but the file itself, figures that did not render), the figures, and every
    table (headers, and rows: a number cell's SI ``data-value``, else its text)."""
    page = context.new_page()
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(path.resolve().as_uri(), wait_until="load")
    figures = page.evaluate(_FIGURES)
    tables = page.evaluate(_TABLES)
    if screenshot is not None:
        page.screenshot(path=str(screenshot), full_page=False)
    page.close()
    problems = [f"console: {e}" for e in errors]
    problems += [f"request: {u}" for u in requests if u != path.resolve().as_uri()]
    problems += [
        f"figure {f['name']} not rendered"
        for f in figures
        if not (f["complete"] and f["natural"] > 0 and f["w"] > 0 and f["h"] > 0)
    ]
    return {"problems": problems, "figures": figures, "tables": tables}
