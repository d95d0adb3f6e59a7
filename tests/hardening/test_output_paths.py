"""Every output path is checked before the work starts; a write error is a clear exit 2.

``cli.output.check_output_path`` refuses a path under /dev, an existing file
where a folder is wanted (and a folder where a file is), and a folder nothing
can be written in (checked by creating and removing a temporary file), before
any simulation, fit or sweep runs: exit 2, the option and the path named, no
traceback. An ``OSError`` while writing is an exit 2 naming the option too.
"""

from __future__ import annotations

import errno
import os

import pytest
from text import flat

from servogantry.cli.main import app
from servogantry.cli.output import output_problem

ROOT = os.geteuid() == 0


def test_output_problem_of_each_kind(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert output_problem(tmp_path / "new" / "deeper", "dir") is None
    assert output_problem(tmp_path / "new.yaml", "file") is None
    assert output_problem(tmp_path, "dir") is None
    assert "is not a folder" in output_problem(a_file, "dir")
    assert "is a folder" in output_problem(tmp_path, "file")
    assert "is a file" in output_problem(a_file / "sub" / "out.yaml", "file")
    assert "under /dev" in output_problem("/dev/null", "file")
    assert "under /dev" in output_problem("/dev/null/x.csv", "file")
    assert "under /dev" in output_problem("/dev/shm/run", "dir")
    assert not list(tmp_path.glob(".servogantry-check-*"))  # the probe file is removed


@pytest.mark.skipif(ROOT, reason="root writes into read-only folders")
def test_output_problem_of_a_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        assert "cannot be written" in output_problem(folder / "out.yaml", "file")
        assert "cannot be written" in output_problem(folder / "run", "dir")
    finally:
        folder.chmod(0o700)


def _files(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    folder = tmp_path / "folder.parquet"
    folder.mkdir()
    return a_file, folder


def _refused(runner, args, option, path):
    result = runner.invoke(app, args)
    text = flat(result.output)
    assert result.exit_code == 2, (args, text)
    assert result.exception is None or isinstance(result.exception, SystemExit), text
    assert "Traceback" not in text
    assert f"{option} '{path}'" in text, text
    # refused before the work: no simulation, fit or sweep started
    assert "simulating" not in text and "residual" not in text and "runs in" not in text
    return text


def test_commands_check_their_output_before_the_work(runner, tmp_path):
    a_file, folder = _files(tmp_path)
    sweep = tmp_path / "s.yaml"
    sweep.write_text("scenario: sine\ncontrollers: [pd]\nduration: 0.01\n")
    data = tmp_path / "d.csv"
    data.write_text("time,command,position\n0,0,0\n")
    results = tmp_path / "r.parquet"
    results.write_text("")
    cases = [
        (["run", "sine", "--controllers", "pd", "--out", str(a_file)], "--out", a_file),
        (["run", "sine", "--out", "/dev/null/run"], "--out", "/dev/null/run"),
        (["codegen", "pid", "--out", str(a_file)], "--out", a_file),
        (["identify", "plant", str(data), "--out", str(folder)], "--out", folder),
        (["identify", "plant", str(data), "--out", "/dev/null/p.yaml"], "--out",
         "/dev/null/p.yaml"),
        (["experiment", "plant", "--out", str(a_file / "x.csv")], "--out", a_file / "x.csv"),
        (["sweep", str(sweep), "--out", str(folder)], "--out", folder),
        (["sweep-report", str(results), "--out", str(a_file)], "--out", a_file),
        (["tune", "sine", "--controller", "pid", "--out", str(folder)], "--out", folder),
        (["report", str(tmp_path), "--out", str(folder)], "--out", folder),
        (["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--log", "/dev/null/log.csv"],
         "--log", "/dev/null/log.csv"),
        (["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--log", str(a_file / "l.csv")],
         "--log", a_file / "l.csv"),
    ]  # fmt: skip
    for args, option, path in cases:
        _refused(runner, args, option, path)


def test_a_write_error_during_the_work_is_exit_2(runner, tmp_path, monkeypatch):
    from servogantry.codegen.generate import GeneratedCode

    def full(self, out_dir):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(out_dir))

    monkeypatch.setattr(GeneratedCode, "write", full)
    out = tmp_path / "c"
    result = runner.invoke(app, ["codegen", "pid", "--out", str(out)])
    text = flat(result.output)
    assert result.exit_code == 2, text
    assert f"--out '{out}'" in text and "No space left on device" in text


def test_a_folder_without_write_permission_is_refused(tmp_path, monkeypatch):
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    assert "cannot be written" in output_problem(tmp_path / "out.yaml", "file")
    assert "Permission denied" in output_problem(tmp_path / "run", "dir")
