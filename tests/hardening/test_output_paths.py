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


def _refused(runner, args, option, path, why=""):
    """The command exits 2 naming ``option`` (with ``path``, or any path and ``why``),
    before any work and without a traceback."""
    result = runner.invoke(app, args)
    text = flat(result.output)
    assert result.exit_code == 2, (args, text)
    assert result.exception is None or isinstance(result.exception, SystemExit), text
    assert "Traceback" not in text
    named = f"{option} '{path}'" if path is not None else f"error: {option} '"
    assert named in text and why in text, text
    # refused before the work: no simulation, fit or sweep started
    assert "simulating" not in text and "residual" not in text and "runs in" not in text
    return text


def _inputs(tmp_path):
    """The input files the commands read: a sweep file, a data file, a parameter file and
    a (blank) results file."""
    files = {"s.yaml": "scenario: sine\ncontrollers: [pd]\nduration: 0.01\n",
             "d.csv": "time,command,position\n0,0,0\n", "p.yaml": "axis: {M: 1.0}\n",
             "r.parquet": ""}  # fmt: skip
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return tuple(tmp_path / name for name in files)


def test_commands_check_their_output_before_the_work(runner, tmp_path):
    a_file, folder = _files(tmp_path)
    sweep, data, _, results = _inputs(tmp_path)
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


# names the file system cannot hold, or the writers cannot encode: refused by the check

#: A file or folder name of 300 bytes: more than the 255 a file system allows.
LONG = "a" * 300
#: A name with byte 0xff, which is not UTF-8 (as a shell passes it: surrogate-escaped).
NOT_UTF8 = "bad\udcff"


def test_output_problem_refuses_names_too_long_for_the_file_system(tmp_path):
    assert "300 bytes long" in output_problem(tmp_path / LONG, "dir")
    assert "304 bytes long" in output_problem(tmp_path / f"{LONG}.csv", "file")
    assert "at most 255 bytes" in output_problem(tmp_path / LONG / "x.csv", "file")
    assert "256 bytes long" in output_problem(tmp_path / ("é" * 128), "dir")  # 2 bytes each
    deep = tmp_path.joinpath(*["b" * 200] * 25)  # every name fits, the path does not
    assert "the path is" in output_problem(deep / "x.csv", "file")
    # the longest name allowed, and a UTF-8 name that is not ASCII, are fine
    assert output_problem(tmp_path / ("c" * 251 + ".csv"), "file") is None
    assert output_problem(tmp_path / "µm-run", "dir") is None
    assert list(tmp_path.iterdir()) == []


def test_output_problem_refuses_names_that_are_not_utf8_text(tmp_path):
    why = output_problem(tmp_path / f"{NOT_UTF8}.csv", "file")
    assert "not valid UTF-8" in why and "ff" in why
    assert "not valid UTF-8" in output_problem(tmp_path / NOT_UTF8 / "run", "dir")
    assert "NUL character" in output_problem(tmp_path / "a\0b.csv", "file")
    assert list(tmp_path.iterdir()) == []


def test_output_problem_kinds(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert "is not a folder" in output_problem(a_file, "folder")  # "folder" is "dir"
    assert output_problem(tmp_path / "new", "folder") is None
    with pytest.raises(ValueError, match="kind = 'directory'"):
        output_problem(tmp_path / "new", "directory")


def _commands_with_an_output(tmp_path, name):
    """Every command that writes (its option, its arguments), with ``name`` as the output."""
    sweep, data, params, results = _inputs(tmp_path)
    out = str(tmp_path / name)
    return [
        (["run", "sine", "--controllers", "pd", "--out", out], "--out"),
        (["report", str(tmp_path), "--out", f"{out}.html"], "--out"),
        (["experiment", "plant", "--out", f"{out}.csv"], "--out"),
        (["identify", "plant", str(data), "--out", f"{out}.yaml"], "--out"),
        (["validate", str(params), str(data), "--out", out], "--out"),
        (["codegen", "pid", "--out", out], "--out"),
        (["runner-log", str(data), "--out", f"{out}.csv"], "--out"),
        (["fmu", "pid", "--out", out], "--out"),
        (["frf", "sine", "--controller", "pid", "--out", out], "--out"),
        (["tune", "sine", "--controller", "pid", "--out", f"{out}.yaml"], "--out"),
        (["frontier", "sine", "--controllers", "pd", "--out", out], "--out"),
        (["sweep", str(sweep), "--out", f"{out}.parquet"], "--out"),
        (["sweep-report", str(results), "--out", out], "--out"),
        (["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--log", f"{out}.csv"], "--log"),
        (["virtual-hw", "--port", "0", "--backend", "c", "--out", out], "--out"),
    ]


@pytest.mark.parametrize(
    ("name", "why"),
    [(LONG, "a file or folder name may have at most 255 bytes"), (NOT_UTF8, "not valid UTF-8")],
    ids=["300-byte name", "not UTF-8"],
)
def test_every_command_refuses_an_unusable_output_name(runner, tmp_path, name, why):
    for args, option in _commands_with_an_output(tmp_path, name):
        _refused(runner, args, option, None, why)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(name[:3])]


def test_a_non_utf8_out_from_the_shell_is_refused_before_the_experiment(tmp_path):
    """As a shell passes it: the bytes of the name, not UTF-8, in a real process."""
    import subprocess
    import sys

    code = "import sys; from servogantry.cli.main import app; sys.argv[0] = 'servogantry'; app()"
    out = os.fsencode(f"{NOT_UTF8}.csv")  # b"bad\xff.csv"
    done = subprocess.run(
        [os.fsencode(sys.executable), b"-c", code.encode(), b"experiment", b"plant", b"--out", out],
        cwd=tmp_path, capture_output=True, timeout=300, env={**os.environ, "COLUMNS": "400"},
    )  # fmt: skip
    text = flat(done.stdout.decode("utf-8", "replace") + done.stderr.decode("utf-8", "replace"))
    assert done.returncode == 2, text
    assert "error: --out 'bad\\udcff.csv': the name is not valid UTF-8 (byte(s) ff" in text
    assert "Traceback" not in text and "experiment:" not in text
    assert list(tmp_path.iterdir()) == []
