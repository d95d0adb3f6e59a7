"""The first ``servogantry run`` after install (an empty numba cache): it says once that it
compiles, compiles the plant step in a second process beside this one's controllers, and
writes every output. Run in a fresh process with its own empty cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest
from numba_events import COMPILED_LISTENER

FIRST_RUN = COMPILED_LISTENER + textwrap.dedent(
    """
    import json, sys
    from servogantry.cli.main import app

    try:
        app(["run", "--out", sys.argv[1], "--controllers", "pid,asmc"])
    except SystemExit as stop:
        code = stop.code
    print("RESULT", json.dumps({"code": code, "compiled": compiled}))
    """
)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="the second process needs two cores")
@pytest.mark.slow
def test_the_first_run_compiles_in_two_processes_and_says_so_once(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-c", FIRST_RUN, str(out)], env=env,
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    line = [x for x in done.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, done.stdout + done.stderr
    result = json.loads(line[0].removeprefix("RESULT "))
    assert result["code"] in (0, None), done.stdout
    # the plant step was compiled by the forked process and loaded here from the cache
    assert "dp5_lugre_sines" not in result["compiled"]
    assert "_run_closed_dp5_lugre" in result["compiled"]
    assert done.stdout.count("compiling kernels, first run only") == 1, done.stdout
    assert "CompilationNotice" not in done.stdout + done.stderr  # the CLI's own line instead
    assert {p.name for p in out.iterdir()} >= {"metrics.json", "report.html", "tracking.png"}
