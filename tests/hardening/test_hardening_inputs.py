"""Inputs of a bad-input run at the command line: each a clear exit 2 before the work.

``identify`` on a record without excitation (an all-zero or constant command, a
position that never moves, too few samples) for each experiment, and
``frontier`` with a bandwidth given twice, are refused naming the input; no
traceback, no fit or simulation started, nothing written.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from text import flat

from servogantry.cli.main import app

EXPERIMENTS = ("plant", "static", "dynamic")
#: Samples of the synthetic records (0.1 s at 10 kHz).
N = 1000


def _record(path, command, position=None, n=N):
    """A record at 10 kHz that moves (2 µm sine: within the dynamic experiment's 1 mm)."""
    t = np.arange(n) * 1e-4
    y = 2e-6 * np.sin(2 * np.pi * 20 * t) if position is None else np.full(n, position)
    pd.DataFrame({"time": t, "position": y, "command": np.resize(command, n)}).to_csv(
        path, index=False
    )
    return path


def _refused(runner, args, *messages):
    done = runner.invoke(app, args)
    text = flat(done.output)
    assert done.exit_code == 2, (args, text)
    assert done.exception is None or isinstance(done.exception, SystemExit), text
    assert "Traceback" not in text
    for message in messages:
        assert message in text, (args, text)
    return text


@pytest.mark.parametrize("kind", EXPERIMENTS)
@pytest.mark.parametrize(
    ("command", "position", "message"),
    [
        (0.0, None, f"command is constant (0 V in all {N} samples): the record carries no "
                    "excitation"),
        (0.7, None, f"command is constant (0.7 V in all {N} samples)"),
        ([0.0, 1.0], 1e-4, f"position never changes (0.0001 m in all {N} samples)"),
    ],
    ids=["all-zero command", "constant command", "still position"],
)  # fmt: skip
def test_identify_refuses_a_record_without_excitation(
    runner, tmp_path, kind, command, position, message
):
    data = _record(tmp_path / "r.csv", command, position)
    out = tmp_path / "p.yaml"
    text = _refused(
        runner, ["identify", kind, str(data), "--out", str(out)], f"{kind} fit: r.csv: {message}"
    )
    assert "residual RMS" not in text and not out.exists()
    assert not list(tmp_path.glob("p-*.png"))


@pytest.mark.parametrize("kind", EXPERIMENTS)
def test_identify_refuses_too_few_samples(runner, tmp_path, kind):
    data = _record(tmp_path / "few.csv", [0.0, 1.0], n=4)
    _refused(runner, ["identify", kind, str(data), "--out", str(tmp_path / "p.yaml")],
             "few.csv: 4 rows; at least 10 samples are needed")  # fmt: skip
    assert not (tmp_path / "p.yaml").exists()


def test_frontier_refuses_a_bandwidth_given_twice(runner, tmp_path):
    out = tmp_path / "f"
    text = _refused(
        runner, ["frontier", "sine", "--controllers", "pd", "--bandwidths", "20,20,40",
                 "--out", str(out)],
        "--bandwidths", "20 Hz given more than once",
    )  # fmt: skip
    assert "frontier of" not in text and not out.exists()  # refused before the batch ran
    # the same value written twice differently is still twice
    _refused(runner, ["frontier", "sine", "--bandwidths", "40,20,4e1", "--out", str(out)],
             "--bandwidths", "40 Hz given more than once")  # fmt: skip
