"""The command line (cli/main.py): run, scenarios, show-scenario.

Spec: ``servogantry run [SCENARIO | FILE.yaml] [--controllers asmc,pid,smc] [--out DIR]``
(default ``sine``, all three controllers) prints a comparison table and writes
into DIR (default ``runs/<scenario>``, printed at the end) ``metrics.json``
(validated against its shipped JSON Schema), Parquet traces of every run (CSV
and ``.mat`` on request), PNG figures and ``report.html``. Usage errors exit
with code 2 and a message naming the allowed values.
"""

from __future__ import annotations

import json
import math
from importlib.resources import files

import matplotlib.image
import numpy as np
import pandas as pd
import pytest
import scipy.io
import yaml
from jsonschema import Draft202012Validator
from text import flat

from servogantry.cli.main import app
from servogantry.controllers import CONTROLLERS
from servogantry.simulation import SimulationResult
from servogantry.simulation.metrics import METRIC_NAMES
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, load_scenario

METRIC_KEYS = set(METRIC_NAMES)
DEFAULT_CONTROLLERS = ["pid", "smc", "asmc", "asmc-integral"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# 0.5 s at 10 kHz keeps each run well under a second once the kernels are cached
TINY = "name: tiny\nduration: 0.5\nsteady_after: 0.2\n"
TINY_SAMPLES = 5000


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "tiny.yaml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def tiny_run(runner, tiny_file, tmp_path_factory):
    """One ``run`` of the tiny scenario with all default controllers and figures."""
    out = tmp_path_factory.mktemp("out") / "results"
    result = runner.invoke(app, ["run", str(tiny_file), "--out", str(out)])
    return result, out


@pytest.fixture(scope="module")
def tiny_csv_mat(runner, tiny_file, tmp_path_factory):
    """The tiny scenario with ``--csv --mat`` and no figures."""
    out = tmp_path_factory.mktemp("out") / "csvmat"
    result = runner.invoke(
        app, ["run", str(tiny_file), "--out", str(out), "--csv", "--mat", "--no-figures"]
    )
    return result, out


def _schema() -> dict:
    return json.loads(files("servogantry.comparison").joinpath("metrics.schema.json").read_text())


def _metrics(out) -> dict:
    return json.loads((out / "metrics.json").read_text())


def _one(out, pattern: str):
    found = sorted(out.rglob(pattern))
    assert len(found) == 1, f"{pattern}: {found}"
    return found[0]


# --- run ----------------------------------------------------------------------------------------


def test_run_succeeds_prints_table_and_output_path(tiny_run):
    result, out = tiny_run
    assert result.exit_code == 0, result.output
    text = flat(result.output)
    for header in ("controller", "RMS e", "max|e|", "RMS u", "µm"):
        assert header in text
    lines = [line for line in result.output.splitlines() if line.strip()]
    for name in DEFAULT_CONTROLLERS:
        assert any(line.strip("│ ").startswith(name) for line in lines), name
    assert str(out.resolve()) in lines[-1]  # the path is printed at the end


def test_run_metrics_json_schema(tiny_run):
    result, out = tiny_run
    assert result.exit_code == 0, result.output
    doc = _metrics(out)
    Draft202012Validator(_schema()).validate(doc)  # the documented, shipped schema
    assert doc["schema_version"] == 3
    assert doc["scenario"]["name"] == "tiny"
    assert len(doc["scenario"]["sha256"]) == 64
    assert doc["units"]["rms_error"] == "m" and doc["units"]["u_total_variation_per_s"] == "V/s"
    assert isinstance(doc["runs"], list)
    assert [run["controller"] for run in doc["runs"]] == DEFAULT_CONTROLLERS
    for run in doc["runs"]:
        assert run["axis"] == "x"
        assert run["status"] == "OK"
        assert run["Ts"] == 1e-4 and run["duration"] == 0.5
        assert run["steady_window"] == [0.2, 0.5]
        assert run["controller_parameters"]["name"] == run["controller"]
        assert set(run["metrics"]) >= METRIC_KEYS
        for key in METRIC_KEYS:
            value = run["metrics"][key]
            assert isinstance(value, float), (run["controller"], key)
            assert math.isfinite(value), (run["controller"], key)
            assert value >= 0.0, (run["controller"], key)
    assert "contour" not in doc  # single axis: no contour block


def test_schema_rejects_a_wrong_document(tiny_run):
    _, out = tiny_run
    doc = _metrics(out)
    doc["runs"][0]["status"] = "ok"  # the one spelling is the Status name
    assert list(Draft202012Validator(_schema()).iter_errors(doc))
    del doc["units"]
    assert list(Draft202012Validator(_schema()).iter_errors(doc))


def test_run_writes_parquet_traces_only_by_default(tiny_run):
    result, out = tiny_run
    assert result.exit_code == 0, result.output
    doc = _metrics(out)
    assert not list(out.rglob("*.csv")) and not list(out.rglob("*.mat"))
    for run in doc["runs"]:
        name = run["controller"]
        parquet = _one(out, f"{name}.parquet")
        df = pd.read_parquet(parquet)
        assert len(df) == TINY_SAMPLES
        back = SimulationResult.read_parquet(parquet)
        assert back.params["controller"]["name"] == name
        # the stored trace is the run that was measured: rel 1e-12, only summation order differs
        rms = float(np.sqrt(np.mean(back["error"] ** 2)))
        assert rms == pytest.approx(run["metrics"]["rms_error"], rel=1e-12)


def test_csv_is_plain_and_equals_the_parquet_trace(tiny_csv_mat):
    result, out = tiny_csv_mat
    assert result.exit_code == 0, result.output
    for name in DEFAULT_CONTROLLERS:
        back = SimulationResult.read_parquet(_one(out, f"{name}.parquet"))
        csv = _one(out, f"{name}.csv")
        assert csv.read_text().splitlines()[0] == ",".join(["time", *back.signal_names])
        table = pd.read_csv(csv)  # no options: one header row, then numbers
        assert list(table.columns) == ["time", *back.signal_names]
        assert len(table) == TINY_SAMPLES
        np.testing.assert_array_equal(table["time"].to_numpy(), back.time)
        np.testing.assert_array_equal(table[list(back.signal_names)].to_numpy(), back.signals)
        meta = json.loads(csv.with_suffix(".json").read_text())
        assert meta["status"] == "OK" and meta["params"] == back.params


def test_mat_file_reads_back_with_scipy(tiny_csv_mat):
    result, out = tiny_csv_mat
    assert result.exit_code == 0, result.output
    back = SimulationResult.read_parquet(_one(out, "asmc.parquet"))
    mat = scipy.io.loadmat(_one(out, "asmc.mat"))
    np.testing.assert_array_equal(mat["time"][:, 0], back.time)
    for name in back.signal_names:
        np.testing.assert_array_equal(mat[name][:, 0], back[name])
    assert json.loads(str(mat["metadata"][0]))["status"] == "OK"


def test_traces_none_and_decimated(runner, tiny_file, tmp_path):
    args = ["run", str(tiny_file), "--controllers", "pid", "--no-figures", "--traces"]
    result = runner.invoke(app, [*args, "none", "--out", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    assert not list((tmp_path / "a").rglob("*.parquet"))
    result = runner.invoke(app, [*args, "decimated", "--out", str(tmp_path / "b")])
    assert result.exit_code == 0, result.output
    assert len(pd.read_parquet(_one(tmp_path / "b", "pid.parquet"))) == TINY_SAMPLES // 10


def test_run_writes_png_figures(tiny_run):
    result, out = tiny_run
    assert result.exit_code == 0, result.output
    pngs = sorted(out.rglob("*.png"))
    stems = {"tracking", "error", "command", "friction", "estimates", "summary"}
    assert stems <= {p.stem for p in pngs}
    assert set(_metrics(out)["figures"]) == {p.name for p in pngs}
    assert (out / "report.html").is_file()
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG_MAGIC), png.name
        assert len(data) > 1000, png.name  # a rendered plot, not an empty canvas
        image = matplotlib.image.imread(png)
        assert image.shape[0] > 100 and image.shape[1] > 100, png.name


def test_controllers_option_runs_only_those(runner, tiny_file, tmp_path):
    result = runner.invoke(
        app, ["run", str(tiny_file), "--controllers", "pid", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    assert [run["controller"] for run in _metrics(tmp_path)["runs"]] == ["pid"]
    assert {p.name for p in tmp_path.rglob("*.parquet")} == {"pid.parquet"}


def test_controllers_option_keeps_the_given_order(runner, tiny_file, tmp_path):
    args = ["run", str(tiny_file), "--controllers", "asmc, pid", "--out", str(tmp_path)]
    result = runner.invoke(app, [*args, "--no-figures"])
    assert result.exit_code == 0, result.output
    assert [run["controller"] for run in _metrics(tmp_path)["runs"]] == ["asmc", "pid"]
    assert not list(tmp_path.rglob("*.png"))  # --no-figures


def test_unknown_controller_exits_2_naming_the_allowed_ones(runner, tiny_file, tmp_path):
    result = runner.invoke(
        app, ["run", str(tiny_file), "--controllers", "pid,lqr", "--out", str(tmp_path)]
    )
    assert result.exit_code == 2
    text = flat(result.output)
    assert "'lqr'" in text
    assert "--controllers" in text
    for name in CONTROLLERS:
        assert name in text
    assert "Traceback" not in result.output
    assert not (tmp_path / "metrics.json").exists()  # rejected before anything runs


def test_unknown_protocol_exits_2(runner, tiny_file, tmp_path):
    result = runner.invoke(
        app, ["run", str(tiny_file), "--protocol", "fast", "--out", str(tmp_path)]
    )
    assert result.exit_code == 2
    text = flat(result.output)
    for word in ("'fast'", "bandwidth", "activity", "both"):
        assert word in text
    assert not (tmp_path / "metrics.json").exists()


def test_default_output_folder_is_runs_scenario(runner, tiny_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["run", str(tiny_file), "--controllers", "pid", "--no-figures"])
    assert result.exit_code == 0, result.output
    out = tmp_path / "runs" / "tiny"
    assert (out / "metrics.json").is_file()
    assert str(out.resolve()) in flat(result.output)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        pytest.param(
            "friction: {model: lugrex}\n",
            ["friction.model", "'lugrex'", "lugre", "dahl", "stribeck", "coulomb_viscous"],
            id="unknown-friction-model",
        ),
        pytest.param(
            "gains: {asmc: {alpha: 1.5}}\n", ["alpha", "1.5", "less than 1"], id="bad-gain"
        ),
        pytest.param("duration: -1.0\n", ["duration", "greater than 0"], id="negative-duration"),
        pytest.param("duration: [1.0\n", ["invalid YAML"], id="invalid-yaml"),
        pytest.param("- 1.0\n", ["top level must be a mapping"], id="not-a-mapping"),
    ],
)
def test_bad_scenario_file_exits_2_with_the_message(runner, tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    message = flat(result.output)
    assert "error:" in message
    for item in expected:
        assert item in message
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_missing_scenario_file_exits_2(runner, tmp_path):
    path = tmp_path / "absent.yaml"
    result = runner.invoke(app, ["run", str(path)])
    assert result.exit_code == 2
    message = flat(result.output)
    assert "cannot read" in message
    assert "absent.yaml" in message


def test_unknown_scenario_name_exits_2_listing_the_builtins(runner):
    result = runner.invoke(app, ["run", "no-such-scenario"])
    assert result.exit_code == 2
    message = flat(result.output)
    for name in BUILTIN_SCENARIOS:
        assert name in message


# --- scenarios, show-scenario -------------------------------------------------------------------


def test_scenarios_lists_the_builtins(runner):
    result = runner.invoke(app, ["scenarios"])
    assert result.exit_code == 0, result.output
    names = set(BUILTIN_SCENARIOS)
    # every built-in docs/scenarios.md describes is registered (and listed, below)
    described = {"sine", "slow-sine", "point-to-point", "mismatch", "flexible", "flexible-notch",
                 "circle"}  # fmt: skip
    assert described <= names
    rows = [line.strip("│ ").split(" ")[0] for line in result.output.splitlines()]
    assert names <= set(rows)
    for name in names:
        assert BUILTIN_SCENARIOS[name].description in result.output


@pytest.mark.parametrize("name", list(BUILTIN_SCENARIOS))
def test_show_scenario_prints_yaml_that_loads_back(runner, tmp_path, name):
    result = runner.invoke(app, ["show-scenario", name])
    assert result.exit_code == 0, result.output
    data = yaml.safe_load(result.stdout)  # plain YAML, nothing but the document on stdout
    assert isinstance(data, dict)
    assert data["name"] == name
    path = tmp_path / "copy.yaml"
    path.write_text(result.stdout)
    assert load_scenario(path) == BUILTIN_SCENARIOS[name]


def test_show_scenario_unknown_name_exits_2(runner):
    result = runner.invoke(app, ["show-scenario", "nope"])
    assert result.exit_code == 2
    assert "sine" in flat(result.output)


# --- the real default run -----------------------------------------------------------------------


@pytest.mark.slow
def test_default_run_sine_four_controllers(runner, tmp_path):
    result = runner.invoke(app, ["run", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    doc = _metrics(tmp_path)
    # the budget grows with the controllers: full-resolution traces take at most 8.5 MB each
    # on average, and the rest (figures, report, metrics) stays small
    traces = sum(p.stat().st_size for p in (tmp_path / "traces").iterdir())
    size = sum(p.stat().st_size for p in tmp_path.rglob("*") if p.is_file())
    assert traces <= 8.5e6 * len(DEFAULT_CONTROLLERS), traces
    assert size - traces <= 2e6, size - traces
    names = {str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file()}
    expected = {".servogantry-run", "metrics.json", "report.html",
                *(f"traces/{n}.parquet" for n in DEFAULT_CONTROLLERS),
                *(f"{f}.png" for f in ("tracking", "error", "command", "reversal", "friction",
                                       "estimates", "sliding", "spectrum", "summary"))}  # fmt: skip
    assert names == expected
    assert doc["scenario"]["name"] == "sine"
    assert [run["controller"] for run in doc["runs"]] == DEFAULT_CONTROLLERS
    metrics = {run["controller"]: run["metrics"] for run in doc["runs"]}
    for name, m in metrics.items():
        assert set(m) >= METRIC_KEYS
        assert all(math.isfinite(m[key]) for key in METRIC_KEYS), name
        assert len(pd.read_parquet(_one(tmp_path, f"{name}.parquet"))) == 100_000  # 10 s, 10 kHz
    # the paper's headline: ASMC tracks best. Factor 2: observed about 5x below PID and 15x
    # below SMC, so this only fails on a real regression, not on small tuning changes
    rms = {name: m["rms_error"] for name, m in metrics.items()}
    assert rms["asmc"] < 0.5 * min(rms["pid"], rms["smc"]), rms
    # every run OK, and the verdict names the lowest steady error among them
    assert {run["status"] for run in doc["runs"]} == {"OK"}
    steady = {name: m["rms_error_steady"] for name, m in metrics.items()}
    best, second = sorted(steady, key=steady.get)[:2]
    verdict = doc["verdict"]
    assert (verdict["winner"], verdict["runner_up"]) == (best, second)
    assert verdict["ratio"] == pytest.approx(steady[second] / steady[best], rel=1e-12)
    assert f"verdict: {best} wins" in " ".join(result.output.split())


# --- papercuts ----------------------------------------------------------------------------------


def test_version(runner):
    from servogantry.simulation.results import package_version

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"servogantry {package_version()}"


def test_run_help_shows_defaults_and_names(runner):
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    text = flat(result.output)
    assert "runs/SCENARIO" in text
    assert "bandwidth" in text and "full" in text
    for name in [*BUILTIN_SCENARIOS, *CONTROLLERS]:
        assert name in text, name


def test_run_prints_progress_and_fits_80_columns(tiny_file, tmp_path):
    from typer.testing import CliRunner

    result = CliRunner(env={"COLUMNS": "80"}).invoke(
        app, ["run", str(tiny_file), "--out", str(tmp_path / "r"), "--no-figures"]
    )
    assert result.exit_code == 0, result.output
    assert "simulating tiny" in result.output
    assert "writing traces" in result.output and "writing report.html" in result.output
    assert all(len(line) <= 80 for line in result.output.splitlines())
    assert "…" not in result.output  # no number cut short


def test_run_refuses_a_foreign_non_empty_folder(runner, tiny_file, tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    result = runner.invoke(app, ["run", str(tiny_file), "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "not written by servogantry" in flat(result.output)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]  # untouched


def test_run_replaces_its_own_folder_whole(runner, tiny_file, tmp_path):
    out = tmp_path / "r"
    args = ["run", str(tiny_file), "--out", str(out), "--no-figures"]
    assert runner.invoke(app, [*args, "--controllers", "pid,smc"]).exit_code == 0
    assert (out / ".servogantry-run").is_file()
    result = runner.invoke(app, [*args, "--controllers", "asmc"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.rglob("*.parquet")} == {"asmc.parquet"}  # no stale pid, smc
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left


def test_status_prints_its_name():
    from servogantry.simulation.results import Status

    assert str(Status.OK) == "OK" and f"{Status.POSITION_LIMIT}" == "POSITION_LIMIT"
