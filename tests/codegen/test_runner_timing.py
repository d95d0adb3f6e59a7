"""The C runner's timing (docs/runner.md, "Timing"): synchronous sampling, the stale policy,
the hold budget ``--max-late`` and the platform pre-check.

A Python peer on loopback speaks the protocol and streams positions at the runner's rate,
withholding the packets of given sequence numbers: the periods without a sample are stale
(the controller not stepped, its output held through the supervisor, the command re-sent),
which the log, the JSON line and the commands the peer receives show independently. A load
(four busy neighbours) may add stale periods or trip the run early: the assertions hold for
any number of them, and a trip is accepted only as an OVERRUN whose message names its cause.
"""

from __future__ import annotations

import json
import math
import os
import re
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from servogantry.codegen.runner import (
    REPLAY_INPUT_COLUMNS,
    read_runner_log,
    read_runner_table,
    write_runner_table,
)
from servogantry.realtime import protocol as wire

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "realtime"))
from rt_helpers import LOOPBACK
from runner_helpers import RATE, loopback_url, python_replay

T = 1.0 / RATE
#: The pre-check's test hook (sg_timing.h): one wake-up at least this late after the one
#: before it (a real sleep), so the pre-check's longest hold is at least that.
STALL_ENV = "SG_RUNNER_CHECK_STALL"


class Peer:
    """Hardware on loopback: after a HELLO, POSITION ``k`` at ``k T`` of its clock (the
    reference's row ``k`` as position: the loop tracks), except the sequence numbers
    ``withhold(k)`` names; records every packet it receives."""

    def __init__(self, reference: np.ndarray, withhold=lambda k: False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, 0))
        self.address = self.sock.getsockname()
        self.reference = reference
        self.withhold = withhold
        self.received: list[tuple] = []
        self.withheld: set[int] = set()
        self._stop = False
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        client, start, k = None, 0.0, 0
        while not self._stop:
            timeout = 0.05 if client is None else max(0.0, start + k * T - time.monotonic())
            ready, _, _ = select.select([self.sock], [], [], timeout)
            if ready:
                data, addr = self.sock.recvfrom(2048)
                packet = wire.decode(data)
                self.received.append(packet)
                if packet[0] == wire.HELLO:
                    client, start, k = addr, time.monotonic(), 0
                elif packet[0] == wire.BYE:
                    client = None
                continue
            if client is None:
                continue
            if self.withhold(k):
                self.withheld.add(k)
            else:
                row = self.reference[min(k, len(self.reference) - 1)]
                self.sock.sendto(wire.encode_position(k, k * T, float(row[0]), math.nan, 0),
                                 client)  # fmt: skip
            k += 1

    def close(self) -> None:
        self._stop = True
        self._thread.join(5.0)
        self.sock.close()

    def commands(self, enabled: bool = True) -> list[tuple]:
        """The COMMAND packets received (with ENABLE, or without)."""
        return [p for p in self.received
                if p[0] == wire.COMMAND and bool(p[4] & wire.FLAG_ENABLED) == enabled]  # fmt: skip


@pytest.fixture
def peer(built):
    peers = []

    def make(withhold=lambda k: False):
        code, _, _ = built("pid")
        p = Peer(code.reference, withhold)
        peers.append(p)
        return p

    yield make
    for p in peers:
        p.close()


def _run(built, address, *args, env=None) -> tuple[subprocess.CompletedProcess, dict]:
    code, out, _ = built("pid")
    proc = subprocess.run([str(out / code.program), "--hw", loopback_url(*address), *args],
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, **(env or {})})  # fmt: skip
    lines = [x for x in proc.stdout.splitlines() if x.startswith("{")]
    assert lines, proc.stdout + proc.stderr
    return proc, json.loads(lines[-1])


def _assert_explained(proc, summary) -> None:
    """A run that tripped did so on the hold budget, with its cause and numbers."""
    assert proc.returncode == 1, proc.stderr
    assert summary["trip_reason"] == "OVERRUN", summary
    assert re.search(r"caused by (the hardware's sample stream|the platform)",
                     summary["trip_message"]), summary["trip_message"]  # fmt: skip
    assert summary["trip_message"] in proc.stderr


def _withhold_windows(*windows):
    return lambda k: any(a <= k < b for a, b in windows)


# --- the stale policy -------------------------------------------------------------------------


@pytest.mark.parametrize("sync", ["hardware", "clock"])
def test_a_period_without_a_new_sample_is_stale_and_holds(built, peer, tmp_path, sync):
    gaps = ((150, 180), (300, 330))  # two 30 ms gaps in the stream
    p = peer(_withhold_windows(*gaps))
    log = tmp_path / "run.bin"
    proc, s = _run(built, p.address, "--sync", sync, "--duration", "0.5", "--max-late", "0.2",
                   "--platform-check", "0", "--log", str(log))  # fmt: skip
    if proc.returncode != 0:  # a stall of 0.2 s on a loaded machine
        _assert_explained(proc, s)
    frame = read_runner_log(log)
    fresh = frame["fresh"].to_numpy() != 0
    # counted: the JSON against the log
    assert s["sync"] == sync and s["stale_policy"] == "hold"
    assert s["stale_samples"] == int((~fresh).sum()) >= 1
    assert s["stale_share"] == pytest.approx(s["stale_samples"] / s["samples"], rel=1e-12)
    assert s["samples"] == len(frame)
    # a stale row holds the row before it: its sample and the controller's output
    healthy = frame["tripped"].to_numpy() == 0
    held = np.flatnonzero(~fresh & healthy)
    assert held.size
    if held[0] == 0:  # --sync clock, a peer late at the start: the enable's zero held
        assert frame["controller_command"][0] == 0.0
        held = held[1:]
    for col in ("hw_seq", "position", "sample_time", "controller_command",
                "velocity_estimate"):  # fmt: skip
        np.testing.assert_array_equal(frame[col].to_numpy()[held],
                                      frame[col].to_numpy()[held - 1], col)  # fmt: skip
    # a fresh row is a new packet, never one the peer withheld
    seqs = frame["hw_seq"].to_numpy()[fresh].astype(int)
    assert (np.diff(seqs) >= 1).all()
    assert not set(seqs) & p.withheld
    # one command per period, a stale one re-sending the supervisor's command: the peer got
    # the enable's zero and one per row
    assert len(p.commands()) == 1 + len(frame)
    assert s["hardware"]["commands_sent"] - 3 == 1 + len(frame)  # the three disabling ones
    # the controller stepped on the fresh rows only, the supervisor alone on the stale ones
    # (on the held controller output): the Python kernels agree bit for bit
    inputs = frame[[*REPLAY_INPUT_COLUMNS, "fresh"]][healthy].reset_index(drop=True)
    py_out = python_replay(built("pid")[0], inputs)
    for col in ("controller_command", "command", "velocity_estimate"):
        np.testing.assert_array_equal(py_out[col].to_numpy(), frame[col].to_numpy()[healthy], col)
    # the commands the peer received are the logged ones, in order
    sent = [c[3] for c in p.commands()][1:]
    np.testing.assert_array_equal(np.asarray(sent), frame["command"].to_numpy())


def test_the_replay_holds_a_stale_row(built, tmp_path):
    """--replay with a ``fresh`` column: a row with fresh 0 repeats the step before it."""
    code, out, _ = built("pid")
    n = 200
    ref = code.reference[:n]
    inputs = pd.DataFrame({"time": np.arange(n) * T, "position": ref[:, 0] + 1e-6,
                           "sample_time": np.arange(n) * T, "reference": ref[:, 0],
                           "reference_velocity": ref[:, 1],
                           "reference_acceleration": ref[:, 2],
                           "applied_command": np.full(n, np.nan)})  # fmt: skip
    fresh = np.ones(n)
    fresh[[0, 50, 51, 52, 120]] = 0.0
    inputs["fresh"] = fresh
    inp, res = tmp_path / "in.bin", tmp_path / "out.bin"
    write_runner_table(inp, tuple(inputs.columns), inputs.to_numpy())
    proc = subprocess.run([str(out / code.program), "--replay", str(inp), "--out", str(res)],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    names, rows = read_runner_table(res)
    c_out = pd.DataFrame(rows, columns=list(names))
    py_out = python_replay(code, inputs)
    for col in ("controller_command", "command", "velocity_estimate"):
        np.testing.assert_array_equal(c_out[col].to_numpy(), py_out[col].to_numpy(), col)
    for col in ("controller_command", "velocity_estimate"):
        # a held row: the controller's output of the step before it (row 0: none yet)
        for i in (50, 51, 52, 120):
            assert c_out[col][i] == c_out[col][49 if i < 100 else 119]
    assert c_out["controller_command"][0] == 0.0


# --- the hold budget --------------------------------------------------------------------------


def test_a_pause_of_the_stream_beyond_the_budget_trips_overrun(built, peer, tmp_path):
    p = peer(_withhold_windows((200, 10_000)))  # the stream stops at 0.2 s
    log = tmp_path / "run.bin"
    max_late = 0.005
    proc, s = _run(built, p.address, "--max-late", repr(max_late), "--platform-check", "0.05",
                   "--force-platform", "--log", str(log))  # fmt: skip
    _assert_explained(proc, s)
    message = s["trip_message"]
    # the numbers: the hold reached beyond the budget, the budget, the pre-check's figures
    held = float(re.search(r"the command held (\d+) us", message).group(1)) * 1e-6
    assert held >= T + max_late - 0.5e-6  # the message gives whole microseconds
    assert f"beyond one period {T * 1e6:.0f} us + --max-late {max_late * 1e6:.0f} us" in message
    assert "the pre-check at 1000 Hz over 0.05 s measured wake-up latency p50" in message
    assert s["longest_hold"] >= held - 1e-6
    assert s["max_late"] == max_late
    frame = read_runner_log(log)
    trip_row = int(np.argmax(frame["tripped"].to_numpy() != 0))
    if "the hardware's sample stream" in message:  # the pause (or, loaded, a stall of the peer)
        n_stale = int(re.search(r"no new position packet for (\d+) period", message).group(1))
        # the stale periods up to the trip (the trip at the period's wake-up or after its
        # row; that period stale, or the fresh one after them): one row per period
        assert n_stale >= 1
        near = frame["fresh"].to_numpy()[max(trip_row - n_stale - 1, 0) : trip_row + 1] == 0
        runs = np.diff(np.flatnonzero(np.diff(np.concatenate(([0], near, [0])))))[::2]
        assert runs.max() >= n_stale, near
    # the safe state reached without samples: the supervisor steps a tripped loop
    assert frame["command"].iloc[-1] == 0.0
    assert p.commands()[-1][3] == 0.0


def test_the_budget_given_at_generation_is_the_programs_default(runner, tmp_path):
    from servogantry.cli.main import app

    out = tmp_path / "gen"
    result = runner.invoke(app, ["codegen", "pid", "--runner", "--rate", "1000", "--duration",
                                 "0.2", "--force-rate", "--max-late", "0.0025", "--out",
                                 str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads((out / "runner.json").read_text())["max_late"] == 0.0025
    assert "#define SG_DEFAULT_MAX_LATE 0.0025" in (out / "sg_runner_config.h").read_text()
    assert "sg_timing.h" in (out / "Makefile").read_text()


def test_max_consecutive_misses_is_refused_naming_max_late(built):
    code, out, _ = built("pid")
    proc = subprocess.run([str(out / code.program), "--max-consecutive-misses", "10"],
                          capture_output=True, text=True, timeout=30)  # fmt: skip
    assert proc.returncode == 2 and proc.stdout == ""
    assert "--max-consecutive-misses was removed" in proc.stderr
    assert "--max-late SECONDS" in proc.stderr


# --- the platform pre-check -------------------------------------------------------------------


def test_a_platform_that_does_not_hold_the_budget_is_refused_before_the_hardware(built):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as hw:  # hardware that only listens
        hw.bind((LOOPBACK, 0))
        hw.setblocking(False)
        stall, max_late = 0.05, 0.01
        proc, s = _run(built, hw.getsockname(), "--max-late", repr(max_late),
                       "--platform-check", "0.1", env={STALL_ENV: repr(stall)})  # fmt: skip
        with pytest.raises(BlockingIOError):
            hw.recv(2048)  # no HELLO: the hardware untouched
    assert proc.returncode == 5, proc.stderr
    assert s["status"] == "refused" and s["samples"] == 0
    pc = s["platform_check"]
    assert pc["holds"] is False and pc["forced"] is False and pc["seconds"] == 0.1
    assert pc["periods"] == 100
    assert pc["longest_hold"] >= stall  # the hook's wake-up at least `stall` after the last
    assert pc["extra_hold"] == pytest.approx(max(pc["longest_hold"] - T, 0.0), abs=1e-12)
    assert pc["p50"] <= pc["p99"] <= pc["max"]
    # the paragraph: the numbers and the remedies of servogantry rt-check
    from servogantry.realtime.platform_check import REMEDIES

    paragraph = proc.stderr.strip()
    assert paragraph.count("\n") == 0 and "error: refused" in paragraph
    assert f"the longest hold beyond one period {pc['extra_hold'] * 1e6:.0f} us" in paragraph
    assert f"--max-late {max_late * 1e6:.0f} us" in paragraph
    for remedy in REMEDIES:
        assert remedy.replace("µ", "u") in paragraph
    assert s["refusal"] in paragraph and "--force-platform runs anyway" in paragraph


def test_force_platform_runs_and_records_it(built, peer):
    p = peer()
    stall, max_late = 0.1, 0.05
    proc, s = _run(built, p.address, "--max-late", repr(max_late), "--platform-check", "0.1",
                   "--force-platform", "--duration", "0.3",
                   env={STALL_ENV: repr(stall)})  # fmt: skip
    if proc.returncode != 0:
        _assert_explained(proc, s)
    else:
        assert s["status"] == "finished"
    pc = s["platform_check"]
    assert pc["holds"] is False and pc["forced"] is True and pc["longest_hold"] >= stall
    assert "warning: --force-platform" in proc.stderr
    assert any(pkt[0] == wire.HELLO for pkt in p.received)
    assert s["samples"] > 0


def test_a_platform_within_the_budget_runs(built, peer):
    p = peer()
    proc, s = _run(built, p.address, "--max-late", "2", "--platform-check", "0.05",
                   "--duration", "0.2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr  # a 2 s stall on a loaded machine: not seen
    pc = s["platform_check"]
    assert pc["holds"] is True and pc["forced"] is False
    assert pc["extra_hold"] <= s["max_late"] == 2.0
    assert pc["extra_hold"] == pytest.approx(max(pc["longest_hold"] - T, 0.0), abs=1e-12)
    assert "warning" not in proc.stderr
