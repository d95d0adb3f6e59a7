"""Bad input to the deployment side: runner tables, loop logs, codegen, FMUs, ``--hw``.

Each case of the bad-input run ends in the project's clear error (``ParameterError``
or ``HardwareError``; on the command line exit code 2 and a message naming the
input), before anything long or large happens: a runner log that is a link to
``/dev/zero`` or declares more rows than memory allows, damaged table and journal
headers (duplicate columns, a header of the wrong JSON type, a name size that is
not version 1's), ``codegen``'s ``--max-memory`` (the option its messages
suggest), gains that overflow in the generated C, and a broadcast ``--hw``. The
C runner's own checks are in ``tests/codegen/test_runner.py`` (its built program).
"""

from __future__ import annotations

import errno
import json
import os
import socket
import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reader_helpers import run_cli
from text import flat

from servogantry.cli.main import app
from servogantry.codegen import generate
from servogantry.codegen.generate import MAX_PARAMETER
from servogantry.codegen.runner import logformat, read_runner_log, read_runner_table
from servogantry.codegen.runner import write_runner_table as write_table
from servogantry.controllers import PID, ControlContext
from servogantry.models.base import ParameterError
from servogantry.realtime.hardware import HardwareError, UdpHardware, connect_udp, parse_hw_url
from servogantry.realtime.loop import FileSink, read_log, recover_log
from servogantry.realtime.loop.log import LOG_COLUMNS
from servogantry.realtime.loop.logfile import JOURNAL_MAGIC, MAX_JOURNAL_HEADER, journal_path
from servogantry.simulation.engine import work_limits

BIG_GAINS = "name: big\ngains:\n  pid: {kp: 1.0e308, ki: 1.0e308, kd: 1.0e308}\n"


def _cli(runner, args: list[str]) -> tuple[int, str]:
    result = runner.invoke(app, args)
    assert "Traceback" not in result.output, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result.exit_code, flat(result.output)


def _table(tmp_path: Path, name: str = "t.bin", columns=("seq", "position"), rows=3) -> Path:
    data = np.arange(rows * len(columns), dtype=float).reshape(rows, len(columns))
    return write_table(tmp_path / name, columns, data)


def _patched(path: Path, offset: int, data: bytes) -> Path:
    raw = bytearray(path.read_bytes())
    raw[offset : offset + len(data)] = data
    path.write_bytes(bytes(raw))
    return path


def _no_row_read(monkeypatch) -> None:
    """Make reading the rows of a table fail: what is refused must be refused before."""

    def refuse(*args, **kwargs):
        raise AssertionError("the rows were read")

    monkeypatch.setattr(logformat.np, "fromfile", refuse)


# --- 1. runner tables: non-regular files and declared sizes ---


def test_runner_log_of_a_link_to_dev_zero_is_refused_without_reading_it(tmp_path):
    link = tmp_path / "zero.bin"
    link.symlink_to("/dev/zero")
    # run_cli kills the command beyond 1.5 GiB resident
    code, out, _ = run_cli(["runner-log", str(link), "--out", str(tmp_path / "x.csv")], tmp_path)
    assert code == 2, out
    assert "character device, not a regular file" in flat(out) and "zero.bin" in out
    assert "Traceback" not in out and "MemoryError" not in out


def test_runner_log_of_a_fifo_is_refused_without_opening_it(tmp_path):
    fifo = tmp_path / "pipe.bin"
    os.mkfifo(fifo)  # opening it for reading would block: run_cli kills a hang
    code, out, _ = run_cli(["runner-log", str(fifo), "--out", str(tmp_path / "x.csv")], tmp_path)
    assert code == 2 and "FIFO" in out, out


def test_a_folder_is_not_a_runner_table(tmp_path):
    with pytest.raises(ParameterError, match="is a directory, not a regular file"):
        read_runner_table(tmp_path)


def test_rows_beyond_the_memory_limit_are_refused_before_they_are_read(tmp_path, monkeypatch):
    path = _table(tmp_path, rows=1)
    with open(path, "r+b") as f:  # a sparse body of 2**32 bytes: 2**28 rows of 2 columns
        f.truncate(path.stat().st_size - 16 + 2**32)
    _no_row_read(monkeypatch)
    with pytest.raises(ParameterError, match=r"beyond the limit of 2 GiB \(raise it with "
                                             r"--max-memory"):  # fmt: skip
        read_runner_table(path)
    small = _table(tmp_path, "small.bin", rows=100)
    with work_limits(memory=1000), pytest.raises(ParameterError, match="100 samples"):
        read_runner_log(small)


def test_runner_log_has_the_max_memory_option_its_message_suggests(runner, tmp_path):
    path = _table(tmp_path, rows=1000)  # 1000 rows x 2 columns, 3 copies: 47 KiB
    out = tmp_path / "x.parquet"
    code, text = _cli(runner, ["runner-log", str(path), "--out", str(out),
                               "--max-memory", "1e-5"])  # fmt: skip
    assert code == 2 and "beyond the limit of 10.5 KiB" in text and "--max-memory" in text
    assert not out.exists()
    code, text = _cli(runner, ["runner-log", str(path), "--out", str(out), "--max-memory", "1"])
    assert code == 0, text
    assert len(pd.read_parquet(out)) == 1000
    code, text = _cli(runner, ["runner-log", str(path), "--out", str(out), "--max-memory", "0"])
    assert code == 2 and "--max-memory = 0.0: must be a finite number > 0" in text


def test_a_header_declaring_more_columns_than_the_file_holds_is_truncated(tmp_path):
    path = _patched(_table(tmp_path, rows=0), 12, struct.pack("<I", 64))
    with pytest.raises(ParameterError, match=r"truncated header \(88 bytes; 64 columns need"):
        read_runner_table(path)


# --- 2. runner tables: damaged headers get what is wrong ---

NAME = 24  # offset of the first column name


@pytest.mark.parametrize(
    ("offset", "data", "expected"),
    [
        pytest.param(
            16,
            struct.pack("<I", 16),
            "column names of 16 bytes; version 1 has names of 32 bytes (a damaged header)",
            id="name-size",
        ),
        pytest.param(
            8,
            struct.pack("<I", 2),
            "runner table version 2; this reader reads version 1 only",
            id="version",
        ),
        pytest.param(
            NAME + 32,
            b"seq".ljust(32, b"\0"),
            "column name 'seq' given twice (columns 1 and 2)",
            id="duplicate",
        ),
        pytest.param(
            NAME, b"\xff\xfe", "column 1: its name b'\\xff\\xfeq' is not UTF-8", id="not-utf8"
        ),
        pytest.param(NAME, b"\0\0\0", "column 1 has an empty name", id="empty-name"),
        pytest.param(
            NAME + 32 + 1,
            b"\0",
            "column 2: its name b'p\\x00sition' has a NUL byte",
            id="nul-inside",
        ),
        pytest.param(0, b"SGRUNLOX", "not a runner table (no SGRUNLOG header)", id="magic"),
    ],
)
def test_damaged_runner_table_headers_are_named(tmp_path, monkeypatch, offset, data, expected):
    path = _patched(_table(tmp_path), offset, data)
    _no_row_read(monkeypatch)
    with pytest.raises(ParameterError) as err:
        read_runner_table(path)
    assert expected in str(err.value)
    assert "version 1; this reader reads version 1" not in str(err.value)


def test_runner_log_cli_names_a_duplicate_column(runner, tmp_path):
    path = _patched(_table(tmp_path), NAME + 32, b"seq".ljust(32, b"\0"))
    code, text = _cli(runner, ["runner-log", str(path), "--out", str(tmp_path / "x.csv")])
    assert code == 2 and "column name 'seq' given twice" in text


def test_writing_a_table_with_a_duplicate_column_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="column name b'a' given twice"):
        write_table(tmp_path / "t.bin", ("a", "b", "a"), np.zeros((1, 3)))
    assert not (tmp_path / "t.bin").exists()


# --- 2. loop logs: journals of the wrong shape, non-regular files, sizes ---


def _journal(tmp_path: Path, header: bytes, declared: int | None = None, rows: int = 2) -> Path:
    log = tmp_path / "run.parquet"
    size = len(header) if declared is None else declared
    body = np.zeros((rows, len(LOG_COLUMNS))).tobytes()
    journal_path(log).write_bytes(JOURNAL_MAGIC + struct.pack("<Q", size) + header + body)
    return log


COLUMNS = json.dumps(list(LOG_COLUMNS))


@pytest.mark.parametrize(
    ("header", "expected"),
    [
        pytest.param(
            b"[1, 2]", "header is [1, 2]: a JSON object {columns, metadata} is wanted", id="list"
        ),
        pytest.param(b"5", "header is 5: a JSON object", id="number"),
        pytest.param(b'"columns"', "header is 'columns': a JSON object", id="string"),
        pytest.param(
            b'{"columns": "seq"}', "columns are 'seq': a list of column names", id="columns-string"
        ),
        pytest.param(
            b'{"columns": [1, 2]}',
            "columns are [1, 2]: a list of column names",
            id="columns-numbers",
        ),
        pytest.param(
            f'{{"columns": {json.dumps([*LOG_COLUMNS, "seq"])}}}'.encode(),
            "names the column(s) seq twice",
            id="duplicate",
        ),
        pytest.param(
            f'{{"columns": {COLUMNS}, "metadata": [1]}}'.encode(),
            "metadata is [1]: a JSON object is wanted",
            id="metadata-list",
        ),
        pytest.param(
            b'{"columns": ["seq", "tick"]}',
            "columns differ from the loop log's (missing time",
            id="other-columns",
        ),
        pytest.param(b"\xff\xfe{}", "header is not UTF-8 JSON", id="not-utf8"),
        pytest.param(b"[" * 100_000 + b"]" * 100_000, "header is not UTF-8 JSON", id="deep"),
    ],
)
def test_journal_headers_of_the_wrong_type_are_named(tmp_path, header, expected):
    log = _journal(tmp_path, header)
    for reader in (read_log, recover_log):
        with pytest.raises(ParameterError) as err:
            reader(log)
        assert expected in str(err.value) and "run.parquet.journal" in str(err.value)
    assert not log.exists()  # nothing converted


def test_a_journal_header_size_is_checked_against_the_file_and_the_limit(tmp_path):
    log = _journal(tmp_path, b"{}", declared=10_000, rows=0)
    with pytest.raises(ParameterError, match="10000 bytes declared, the file holds fewer"):
        read_log(log)
    log = _journal(tmp_path, b"{}", declared=2**62, rows=0)
    with pytest.raises(ParameterError, match=f"more than the limit of {MAX_JOURNAL_HEADER}"):
        read_log(log)


def test_recover_log_cli_names_a_journal_header_of_the_wrong_type(runner, tmp_path):
    log = _journal(tmp_path, b"[1, 2]")
    code, text = _cli(runner, ["recover-log", str(log)])
    assert code == 2 and "a JSON object {columns, metadata} is wanted" in text


@pytest.mark.parametrize("kind", ["csv", "parquet", "journal"])
def test_logs_that_link_to_dev_zero_are_refused_without_reading_them(tmp_path, kind):
    log = tmp_path / ("run.csv" if kind == "csv" else "run.parquet")
    (journal_path(log) if kind == "journal" else log).symlink_to("/dev/zero")
    code, out, _ = run_cli(["recover-log", str(log)], tmp_path)  # killed beyond 1.5 GiB
    assert code == 2, out
    assert "character device, not a regular file" in flat(out) and "Traceback" not in out


def test_a_csv_log_with_a_duplicate_column_is_refused(tmp_path):
    log = tmp_path / "run.csv"
    header = ",".join([*LOG_COLUMNS[:-1], "seq"])
    log.write_text(header + "\n" + ",".join(["0"] * len(LOG_COLUMNS)) + "\n")
    with pytest.raises(ParameterError, match=r"names the column\(s\) seq twice"):
        read_log(log)


def test_a_parquet_file_of_other_columns_is_not_a_log(tmp_path):
    log = tmp_path / "other.parquet"
    pd.DataFrame({"seq": [1], "x": [2.0]}).to_parquet(log)
    with pytest.raises(ParameterError, match="not a servogantry log: the Parquet file's columns"):
        read_log(log)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_log_rows_beyond_the_memory_limit_are_refused(tmp_path, suffix):
    log = tmp_path / f"run{suffix}"
    sink = FileSink(log)
    sink.write(np.zeros((200, len(LOG_COLUMNS))))
    sink.close()
    assert len(read_log(log)) == 200
    with work_limits(memory=10_000), pytest.raises(ParameterError, match="beyond the limit"):
        read_log(log)
    assert read_log(log, columns=["seq"]).shape == (200, 1)  # 3.1 KiB: within it
    with pytest.raises(ParameterError, match="read_log: columns = "):
        read_log(log, columns=["nope"])


def test_recover_log_counts_rows_without_loading_the_whole_log(runner, tmp_path):
    log = tmp_path / "run.csv"
    sink = FileSink(log)
    sink.write(np.zeros((300, len(LOG_COLUMNS))) + np.arange(300)[:, None])
    sink.close()
    # the whole log (300 x 19 x 2 copies, 89 KiB) is beyond 50 KB, its seq column is not
    code, text = _cli(runner, ["recover-log", str(log), "--max-memory", str(5e4 / 2**30)])
    assert code == 0 and "300 rows, seq 0..299" in text, text


def test_runner_log_refuses_a_fifo_as_out(tmp_path):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)  # writing it would block: run_cli kills a hang
    code, out, _ = run_cli(["runner-log", str(_table(tmp_path)), "--out", str(fifo)], tmp_path)
    assert code == 2 and "exists and is not a regular file (a FIFO or device)" in flat(out), out


@pytest.mark.parametrize("name", ["run.csv", "run.parquet.journal"])
def test_realtime_refuses_a_fifo_as_log_before_the_run(tmp_path, name):
    os.mkfifo(tmp_path / name)  # the CSV log, or the journal of a Parquet log
    log = tmp_path / name.removesuffix(".journal")
    code, out, _ = run_cli(["realtime", "sine", "--hw", "udp://127.0.0.1:9", "--log", str(log)],
                           tmp_path)  # fmt: skip
    assert code == 2, out
    assert f"{name} exists and is not a regular file (a FIFO or device)" in flat(out)
    assert "no position packet" not in out  # refused before the hardware


def test_a_log_sink_refuses_a_folder_where_its_file_goes(tmp_path):
    (tmp_path / "run.csv").mkdir()
    with pytest.raises(ParameterError, match=r"run\.csv exists and is a folder"):
        FileSink(tmp_path / "run.csv")


# --- 4. codegen --max-memory: the option its message suggests ---


def test_codegen_runner_suggests_max_memory_and_has_it(runner, tmp_path):
    out = tmp_path / "gen"
    base = ["codegen", "pid", "--runner", "--rate", "1000", "--out", str(out)]
    code, text = _cli(runner, [*base, "--duration", "1e6"])
    assert code == 2 and "raise it with --max-memory" in text
    # 20 s at 1 kHz x 24 values: 3.66 MiB, beyond 1 MiB, within 10 MiB
    code, text = _cli(runner, [*base, "--duration", "20", "--max-memory", str(1 / 1024)])
    assert code == 2 and "beyond the limit of 1 MiB" in text and not out.exists()
    code, text = _cli(runner, [*base, "--duration", "20", "--max-memory", str(10 / 1024)])
    assert code == 0, text
    assert read_runner_table(out / "reference.bin")[1].shape == (20_000, 3)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--max-memory", "2"], "--max-memory: an option of the runner: give --runner too"),
        (["--runner", "--max-memory", "-1"], "--max-memory = -1.0: must be a finite number > 0"),
        (["--runner", "--max-memory", "nan"], "--max-memory = nan: must be a finite number"),
    ],
)
def test_codegen_max_memory_is_checked(runner, tmp_path, args, expected):
    out = tmp_path / "gen"
    code, text = _cli(runner, ["codegen", "pid", *args, "--out", str(out)])
    assert code == 2 and expected in text and not out.exists()


# --- 5. gains that overflow in the generated C ---


@pytest.mark.parametrize("command", ["codegen", "fmu"])
def test_gains_of_1e308_are_refused_naming_the_field(runner, tmp_path, command):
    scenario = tmp_path / "big.yaml"
    scenario.write_text(BIG_GAINS)
    out = tmp_path / "out"
    code, text = _cli(runner, [command, "pid", "--scenario", str(scenario), "--out", str(out)])
    assert code == 2, text
    assert "pid: law parameter Kp = 1e+308: beyond the limit of +-1e+100" in text
    assert "kp = 1e+308" in text and not out.exists()


def test_a_derived_gain_beyond_the_limit_names_its_source():
    with pytest.raises(ParameterError, match=r"Kp = 1\.18435e\+122.*bandwidth_hz = 1e\+60"):
        generate(PID(bandwidth_hz=1e60))


def test_gains_up_to_the_limit_are_generated():
    code = generate(PID(kp=MAX_PARAMETER / 10, ki=0.0, kd=0.0))
    assert code.param_value("law.Kp") == MAX_PARAMETER / 10


def test_products_that_overflow_in_the_step_are_refused_naming_the_parameter():
    from servogantry.models import Axis

    ctx = ControlContext(Ts=1e-4, axis=Axis(M=1e307))  # b = K_F K_u / M = 1e-306
    with pytest.raises(ParameterError) as err:
        generate(PID(), ctx)
    message = str(err.value)
    assert "the command (-inf) overflows in one sample" in message
    assert "because of b = 1e-306" in message


def test_float32_commands_are_checked_in_the_float32_range():
    from servogantry.models import Axis

    # Kp = 1e37 and b = 1e-2 are in the float32 range, the command Kp 2 m / b is not
    ctx = ControlContext(Ts=1e-4, axis=Axis(M=1e3))
    pid = PID(kp=1e37, ki=0.0, kd=0.0)
    with pytest.raises(ParameterError, match=r"overflows in one sample.*\(float32\)"):
        generate(pid, ctx, float32=True)
    assert generate(pid, ctx).param_value("law.Kp") == 1e37  # float64: fine


# --- 6. --hw: broadcast and other addresses the client cannot hold a session with ---


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udp://255.255.255.255:5000", "255.255.255.255 is the broadcast address"),
        ("udp://224.0.0.1:5000", "224.0.0.1 is a multicast address"),
        ("udp://[::1]:5000", "IPv6 is not supported"),
        ("udp://" + "a" * 64 + ".example:5000", "is not a valid host name"),
        ("udp://a..b:5000", "'a..b' is not a valid host name"),
    ],
)
def test_parse_hw_url_refuses_addresses_without_a_session(url, expected):
    with pytest.raises(ValueError) as err:
        parse_hw_url(url)
    assert str(err.value).startswith("--hw ") and expected in str(err.value)


def _refused_connect(monkeypatch) -> None:
    """``connect`` as the OS answers it for a subnet's broadcast address (EACCES)."""

    def connect(self, address):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(socket.socket, "connect", connect)


def test_an_address_the_os_refuses_is_a_hardware_error_naming_hw(monkeypatch):
    _refused_connect(monkeypatch)
    expected = (
        r"--hw udp://127\.0\.0\.1:9: the OS refuses to send to 127\.0\.0\.1 "
        r"\(Permission denied\): a broadcast"
    )
    with pytest.raises(HardwareError, match=expected):
        UdpHardware("127.0.0.1", 9, connect_timeout=0.1).open()


def test_a_host_name_idna_cannot_encode_is_a_hardware_error():
    with pytest.raises(HardwareError, match="--hw u: cannot resolve host"):
        connect_udp("a" * 64 + ".example", 9, "u")


def _no_compile(monkeypatch) -> None:
    """Fail the test if the loop's kernels get compiled: the refusal must come first."""
    import servogantry.realtime.simulate as simulate

    def compile_for(*args, **kwargs):
        raise AssertionError("compiled before the --hw check")

    monkeypatch.setattr(simulate, "compile_for", compile_for)


def test_realtime_refuses_a_broadcast_hw_before_the_work(runner, monkeypatch):
    _no_compile(monkeypatch)
    code, text = _cli(runner, ["realtime", "sine", "--hw", "udp://255.255.255.255:5000"])
    assert (
        code == 2 and "--hw 'udp://255.255.255.255:5000': 255.255.255.255 is the broadcast" in text
    )


def test_realtime_refuses_an_address_the_os_refuses_before_the_work(runner, monkeypatch):
    _no_compile(monkeypatch)
    _refused_connect(monkeypatch)
    code, text = _cli(runner, ["realtime", "sine", "--hw", "udp://127.0.0.1:9"])
    assert code == 2 and "--hw udp://127.0.0.1:9: the OS refuses to send to 127.0.0.1" in text


def _subnet_broadcast() -> str | None:
    """The broadcast address of a local IPv4 interface (not loopback), if any (Linux)."""
    import fcntl

    for _, name in socket.if_nameindex():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:  # SIOCGIFBRDADDR
                raw = fcntl.ioctl(s.fileno(), 0x8919, struct.pack("256s", name.encode()[:15]))
            except OSError:
                continue
        address = socket.inet_ntoa(raw[20:24])
        if address not in ("0.0.0.0", "255.255.255.255") and not address.startswith("127."):
            return address
    return None


def test_a_real_subnet_broadcast_is_refused_naming_hw():
    address = _subnet_broadcast()
    if address is None:
        pytest.skip("no interface with a broadcast address here")
    with pytest.raises(HardwareError, match=f"--hw u: the OS refuses to send to {address}"):
        connect_udp(address, 5000, "u")


def test_codegen_runner_refuses_a_broadcast_default_hw(runner, tmp_path):
    out = tmp_path / "gen"
    code, text = _cli(runner, ["codegen", "pid", "--runner", "--hw", "udp://255.255.255.255:5555",
                               "--out", str(out)])  # fmt: skip
    assert code == 2 and "is the broadcast address" in text and not out.exists()


# --- found beside them: options that allocated or waited before their check ---


def test_a_huge_cpu_range_is_refused_before_it_is_built(tmp_path):
    # building range(0, 1e14) first took all memory: run_cli kills beyond 1.5 GiB resident
    code, out, _ = run_cli(["realtime", "sine", "--hw", "udp://127.0.0.1:9",
                            "--cpu", "0-100000000000000"], tmp_path)  # fmt: skip
    assert code == 2, out
    assert "--cpu '0-100000000000000': CPU 100000000000000 is not available" in flat(out)


def test_a_connect_timeout_beyond_an_hour_is_refused(runner):
    code, text = _cli(runner, ["realtime", "sine", "--hw", "udp://127.0.0.1:9",
                               "--connect-timeout", "1e308"])  # fmt: skip
    assert code == 2 and "--connect-timeout = 1e+308 s: must be in (0, 3600] s" in text
