"""``servogantry experiment`` and ``servogantry identify`` (cli/identify.py).

Spec (docs/identification.md): ``experiment plant|static|dynamic --out
data.csv`` writes virtual-experiment data; ``identify plant|static|dynamic
DATA --out params.yaml`` prints a table of estimates with 95 % intervals,
writes a parameter file that ``servogantry run --params`` accepts and a PNG
figure ``<stem>-<experiment>.png`` next to it. Errors exit with code 2 and a
message; a usable fit with a parameter not identified exits with code 3 (the
file written), an unusable one with code 4 (no file).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from text import flat

from servogantry.cli.main import app
from servogantry.identification import load_data

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def chain(runner, tmp_path_factory):
    """The documented quick start: three experiments and three fits, one parameter file."""
    d = tmp_path_factory.mktemp("chain")
    outputs = {}
    for kind in ("plant", "static", "dynamic"):
        done = runner.invoke(app, ["experiment", kind, "--out", str(d / f"{kind}.csv")])
        assert done.exit_code == 0, done.output
        args = ["identify", kind, str(d / f"{kind}.csv"), "--out", str(d / "params.yaml")]
        if kind != "plant":
            args += ["--params", str(d / "params.yaml")]
        done = runner.invoke(app, args)
        assert done.exit_code == 0, done.output
        outputs[kind] = done.output
    return d, outputs


def test_experiment_writes_the_documented_columns(chain):
    d, _ = chain
    df = pd.read_csv(d / "dynamic.csv", comment="#")
    assert list(df.columns) == ["time", "position", "command"]
    meta = json.loads((d / "dynamic.csv").read_text().splitlines()[0][2:])
    assert meta["experiment"] == "dynamic" and meta["true"]["friction"]["model"] == "lugre"
    # the default encoder of the virtual experiments
    assert meta["true"]["sensor"]["resolution"] == 1e-7
    assert meta["true"]["sensor"]["noise_rms"] == 2e-8


def test_identify_prints_estimates_with_intervals(chain):
    _, outputs = chain
    plant = flat(outputs["plant"])
    assert "plant fit: plant.csv" in plant and "95 % interval" in plant
    for name in ("M", "C", "K", "b", "a1", "a2"):
        assert f"│ {name} " in outputs["plant"]
    assert "no --params: the stage is taken as Axis() defaults" in plant
    static = flat(outputs["static"])
    assert all(f"│ {n} " in outputs["static"] for n in ("Fc", "Fs", "vs", "viscous"))
    assert "NOT IDENTIFIED" not in outputs["dynamic"] and "identified" in static


def test_identify_writes_a_parameter_file_run_accepts(chain, runner, tmp_path):
    d, _ = chain
    doc = yaml.safe_load((d / "params.yaml").read_text())
    assert set(doc) == {"axis", "friction", "identification"}
    assert doc["friction"]["model"] == "lugre"
    assert set(doc["identification"]) == {"plant", "static", "dynamic"}
    # the identified values are those of the default stage: 2 % is the M tolerance,
    # 15 % its beta0 tolerance
    assert doc["axis"]["M"] == pytest.approx(1.0, rel=0.02)
    assert doc["friction"]["beta0"] == pytest.approx(1e5, rel=0.15)
    # round trip through servogantry run --params, on a short custom scenario
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text("name: tiny\nduration: 0.5\nsteady_after: 0.2\n")
    done = runner.invoke(
        app,
        ["run", str(scenario), "--params", str(d / "params.yaml"), "--controllers", "pid",
         "--out", str(tmp_path / "run"), "--no-figures"],
    )  # fmt: skip
    assert done.exit_code == 0, done.output
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert "pid" in json.dumps(metrics)


def test_identify_saves_figures_next_to_the_parameter_file(chain):
    d, _ = chain
    for kind in ("plant", "static", "dynamic"):
        png = d / f"params-{kind}.png"
        assert png.read_bytes()[:8] == PNG_MAGIC, kind


def test_identify_dynamic_on_stribeck_data_reports_not_identified(runner, tmp_path):
    stage = tmp_path / "stage.yaml"
    stage.write_text("friction: {model: stribeck, Fc: 1.0, Fs: 1.5, vs: 1.0e-3}\n")
    data = tmp_path / "dyn.parquet"
    done = runner.invoke(app, ["experiment", "dynamic", "--params", str(stage), "--out", str(data)])
    assert done.exit_code == 0, done.output
    assert load_data(data).metadata["true"]["friction"]["model"] == "stribeck"
    out = tmp_path / "p.yaml"
    done = runner.invoke(app, ["identify", "dynamic", str(data), "--out", str(out), "--params",
                               str(stage), "--no-figures"])  # fmt: skip
    assert done.exit_code == 3, done.output  # usable, some parameter NOT IDENTIFIED
    text = flat(done.output)
    assert "NOT IDENTIFIED" in done.output
    assert "beta0, beta1 not identified" in text
    doc = yaml.safe_load(out.read_text())
    # the Stribeck friction of --params stays: no LuGre parameters are written
    assert doc["friction"]["model"] == "stribeck"
    assert {"beta0", "beta1"} <= set(doc["identification"]["dynamic"]["not_identified"])
    assert not (tmp_path / "p-dynamic.png").exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["experiment", "thermal"], "experiment 'thermal': must be one of plant, static, dynamic"),
        (["experiment", "dynamic", "--out", "x.txt"], "must end in .csv or .parquet"),
        (["identify", "plant", "missing.csv"], "missing.csv: no such file"),
        (["identify", "bogus", "missing.csv"], "must be one of plant, static, dynamic"),
    ],
)
def test_usage_errors_exit_2(runner, args, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    done = runner.invoke(app, args)
    assert done.exit_code == 2
    assert expected in flat(done.output)


def test_bad_data_exits_2_naming_column_and_row(runner, tmp_path):
    t = np.arange(100) * 1e-4
    df = pd.DataFrame({"time": t, "position": 1e-6 * t, "command": 0.0 * t})
    df.loc[7, "command"] = np.nan
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    done = runner.invoke(app, ["identify", "plant", str(path), "--out", str(tmp_path / "p.yaml")])
    assert done.exit_code == 2
    # the empty field pandas writes for NaN, named at its line (header = line 1, row 7 = line 9)
    assert "bad.csv: line 9, column 'command' is empty: expected a number" in flat(done.output)
    assert not (tmp_path / "p.yaml").exists()


def test_bad_parameter_file_exits_2(runner, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("axis: {M: -1.0}\n")
    done = runner.invoke(app, ["identify", "plant", "x.csv", "--params", str(bad)])
    assert done.exit_code == 2
    assert "Axis.M" in flat(done.output)


def test_identify_refuses_an_all_zero_command(runner, chain, tmp_path):
    d, _ = chain
    frame = pd.read_csv(d / "plant.csv", comment="#")
    frame["command"] = 0.0
    data = tmp_path / "zero.csv"
    frame.to_csv(data, index=False)
    out = tmp_path / "p.yaml"
    done = runner.invoke(app, ["identify", "plant", str(data), "--out", str(out)])
    text = flat(done.output)
    assert done.exit_code == 2, text
    assert "Traceback" not in text
    assert done.exception is None or isinstance(done.exception, SystemExit)
    assert (
        f"error: plant fit: zero.csv: command is constant (0 V in all {len(frame)} samples): "
        "the record carries no excitation" in text
    ), text
    assert not out.exists() and "residual RMS" not in text


def _tiny_dynamic(d, tmp_path):
    """20 samples around the first force step: the fit runs and names nothing identified,
    with intervals spanning decades (lopsided) and long notes."""
    frame = pd.read_csv(d / "dynamic.csv", comment="#")
    step = int(np.flatnonzero(np.diff(frame["command"].to_numpy()))[0])
    data = tmp_path / "tiny.csv"
    frame.iloc[step - 5 : step + 15].to_csv(data, index=False)
    return data


def test_identify_table_reads_at_80_columns(chain, tmp_path):
    from typer.testing import CliRunner

    d, _ = chain
    narrow = CliRunner(env={"COLUMNS": "80"})
    runs = [
        ["plant", str(d / "plant.csv")],
        ["static", str(d / "static.csv")],
        ["dynamic", str(d / "dynamic.csv")],
        ["dynamic", str(_tiny_dynamic(d, tmp_path))],
    ]
    outputs = []
    for args in runs:
        done = narrow.invoke(app, ["identify", *args, "--out", str(tmp_path / "p.yaml"),
                                   "--params", str(d / "params.yaml"), "--no-figures"])  # fmt: skip
        assert done.exit_code in (0, 3), done.output  # 3: a parameter not identified
        long = [line for line in done.output.splitlines() if len(line) > 80]
        assert not long, "\n".join(long)
        assert "…" not in done.output  # no number cut short
        outputs.append(done.output)
    plant, static, dynamic, tiny = outputs
    # every value in engineering notation, its unit in the cell, the interval as +-
    assert "│ M         │ " in plant and " 1.000 kg │" in plant
    assert "95 % interval" in plant and "± " in plant and "m/(s^2 V)" in plant
    assert " s^-1 " in plant and " s^-2 " in plant
    assert " mm/s " in static and " kN/m " in dynamic
    assert "NOT IDENTIFIED" in tiny and " +" in tiny  # lopsided: -below +above
    assert "notes:" in plant and "b: K_F K_u / M, eq. (2)" in flat(plant)


def test_identify_table_cells():
    from servogantry.cli.fit_tables import _interval, _quantity
    from servogantry.identification.fitting.report import Estimate

    assert _quantity(1.0, "kg") == "1.000 kg"
    assert _quantity(0.5, "kg") == "500.0 g"
    assert _quantity(24.7, "kg") == "24.70 kg"
    assert _quantity(5.837e-4, "m") == "583.7 µm"
    assert _quantity(0.4, "1/s") == "0.4 s^-1"
    assert _quantity(1.234e7, "1/s^2") == "1.234e+07 s^-2"
    assert _quantity(1e5, "N/m") == "100.0 kN/m"
    symmetric = Estimate("M", 1.0, 0.01, 0.98, 1.02, "kg")
    assert _interval(symmetric) == "± 20.00 g"
    lopsided = Estimate("beta0", 1e5, 0.5, 5e4, 4e5, "N/m")
    assert _interval(lopsided) == "-50.00 kN/m +300.0 kN/m"
    assert _interval(Estimate("x", 1.0, float("inf"), float("-inf"), float("inf"), "N")) == "-"
    assert _interval(Estimate("x", 1.0, 1.0, 0.0, float("inf"), "N")) == "-1.000 N +inf N"
