"""Regenerate docs/figures/report.png: the report of a short sine run in headless Chromium.

    python tools/report_screenshot.py [--out docs/figures/report.png] [--chromium PATH]

Runs a 2 s sine comparison (pid, smc, asmc), writes its outputs into a temporary
folder, opens its ``report.html`` in headless Chromium through Playwright with the
same flags and window as the report tests (``tests/report/``, which import them
from here) and saves the first screen as PNG. The tests never write into the
source tree; run this on purpose when the report's look changes.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

#: Debian's Chromium; Playwright drives it instead of a browser of its own download.
CHROMIUM = Path("/usr/bin/chromium")
#: Headless, offline and quiet: no sandbox (containers), no GPU, no background traffic.
ARGS = [
    "--no-sandbox",
    "--headless",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
VIEWPORT = {"width": 1100, "height": 900}
#: The command recorded in the run: what the report's "Reproduce" section shows.
COMMAND = ["servogantry", "run", "sine-short.yaml"]


def launch(playwright, profile: Path, chromium: Path = CHROMIUM):
    """A headless Chromium context (``profile``: a fresh folder for its profile)."""
    return playwright.chromium.launch_persistent_context(
        str(profile), executable_path=str(chromium), args=ARGS, headless=True, viewport=VIEWPORT
    )


def short_run(out: Path) -> Path:
    """Write the outputs of the 2 s sine comparison into ``out``; the report's path."""
    from servogantry.comparison import run_comparison, write_comparison
    from servogantry.simulation.scenario import load_scenario

    scenario = load_scenario("sine").model_copy(update={"duration": 2.0, "name": "sine-short"})
    comparison = run_comparison(scenario, ["pid", "smc", "asmc"])
    write_comparison(comparison, out, command=COMMAND)
    return out / "report.html"


def screenshot(context, report: Path, out: Path) -> Path:
    """The first screen of ``report`` as PNG at ``out``."""
    page = context.new_page()
    page.goto(report.resolve().as_uri(), wait_until="load")
    page.screenshot(path=str(out), full_page=False)
    page.close()
    return out


def main() -> None:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "docs" / "figures" / "report.png"
    parser.add_argument("--out", type=Path, default=default)
    parser.add_argument("--chromium", type=Path, default=CHROMIUM)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        report = short_run(Path(tmp) / "sine")
        context = launch(p, Path(tmp) / "profile", args.chromium)
        try:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            print(f"written {screenshot(context, report, args.out)}")
        finally:
            context.close()


if __name__ == "__main__":
    main()
