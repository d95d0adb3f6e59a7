"""The installed ``servogantry`` script: exit statuses and complete output through its
quick exit (``servogantry.cli.main.main`` skips the interpreter's teardown)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = shutil.which("servogantry") or str(Path(sys.executable).with_name("servogantry"))


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([SCRIPT, *args], capture_output=True, text=True, timeout=600)


def test_a_listing_is_printed_whole_and_exits_0():
    done = _run("scenarios")
    assert done.returncode == 0, done.stderr
    assert "sine" in done.stdout and "circle" in done.stdout
    assert done.stdout.rstrip().endswith("┘")  # the table's last line made it out


def test_bad_input_exits_2_with_its_message():
    done = _run("run", "--controllers", "nope")
    assert done.returncode == 2
    assert "--controllers: 'nope' is not one of" in done.stdout + done.stderr


def test_a_run_writes_every_output_before_it_exits(tmp_path):
    out = str(tmp_path / "r")
    done = _run("run", "--out", out, "--controllers", "pid", "--traces", "decimated")
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.replace("\n", "").rstrip().endswith(str((tmp_path / "r").resolve()))
    names = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"metrics.json", "report.html", "tracking.png", "traces"} <= names
    assert (tmp_path / "r" / "traces" / "pid.parquet").stat().st_size > 0


@pytest.mark.parametrize("argv", [["--version"], ["--help"]])
def test_the_version_and_the_help_exit_0(argv):
    done = _run(*argv)
    assert done.returncode == 0 and done.stdout.strip(), done.stderr
