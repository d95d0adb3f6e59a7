"""The outputs the report tests read (a run folder, a sweep result, an identification
output; made once per session) and the headless browser."""

from __future__ import annotations

import numpy as np
import pytest
from report_checks import FAILED_RUN, SWEEP, TOOL

from servogantry.cli.main import app
from servogantry.simulation.batch import METRIC_NAMES
from servogantry.sweeps.spec import parse_sweep
from servogantry.sweeps.store import ResultStore


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory):
    """What ``servogantry run`` writes, for a 2 s sine run (the docs' screenshot's run)."""
    out = tmp_path_factory.mktemp("run") / "sine"
    TOOL.short_run(out)
    return out


@pytest.fixture(scope="session")
def sweep_results(tmp_path_factory):
    """A ``servogantry sweep`` results file: RMS error growing with friction.Fs, one run
    stopped at the position limit."""
    spec = parse_sweep(SWEEP)
    rng = np.random.default_rng(0)
    rows = []
    for run in spec.iter_runs():
        rms = (1e-6 if run["controller"] == "pid" else 2e-7) * run["params"]["friction.Fs"]
        rms *= 1 + 0.05 * rng.standard_normal()
        failed = run["run_id"] == FAILED_RUN
        rows.append({
            "run_id": run["run_id"], "scenario": run["scenario"],
            "controller": run["controller"], "sample": run["sample"], **run["params"],
            **{m: rms for m in METRIC_NAMES}, "max_error": 5 * rms,
            "status": "POSITION_LIMIT" if failed else "OK",
            "reason": "position limit reached at t = 0.01 s" if failed else "",
            "samples": 100 if failed else 1000, "rhs_evaluations": 4000,
        })  # fmt: skip
    out = tmp_path_factory.mktemp("sweep") / "results.parquet"
    store = ResultStore(out, spec)
    store.write(rows)
    store.finish()
    return out


@pytest.fixture(scope="session")
def identified(runner, tmp_path_factory):
    """What ``servogantry identify`` writes: params.yaml and a figure per fit (plant,
    then dynamic on the plant's stage)."""
    d = tmp_path_factory.mktemp("identify")
    for kind in ("plant", "dynamic"):
        done = runner.invoke(app, ["experiment", kind, "--out", str(d / f"{kind}.csv")])
        assert done.exit_code == 0, done.output
        args = ["identify", kind, str(d / f"{kind}.csv"), "--out", str(d / "params.yaml")]
        done = runner.invoke(app, args + (["--params", str(d / "params.yaml")] if kind != "plant"
                                          else []))  # fmt: skip
        assert done.exit_code == 0, done.output
    return d / "params.yaml"


@pytest.fixture(scope="session")
def frontier_folder(runner, tmp_path_factory):
    """What ``servogantry frontier`` writes, for a 0.5 s sine: two controllers, two
    bandwidths (report.html among it)."""
    d = tmp_path_factory.mktemp("frontier")
    (d / "short.yaml").write_text("name: short\nduration: 0.5\nsteady_after: 0.2\n")
    out = d / "out"
    done = runner.invoke(app, ["frontier", str(d / "short.yaml"), "--controllers", "pid,asmc",
                               "--bandwidths", "30,60", "--out", str(out)])  # fmt: skip
    assert done.exit_code == 0, done.output
    return out


@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    """Headless Chromium (Debian's) through Playwright; the tests skip without either."""
    sync_api = pytest.importorskip("playwright.sync_api")
    if not TOOL.CHROMIUM.exists():
        pytest.skip(f"needs {TOOL.CHROMIUM}")
    with sync_api.sync_playwright() as p:
        context = TOOL.launch(p, tmp_path_factory.mktemp("chromium-profile"))
        yield context
        context.close()
