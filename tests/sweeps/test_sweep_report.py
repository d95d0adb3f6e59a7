"""``servogantry sweep-report`` (sweeps/report.py): tables, worst cases, figures, summaries.

Spec: a table per controller (runs, ok, median / p95 / worst RMS and max
error; µm on screen and in the figures, SI in files), the worst runs with their swept
parameters, runs that did not finish with their reason, figures (RMS error
per controller; RMS error against the most influential swept parameter,
chosen by absolute Spearman rank correlation over the ok runs) and
CSV/Markdown summaries, written into ``--out`` (default ``<stem>-report``
next to the results file).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml
from text import flat

import servogantry.sweeps.report as sweep_report
from servogantry.cli.main import app
from servogantry.simulation.batch import METRIC_NAMES
from servogantry.simulation.style import controller_style
from servogantry.sweeps.report import _sensitivity, build_report, parameter_unit
from servogantry.sweeps.runner import run_sweep
from servogantry.sweeps.spec import parse_sweep
from servogantry.sweeps.store import ResultStore

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SWEEP = {
    "scenario": "sine", "controllers": ["pid", "asmc"], "duration": 0.1, "seed": 4,
    "samples": 10, "grid": {"friction.Fs": [1.2, 1.5, 1.8]},
    "random": {"axis.M": {"uniform": [0.8, 1.2]}},
}  # fmt: skip


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A results file whose RMS error grows with friction.Fs (axis.M: noise); run 59 failed."""
    spec = parse_sweep(SWEEP)
    rng = np.random.default_rng(0)
    rows = []
    for run in spec.iter_runs():
        scale = 1e-6 if run["controller"] == "pid" else 2e-7
        rms = scale * run["params"]["friction.Fs"] * (1 + 0.05 * rng.standard_normal())
        failed = run["run_id"] == 59
        rows.append({
            "run_id": run["run_id"], "scenario": run["scenario"],
            "controller": run["controller"], "sample": run["sample"], **run["params"],
            **{m: rms for m in METRIC_NAMES}, "max_error": 5 * rms,
            "status": "position_limit" if failed else "OK",
            "reason": "diverged: position beyond position_limit at t = 0.01 s" if failed else "",
            "samples": 100 if failed else 1000, "rhs_evaluations": 4000,
        })  # fmt: skip
    out = tmp_path_factory.mktemp("report") / "synthetic.parquet"
    store = ResultStore(out, spec)
    store.write(rows)
    store.finish()
    return out


def test_report_statistics(synthetic):
    report = build_report(synthetic, worst=5)
    assert report.influential == "friction.Fs"
    assert report.parameters == ["friction.Fs", "axis.M"]
    summary = report.summary.set_index("controller")
    assert summary.loc["pid", "runs"] == 30 and summary.loc["pid", "OK"] == 30
    assert summary.loc["asmc", "OK"] == 29
    frame = report.frame
    ok_pid = frame[(frame["controller"] == "pid") & (frame["status"] == "OK")]["rms_error"]
    assert summary.loc["pid", "rms_error_median"] == pytest.approx(np.median(ok_pid))
    assert summary.loc["pid", "rms_error_worst"] == ok_pid.max()
    assert summary.loc["pid", "rms_error_p95"] == pytest.approx(np.percentile(ok_pid, 95))
    assert len(report.worst) == 5 and (report.worst["controller"] == "pid").all()
    assert report.worst["rms_error"].is_monotonic_decreasing
    assert report.failed["run_id"].tolist() == [59]


def test_report_tables_read_at_80_columns(synthetic, runner, tmp_path):
    result = runner.invoke(app, ["sweep-report", str(synthetic), "--out", str(tmp_path / "r"),
                                 "--no-figures"], env={"COLUMNS": "80"})  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    statistics = result.output.split("max |e| over the OK runs")[0]
    assert "…" not in statistics  # the statistics' numbers are never cut
    assert " nm" in statistics or " µm" in statistics  # engineering notation, with units


def test_report_command_writes_figures_and_tables(synthetic, runner, tmp_path):
    out = tmp_path / "rep"
    result = runner.invoke(app, ["sweep-report", str(synthetic), "--out", str(out), "--worst", "3"])
    assert result.exit_code == 0, result.output
    text = flat(result.output)
    for controller in ("pid", "asmc"):
        assert f"│ {controller} " in result.output
    assert "RMS error over the OK runs" in text and "worst 3 runs by RMS error" in text
    assert "[um]" not in text
    assert "friction.Fs = 1.8" in text  # worst cases with their parameters
    assert "1 runs not OK" in text and "position beyond position_limit" in text
    assert "friction.Fs *" in text  # the most influential parameter is marked
    for name in ("rms_error_by_controller.png", "rms_error_vs_friction.Fs.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    summary = pd.read_csv(out / "summary.csv")
    assert summary["controller"].tolist() == ["pid", "asmc"]
    assert summary["rms_error_worst"].max() < 1e-5  # SI (m) in the files
    assert pd.read_csv(out / "sensitivity.csv")["parameter"][0] == "friction.Fs"
    assert len(pd.read_csv(out / "worst.csv")) == 3
    markdown = (out / "summary.md").read_text()
    assert "most influential swept parameter: friction.Fs" in markdown and "| asmc |" in markdown


def test_report_of_a_real_sweep_default_folder(tmp_path, runner):
    path = tmp_path / "real.yaml"
    path.write_text(yaml.safe_dump({
        "scenario": "sine", "controllers": ["pd", "pid"], "duration": 0.1, "steady_after": 0.05,
        "fixed": {"axis.u_max": 1e6}, "grid": {"gains.pid.bandwidth_hz": [20, 30, 40, 60, 4000]},
    }))  # fmt: skip
    results = tmp_path / "real.parquet"
    run_sweep(parse_sweep(yaml.safe_load(path.read_text()), tmp_path, "real"), results)
    result = runner.invoke(app, ["sweep-report", str(results)])
    assert result.exit_code == 0, result.output
    assert "command_limit" in result.output
    folder = tmp_path / "real-report"
    assert (folder / "rms_error_by_controller.png").read_bytes()[:8] == PNG_MAGIC
    assert (folder / "rms_error_vs_gains.pid.bandwidth_hz.png").exists()


def test_report_rejects_other_files(tmp_path, runner):
    path = tmp_path / "x.parquet"
    pd.DataFrame({"a": [1]}).to_parquet(path)
    result = runner.invoke(app, ["sweep-report", str(path)])
    assert result.exit_code == 2 and "not a sweep results file" in flat(result.output)
    result = runner.invoke(app, ["sweep-report", str(tmp_path / "missing.parquet")])
    assert result.exit_code == 2 and "not a readable Parquet file" in flat(result.output)


def test_seeds_are_not_ranked_as_influential_parameters():
    ok = pd.DataFrame({
        "controller": ["pid"] * 6,
        "rms_error": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        "sensor.seed": [1, 2, 3, 4, 5, 6],  # perfectly "correlated", and meaningless
        "axis.M": [0.9, 1.1, 0.8, 1.2, 1.0, 1.3],
    })  # fmt: skip
    table = _sensitivity(ok, ["sensor.seed", "axis.M"])
    assert list(table.index) == ["axis.M"]


def test_report_figures_share_the_style_and_label_units(synthetic, tmp_path, monkeypatch):
    """The sweep figures draw each controller in its colour and marker of every other
    figure, in µm, with the swept parameter's unit on its axis."""
    import matplotlib.colors as mcolors

    seen = {}
    original = sweep_report.save_png

    def keep(fig, path):
        (ax,) = fig.axes
        seen[path.stem] = {
            "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
            "points": {ln.get_label(): (mcolors.to_hex(ln.get_color()), ln.get_marker())
                       for ln in ax.get_lines() if ln.get_marker() not in (None, "None", "")},
        }  # fmt: skip
        return original(fig, path)

    monkeypatch.setattr(sweep_report, "save_png", keep)
    sweep_report.write_report(build_report(synthetic), tmp_path)
    influence = seen["rms_error_vs_friction.Fs"]
    assert influence["xlabel"] == "friction.Fs [N]"
    for figure in seen.values():
        assert figure["ylabel"] == "RMS error [µm]"
    for name in ("pid", "asmc"):
        style = controller_style(name)
        assert influence["points"][name] == (mcolors.to_hex(style["color"]), style["marker"])
    colours = {c for c, _ in seen["rms_error_by_controller"]["points"].values()}
    assert colours == {mcolors.to_hex(controller_style(n)["color"]) for n in ("pid", "asmc")}


@pytest.mark.parametrize(
    ("path", "unit"),
    [("friction.Fs", "N"), ("axis.M", "kg"), ("sensor.noise_rms", "m"),
     ("gains.pid.bandwidth_hz", "Hz"), ("nominal_friction.vs", "m/s"), ("trajectory.radius", "m"),
     ("integrator.max_rate_step", "-")],
)  # fmt: skip
def test_parameter_units_come_from_the_models(path, unit):
    assert parameter_unit(path, ["circle"] if "radius" in path else ["sine"]) == unit


def test_every_axis_with_ticks_names_its_unit(synthetic, tmp_path, monkeypatch):
    """Both sweep figures: every axis that shows numbers has a bracketed unit (the box plot's
    controller axis shows names, no unit)."""
    from figure_axes import axes_without_units

    missing = {}
    original = sweep_report.save_png

    def check(fig, path):
        missing[path.stem] = axes_without_units(fig)
        return original(fig, path)

    monkeypatch.setattr(sweep_report, "save_png", check)
    sweep_report.write_report(build_report(synthetic), tmp_path)
    assert set(missing) == {"rms_error_by_controller", "rms_error_vs_friction.Fs"}
    assert not any(missing.values()), missing
