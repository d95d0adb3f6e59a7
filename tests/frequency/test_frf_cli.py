"""``servogantry frf``: outputs of a simulated measurement, a measured log, bad input.

Spec: ``servogantry frf SCENARIO [--controller NAME] --out DIR`` writes
``frf.csv`` (``frequency_hz, plant_magnitude, plant_phase_deg, coherence``,
with a controller also ``open_loop_magnitude, open_loop_phase_deg,
sensitivity_magnitude``), ``frf.json`` (margins and context) and ``bode.png``;
``servogantry frf --data LOG.csv`` maps the log's columns with ``--columns``
and ``--units``. Usage and data errors exit with code 2 and a message.
"""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pandas as pd
import pytest
from text import flat

from servogantry.cli.main import app
from servogantry.controllers import PID
from servogantry.frequency.frf import shaped_multisine, tone_bins
from servogantry.models.parameters import Disturbance
from servogantry.simulation import BUILTIN_SCENARIOS, Hold, simulate

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PLANT_COLUMNS = ["frequency_hz", "plant_magnitude", "plant_phase_deg", "coherence"]
LOOP_COLUMNS = ["open_loop_magnitude", "open_loop_phase_deg", "sensitivity_magnitude"]
#: With the encoder's step known (a scenario's sensor, or --resolution with --data).
FLAG_COLUMNS = ["quantisation_limited"]
MARGINS = [
    "gain_margin_db",
    "phase_margin_deg",
    "sensitivity_peak_db",
    "modulus_margin",
    "crossover_hz",
]


@pytest.fixture(scope="module")
def pid_run(runner, tmp_path_factory):
    out = tmp_path_factory.mktemp("frf") / "pid"
    result = runner.invoke(app, ["frf", "sine", "--controller", "pid", "--out", str(out)])
    return result, out


def test_loop_outputs(pid_run):
    result, out = pid_run
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "frf.csv")
    assert list(table.columns) == PLANT_COLUMNS + LOOP_COLUMNS + FLAG_COLUMNS
    assert set(table["quantisation_limited"]) <= {0, 1}
    assert table["frequency_hz"].iloc[-1] >= 0.45 * 1e4 * (1 - 1e-9)
    assert (table["coherence"].between(0, 1)).all()
    summary = json.loads((out / "frf.json").read_text())
    assert all(math.isfinite(summary[k]) for k in MARGINS)
    assert summary["modulus_margin"] == pytest.approx(10 ** (-summary["sensitivity_peak_db"] / 20))
    # the peak of the measured |S| on the grid is at most the interpolated Ms, and near it
    peak_db = 20 * np.log10(table["sensitivity_magnitude"].max())
    assert peak_db <= summary["sensitivity_peak_db"] + 1e-6
    assert peak_db == pytest.approx(summary["sensitivity_peak_db"], abs=0.2)
    for key in (
        "scenario",
        "controller",
        "regime",
        "Ts",
        "v0",
        "amplitude",
        "periods",
        "package_version",
    ):
        assert key in summary
    assert summary["controller"] == "pid" and summary["regime"] == "sliding"
    assert summary["loop_stable"] is True and summary["oscillation"]["unstable"] is False
    # the sine PID is robust (Ms 0.9 dB, |GM| 19 dB): no margin warning
    assert not any("sensitivity peak" in w or "gain margin" in w for w in summary["warnings"])
    assert (out / "bode.png").read_bytes()[:8] == PNG_MAGIC
    assert "phase margin" in flat(result.output)


def test_plant_only_without_a_controller(runner, tmp_path):
    out = tmp_path / "plant"
    result = runner.invoke(app, ["frf", "sine", "--out", str(out), "--no-figures"])
    assert result.exit_code == 0, result.output
    assert list(pd.read_csv(out / "frf.csv").columns) == PLANT_COLUMNS + FLAG_COLUMNS
    summary = json.loads((out / "frf.json").read_text())
    assert all(summary[k] is None for k in MARGINS)
    assert not (out / "bode.png").exists()


@pytest.fixture(scope="module")
def measured_log(tmp_path_factory):
    """A PID loop on a linear stage (no disturbance) with a multisine at the plant input,
    logged in ms, mV and um under the machine's own column names."""
    base = BUILTIN_SCENARIOS["sine"]
    sc = base.replace(
        sensor=base.sensor.replace(resolution=0.0),
        friction={"model": "coulomb_viscous", "Fc": 1e-6, "sigma2": 0.5},
    )
    Ts, n = sc.Ts, 2000
    bins = tone_bins(n, Ts, 5.0, 4000.0, 80)
    exc = shaped_multisine(n, Ts, bins, np.ones(bins.size), 1.0, 1.0)
    r = exc.signal(5 * n, start=300, fade=300)
    kw = {
        **sc.simulate_kwargs(),
        "trajectory": Hold(),
        "duration": 5 * n * Ts,
        "disturbance": Disturbance.none(),
    }
    res = simulate(PID(), excitation=r, **kw)
    log = pd.DataFrame(
        {
            "t": res.time * 1e3,
            "u": res["command"] * 1e3,
            "y": res["measured_position"] * 1e6,
            "r": r * 1e3,
        }
    )
    path = tmp_path_factory.mktemp("log") / "log.csv"
    log.to_csv(path, index=False, float_format="%.17g")
    a = sc.axis
    P = control.c2d(control.tf([a.K_F * a.K_u], [a.M, a.C + 0.5, a.K]), Ts, "zoh")
    return path, P, Ts


def test_a_measured_log(runner, measured_log, tmp_path):
    # tolerance: 0.05 dB on the plant from 20 Hz up (no noise; the 1 uN Coulomb level is
    # the only nonlinearity)
    path, P, Ts = measured_log
    out = tmp_path / "log"
    result = runner.invoke(
        app,
        [
            "frf",
            "--data",
            str(path),
            "--out",
            str(out),
            "--columns",
            "time=t,command=u,position=y,excitation=r",
            "--units",
            "time=ms,command=mV,position=um,excitation=mV",
        ],
    )
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "frf.csv")
    assert list(table.columns) == PLANT_COLUMNS + LOOP_COLUMNS
    f = table["frequency_hz"].to_numpy()
    assert f[0] == pytest.approx(5.0) and f[-1] == pytest.approx(4000.0)
    ref = np.abs(P(np.exp(2j * np.pi * f * Ts)))
    sel = f >= 20
    err = 20 * np.log10(table["plant_magnitude"].to_numpy()[sel] / ref[sel])
    assert np.abs(err).max() < 0.05
    summary = json.loads((out / "frf.json").read_text())
    assert summary["period"] == pytest.approx(0.2) and summary["period_detected"]
    assert math.isfinite(summary["sensitivity_peak_db"])


def test_a_log_without_the_named_columns(runner, measured_log, tmp_path):
    path, _, _ = measured_log
    result = runner.invoke(app, ["frf", "--data", str(path), "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    # time is found under its alias t; command is not, and the remedy is the option
    assert "log.csv: no column 'command' for command (columns: t, u, y, r)" in flat(result.output)
    assert "--columns command=COLUMN" in flat(result.output)
    result = runner.invoke(
        app,
        [
            "frf",
            "--data",
            str(path),
            "--out",
            str(tmp_path / "x"),
            "--columns",
            "time=t,command=u,position=y,excitation=exc",
        ],
    )
    assert result.exit_code == 2 and "no column 'exc' for excitation" in flat(result.output)
    result = runner.invoke(
        app,
        [
            "frf",
            "--data",
            str(path),
            "--out",
            str(tmp_path / "x"),
            "--columns",
            "time=t,command=cmd,position=y",
        ],
    )
    assert result.exit_code == 2 and "no column 'cmd' for command" in flat(result.output)


def test_a_log_without_excitation_needs_the_period(runner, measured_log, tmp_path):
    path, _, _ = measured_log
    args = [
        "frf",
        "--data",
        str(path),
        "--out",
        str(tmp_path / "p"),
        "--columns",
        "time=t,command=u,position=y",
        "--units",
        "time=ms,command=mV",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "--period" in flat(result.output)
    result = runner.invoke(app, [*args, "--period", "0.2"])
    assert result.exit_code == 0, result.output
    assert list(pd.read_csv(tmp_path / "p" / "frf.csv").columns) == PLANT_COLUMNS


def test_bad_input_exits_2(runner, tmp_path):
    out = str(tmp_path / "bad")
    cases = [
        (["frf", "sine", "--f-max", "6000", "--out", out], "--f-max"),
        (["frf", "sine", "--regime", "fast", "--out", out], "sliding or presliding"),
        (["frf", "sine", "--controller", "nope", "--out", out], "--controller"),
        (["frf", "sine", "--amplitude", "8", "--f-max", "20", "--out", out], "--amplitude"),
        (["frf", "sine", "--data", "log.csv", "--out", out], "without a SCENARIO"),
        (["frf", "sine", "--columns", "time=t", "--out", out], "with --data"),
        (["frf", "sine", "--resolution", "1e-7", "--out", out], "--resolution"),
    ]
    for args, text in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert text in flat(result.output), (args, result.output)


def test_simulation_options_are_refused_with_a_log(runner, measured_log, tmp_path):
    path, _, _ = measured_log
    columns = "time=t,command=u,position=y,excitation=r"
    args = ["frf", "--data", str(path), "--out", str(tmp_path / "o"), "--columns", columns,
            "--units", "time=ms,command=mV"]  # fmt: skip
    cases = ((["--periods", "50"], "--periods"), (["--regime", "presliding"], "--regime"),
             (["--f-max", "100"], "--f-max"))  # fmt: skip
    for extra, named in cases:
        result = runner.invoke(app, [*args, *extra])
        assert result.exit_code == 2 and named in flat(result.output)


def test_a_log_whose_command_has_no_power_is_refused():
    from servogantry.frequency.frf import frf_from_log
    from servogantry.models.base import ParameterError

    n = 4000
    t = np.arange(n) * 1e-4
    r = np.sin(2 * np.pi * 50 * t)
    with pytest.raises(ParameterError, match="command column has no power"):
        frf_from_log(t, np.zeros(n), 1e-6 * r, r, period=0.02)
    with pytest.raises(ParameterError, match=r"period \(--period\) = 'a'"):
        frf_from_log(t, r, 1e-6 * r, r, period="a")
    with pytest.raises(ParameterError, match="transient_periods"):
        frf_from_log(t, r, 1e-6 * r, r, transient_periods=True)
    for bad in (0.0, -1e-7, float("nan"), "1e-7"):
        with pytest.raises(ParameterError, match=r"resolution \(--resolution\)"):
            frf_from_log(t, r, 1e-6 * r, r, period=0.02, resolution=bad)


def test_the_python_api_names_bad_arguments():
    from servogantry.frequency.frf import measure_frf
    from servogantry.models.base import ParameterError

    with pytest.raises(ParameterError, match="scenario: a Scenario"):
        measure_frf(5)
    with pytest.raises(ParameterError, match="settings: an FrfSettings"):
        measure_frf("sine", None, 3)
    with pytest.raises(ParameterError, match="regime"):
        measure_frf("sine", None, {"regime": "fast"})


def test_frf_reads_servogantry_s_own_csv_log(runner, tmp_path):
    """``servogantry experiment``'s CSV (``# {json}`` first, then the header) through
    ``frf --data``: the metadata line is not the header. Reference: the plant Y / U at the
    experiment's tones from the file's numbers read with numpy (two lines skipped) and
    averaged over the periods independently; tolerance 1e-9 relative (the same numbers)."""
    from servogantry.identification import PlantExperiment, run_plant_experiment

    experiment = PlantExperiment(f_min=2.0, f_max=40.0, n_tones=8, periods=3, fade_time=0.2,
                                 Ts=5e-4)  # fmt: skip
    path = run_plant_experiment(experiment).write(tmp_path / "plant.csv")
    assert path.read_text().startswith("# {")
    out = tmp_path / "frf"
    result = runner.invoke(app, ["frf", "--data", str(path), "--period", "0.5",
                                 "--transient-periods", "0", "--resolution", "1e-7",
                                 "--out", str(out), "--no-figures"])  # fmt: skip
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "frf.json").read_text())
    assert summary["source"] == "plant.csv" and summary["periods"] == 3
    assert summary["quantisation"]["resolution"] == 1e-7
    table = pd.read_csv(out / "frf.csv")
    assert list(table.columns) == PLANT_COLUMNS + FLAG_COLUMNS
    raw = np.loadtxt(path, delimiter=",", skiprows=2)  # time, position, command
    n = 1000  # 0.5 s at 2 kHz

    def spectra(column: int) -> np.ndarray:
        x = raw[: 3 * n, column].reshape(3, n)
        slope = np.polyfit(np.arange(3), x.mean(axis=1), 1)[0] / n  # the trend, as documented
        return np.fft.rfft(x - slope * np.arange(3 * n).reshape(3, n), axis=1).mean(axis=0)

    Y, U = spectra(1), spectra(2)
    for f_hz in (2.0, 8.0, 26.0, 40.0):
        row = table.index[np.isclose(table["frequency_hz"], f_hz)]
        assert row.size == 1, f_hz
        k = round(f_hz * 0.5)
        assert table["plant_magnitude"][row[0]] == pytest.approx(abs(Y[k] / U[k]), rel=1e-9)
