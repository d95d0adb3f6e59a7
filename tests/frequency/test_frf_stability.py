"""An unstable loop is named as such; a fragile one is warned of.

Spec (docs/frequency.md, "When the loop is unstable", "Warnings"):

- a loop that oscillates on its own (the ``flexible`` stage under the PID:
  its 300 Hz coupling mode) gives a result, not an error: ``stable`` False,
  the oscillation's frequency, the nearest plant mode of the scenario's
  ``dynamics`` and the remedy (a notch there, a lower bandwidth) in the
  first warning, no margins (``Ms`` infinite, null in ``frf.json``);
  ``servogantry frf`` writes its outputs, prints ``warning: ...`` and exits
  with code 1;
- ``Ms`` above 6 dB or a gain margin within 6 dB of 0 dB is a warning with
  the numbers and the frequencies (``flexible-notch`` under the PID: 14.7 dB);
- :func:`detect_oscillation` on synthetic commands of known content.

References are computed independently: the oscillation frequency from a
plain simulation of the same loop without any excitation, ``Ms`` from the
peak of the measured ``|S|`` on the grid.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from text import flat

from servogantry.cli.main import app
from servogantry.frequency.frf import (
    GAIN_MARGIN_LIMIT_DB,
    SENSITIVITY_PEAK_LIMIT_DB,
    Margins,
    Traverse,
    detect_oscillation,
    frf_from_log,
    measure_frf,
    measure_loop,
)
from servogantry.frequency.frf.stability import margin_warnings
from servogantry.simulation import BUILTIN_SCENARIOS, simulate

FLEXIBLE = BUILTIN_SCENARIOS["flexible"]


@pytest.fixture(scope="module")
def unstable():
    return measure_frf(FLEXIBLE, "pid")


@pytest.fixture(scope="module")
def free_oscillation_hz():
    """The same loop without any excitation: the peak of its command's spectrum over the
    last second of 1.5 s (1 Hz bins)."""
    sc = FLEXIBLE
    kw = {**sc.simulate_kwargs(), "trajectory": Traverse(velocity=0.02, ramp_time=0.1)}
    res = simulate(sc.controller("pid"), **{**kw, "duration": 1.5})
    u = res["command"][round(0.5 / sc.Ts) :]
    spectrum = np.abs(np.fft.rfft((u - u.mean()) * np.hanning(u.size)))
    return float(np.fft.rfftfreq(u.size, sc.Ts)[np.argmax(spectrum[1:]) + 1])


def test_an_unstable_loop_is_named_with_its_frequency_mode_and_remedy(
    unstable, free_oscillation_hz
):
    # tolerance: 2 Hz on the oscillation frequency (the reference's 1 Hz bins, and the
    # excitation's own small pull on the limit cycle)
    res = unstable
    assert not res.stable
    osc = res.oscillation
    assert osc.unstable
    assert osc.frequency_hz == pytest.approx(free_oscillation_hz, abs=2.0)
    assert 250.0 < free_oscillation_hz < 350.0  # the loop rings near the 300 Hz mode
    text = res.warnings[0]
    assert "unstable" in text
    shown = float(re.search(r"oscillates on its own at ([0-9.]+) Hz", text)[1])
    assert shown == pytest.approx(osc.frequency_hz, rel=1e-3)
    mode = FLEXIBLE.dynamics.two_mass.resonance_hz
    assert f"nearest plant mode: {mode:.4g} Hz" in text and "dynamics.two_mass" in text
    assert f"notch at {mode:.4g} Hz" in text and "lower bandwidth" in text
    assert "--amplitude does not remove it" in text
    # no margins of an oscillating loop; a tuner reading Ms sees an infinite one
    assert res.sensitivity_peak_db == math.inf
    assert math.isnan(res.gain_margin_db) and math.isnan(res.phase_margin_deg)


def test_an_unstable_loop_is_unstable_at_any_amplitude():
    # the oscillation is not driven by the excitation: a tenth of the designed peak
    res = measure_frf(FLEXIBLE, "pid", amplitude=0.5)
    assert not res.stable and "unstable" in res.warnings[0]


def test_the_cli_writes_an_unstable_loop_and_exits_1(runner, tmp_path):
    out = tmp_path / "unstable"
    result = runner.invoke(
        app, ["frf", "flexible", "--controller", "pid", "--out", str(out), "--no-figures"]
    )
    assert result.exit_code == 1, result.output
    printed = flat(result.output)
    assert "warning: the pid loop is unstable" in printed and "notch at 300 Hz" in printed
    summary = json.loads((out / "frf.json").read_text())
    assert summary["loop_stable"] is False and summary["oscillation"]["unstable"] is True
    assert "unstable" in summary["warnings"][0]
    for key in ("gain_margin_db", "phase_margin_deg", "sensitivity_peak_db", "modulus_margin"):
        assert summary[key] is None
    # the rest of frf.json is kept
    assert summary["scenario"] == "flexible" and summary["controller"] == "pid"
    assert summary["tones"] > 100 and (out / "frf.csv").exists()


def test_a_sensitivity_peak_above_6_db_is_a_warning():
    # tolerance: the warning's Ms is the result's, to its 3 digits; the peak of the measured
    # |S| on the grid is at most the interpolated Ms and within 0.5 dB of it
    res = measure_loop("flexible-notch", "pid")
    assert res.stable
    ms, f_ms = res.sensitivity_peak_db, res.margins.sensitivity_peak_hz
    grid_peak = 20 * np.log10(np.max(np.abs(res.sensitivity)))
    assert grid_peak <= ms + 1e-6 and grid_peak == pytest.approx(ms, abs=0.5)
    assert ms > SENSITIVITY_PEAK_LIMIT_DB == 6.0
    text = next(w for w in res.warnings if w.startswith("sensitivity peak"))
    assert f"Ms = {ms:.3g} dB at {f_ms:.4g} Hz is above 6 dB" in text
    # its gain margin (1.8 dB at the mode) is within 6 dB too
    gm = res.gain_margin_db
    assert abs(gm) < GAIN_MARGIN_LIMIT_DB
    gm_text = next(w for w in res.warnings if w.startswith("gain margin"))
    assert f"{gm:.3g} dB at {res.margins.phase_crossover_hz:.4g} Hz" in gm_text


def test_the_frequency_layer_keeps_the_tuner_limit():
    from servogantry.tuning.tuner import MS_LIMIT_DB

    assert SENSITIVITY_PEAK_LIMIT_DB == MS_LIMIT_DB


def test_margin_warnings_at_their_limits():
    def margins(gm, ms):
        return Margins(gm, 45.0, 10 ** (-ms / 20), ms, 100.0, 300.0, 250.0)

    assert margin_warnings(margins(-19.0, 5.9)) == []  # a PID's negative GM far from 0 dB
    assert margin_warnings(margins(math.inf, 0.5)) == []  # no phase crossover
    (ms_text,) = margin_warnings(margins(12.0, 6.1))
    assert "Ms = 6.1 dB at 250 Hz" in ms_text
    (gm_text,) = margin_warnings(margins(-3.0, 2.0))
    assert "gain drops by a factor 1.41" in gm_text
    (gm_text,) = margin_warnings(margins(5.0, 2.0))
    assert "gain rises by a factor 1.78" in gm_text
    assert margin_warnings(Margins.unstable()) == []  # an unstable loop has its own warning


def test_the_cli_warns_of_a_fragile_loop_and_exits_0(runner, tmp_path):
    out = tmp_path / "fragile"
    result = runner.invoke(
        app, ["frf", "flexible-notch", "--controller", "pid", "--out", str(out), "--no-figures"]
    )
    assert result.exit_code == 0, result.output
    assert "warning: sensitivity peak Ms = 14.7 dB" in flat(result.output)
    summary = json.loads((out / "frf.json").read_text())
    assert summary["loop_stable"] is True
    assert any(w.startswith("sensitivity peak Ms = 14.7 dB") for w in summary["warnings"])
    assert summary["sensitivity_peak_db"] == pytest.approx(14.7, abs=0.05)


# --- the detector on synthetic commands ---------------------------------------------------

TS, N, PERIODS = 1e-4, 2000, 3  # 0.2 s periods


def _periodic(seed: int = 0) -> np.ndarray:
    """A multisine on the 5 Hz grid, 1 transient + 3 measured periods, on a ramp."""
    rng = np.random.default_rng(seed)
    k = np.arange(N * (1 + PERIODS))
    u = sum(
        rng.uniform(0.1, 1.0) * np.cos(2 * np.pi * b * k / N + rng.uniform(0, 2 * np.pi))
        for b in range(2, 400, 7)
    )
    return u + 1e-4 * k  # a trend (a spring under a traverse) is removed first


def test_a_periodic_command_with_noise_is_stable():
    u = _periodic() + 0.01 * np.random.default_rng(1).normal(size=N * (1 + PERIODS))
    osc = detect_oscillation(u, N, 1, PERIODS, TS, u_max=50.0)
    assert not osc.unstable
    assert osc.non_periodic_fraction < 0.01 and osc.concentration < 0.1
    assert osc.clipped_fraction == 0.0


def test_an_oscillation_of_its_own_is_found_off_the_grid():
    # tolerance: 0.2 Hz on 297.3 Hz (3-period window of 1.67 Hz bins, interpolated peak),
    # 5 % on its amplitude
    t = np.arange(N * (1 + PERIODS)) * TS
    u = _periodic() + 3.0 * np.sin(2 * np.pi * 297.3 * t)
    osc = detect_oscillation(u, N, 1, PERIODS, TS)
    assert osc.unstable
    assert osc.frequency_hz == pytest.approx(297.3, abs=0.2)
    assert osc.amplitude == pytest.approx(3.0, rel=0.05)
    assert osc.non_periodic_fraction > 0.2 and osc.concentration > 0.9


def test_a_growing_oscillation_is_found_while_still_small():
    # it holds a few per cent of the command's power, but grows 4 times over the periods
    t = np.arange(N * (1 + PERIODS)) * TS
    grow = np.exp(np.log(4.0) / (PERIODS * N * TS) * (t - N * TS))
    u = _periodic() + 0.5 * grow * np.sin(2 * np.pi * 640.7 * t)
    osc = detect_oscillation(u, N, 1, PERIODS, TS)
    assert osc.non_periodic_fraction < 0.2 and osc.growth > 2.0
    assert osc.unstable and osc.frequency_hz == pytest.approx(640.7, abs=1.0)


def test_a_disturbance_that_does_not_fit_the_period_is_no_oscillation():
    # a 1 Hz disturbance sine in 0.2 s periods does not repeat with them: not the loop's
    t = np.arange(N * (1 + PERIODS)) * TS
    u = 0.2 * _periodic() + 3.0 * np.sin(2 * np.pi * 1.0 * t)
    assert detect_oscillation(u, N, 1, PERIODS, TS).unstable  # unknown, it would look so
    osc = detect_oscillation(u, N, 1, PERIODS, TS, disturbance_hz=(1.0,))
    assert not osc.unstable


def test_an_oscillating_log_is_named_unstable_without_margins():
    t = np.arange(N * (1 + PERIODS)) * TS
    r = _periodic(2) - 1e-4 * np.arange(t.size)
    u = 0.5 * r + 2.0 * np.sin(2 * np.pi * 413.3 * t)
    y = 1e-6 * np.cumsum(u) * TS
    res = frf_from_log(t, u, y, r, period=N * TS)
    assert not res.stable and res.sensitivity_peak_db == math.inf
    assert "unstable" in res.warnings[0] and "413" in res.warnings[0]
    assert "find the stage's mode near" in res.warnings[0]  # a log knows no modes
