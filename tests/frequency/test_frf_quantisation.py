"""The encoder's quantisation in an FRF: a traverse whose error does not repeat with the
period, the floor per line, and the lines it biases flagged.

Spec (docs/frequency.md, "Quantisation and what the coherence shows"): the
default traverse moves a whole number of encoder steps plus ``1 / periods``
per period, so the quantisation error changes from period to period; a line
whose output amplitude is below 20 times the encoder's floor is flagged
(``quantisation_limited``). Checked against an independent reference: the
analytic sampled plant of the ``flexible`` stage
(:func:`~servogantry.frequency.discrete_plant_model`: zero-order hold, the
two-mass stage, no quantisation), and a Monte Carlo of the averaged sawtooth.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from servogantry.cli.main import app
from servogantry.frequency import discrete_plant_model
from servogantry.frequency.frf import QUANTISATION_MARGIN, measure_frf
from servogantry.frequency.frf.quantisation import (
    averaging_share,
    dither_factor,
    dithering_velocity,
    quantisation_floor,
    travel_steps,
)
from servogantry.simulation import BUILTIN_SCENARIOS

FLEXIBLE = BUILTIN_SCENARIOS["flexible"]


def _deviation(res, sc):
    """|dB| and |degree| of the measured plant from the analytic one at each tone."""
    G = discrete_plant_model(sc.axis, sc.friction, sc.dynamics, sc.Ts, sc.sensor)
    z = np.exp(2j * np.pi * res.frequencies_hz * sc.Ts)
    ratio = res.plant / np.array([complex(G(zi)) for zi in z])
    return np.abs(20 * np.log10(np.abs(ratio))), np.abs(np.degrees(np.angle(ratio)))


@pytest.fixture(scope="module")
def default_run():
    res = measure_frf(FLEXIBLE)
    return res, *_deviation(res, FLEXIBLE)


def test_the_lines_not_flagged_agree_with_the_analytic_plant(default_run):
    # tolerance: 0.6 dB and 4 degrees on every line not flagged whose coherence is >= 0.99
    # (measured: 0.42 dB, 2.7 degrees; the flagged lines reach 29 dB, 175 degrees)
    res, db, deg = default_run
    flags = res.quantisation_limited
    assert flags is not None and flags.dtype == bool and flags.size == res.frequencies_hz.size
    trusted = ~flags & (res.coherence >= 0.99)
    assert trusted.sum() > 140
    assert db[trusted].max() < 0.6 and deg[trusted].max() < 4.0
    # every line off by more than 1 dB from 3 Hz up is flagged
    f = res.frequencies_hz
    assert np.all(flags[(db > 1.0) & (f >= 3.0)])
    # they are the high lines, where the stage moves least
    assert f[flags].min() > 500.0 and flags[-1]


def test_with_the_default_traverse_the_coherence_sees_the_quantisation(default_run):
    # tolerance: lines of coherence >= 0.99 within 1 dB, 8 degrees with the default traverse;
    # 0.02 m/s (the travel nearly a whole number of steps per period) leaves some of them
    # off by more than 3 dB, with a warning
    res, db, deg = default_run
    coherent = res.coherence >= 0.99
    assert db[coherent].max() < 1.0 and deg[coherent].max() < 8.0
    assert not res.quantisation["repeats"]
    assert res.quantisation["averaging_share"] <= 1 / res.context["periods"]
    whole = measure_frf(FLEXIBLE, velocity=0.02)
    db_w, _ = _deviation(whole, FLEXIBLE)
    assert db_w[whole.coherence >= 0.99].max() > 3.0
    assert whole.quantisation["repeats"]
    assert any("nearly repeats" in w for w in whole.warnings)


def test_the_floor_is_the_level_of_the_quantisation_error(default_run):
    # tolerance: the error of the flagged lines against the analytic plant, |Y - P U|, has
    # an rms within a factor 2 of the floor (the floor is the rms of a line's error)
    res, _, _ = default_run
    G = discrete_plant_model(FLEXIBLE.axis, FLEXIBLE.friction, FLEXIBLE.dynamics, FLEXIBLE.Ts)
    z = np.exp(2j * np.pi * res.frequencies_hz * FLEXIBLE.Ts)
    P = np.array([complex(G(zi)) for zi in z])
    est = res.estimate
    high = res.frequencies_hz > 1000.0
    error = np.abs(est.Y - P * est.U)[high]
    floor = res.quantisation["floor"]
    assert 0.5 < np.sqrt(np.mean(error**2)) / floor < 2.0
    assert res.quantisation["margin"] == QUANTISATION_MARGIN == 20.0
    np.testing.assert_array_equal(
        res.quantisation_limited, np.abs(est.Y) < QUANTISATION_MARGIN * floor
    )


def test_the_averaging_share_is_that_of_the_shifted_sawtooths():
    # tolerance: 4 % (Monte Carlo of 400 000 uniform phases) on the variance of the average
    # of P sawtooths each shifted by phi steps more than the last
    rng = np.random.default_rng(0)
    u = rng.uniform(size=400_000)
    for periods, phi in ((3, 0.0), (3, 1 / 3), (3, 0.066), (4, 0.37), (2, 0.5), (5, 2.713)):
        avg = np.mean([np.mod(u + p * phi, 1.0) - 0.5 for p in range(periods)], axis=0)
        assert averaging_share(phi, periods) == pytest.approx(np.var(avg) * 12, rel=0.04, abs=1e-3)
    assert averaging_share(7.0, 3) == pytest.approx(1.0)  # whole steps: no averaging
    assert averaging_share(1 / 3, 3) == pytest.approx(1 / 9)  # a quantiser of step q / 3


def test_the_default_velocity_moves_whole_steps_plus_a_fraction():
    q, period = 1e-7, 1.0
    for periods in (2, 3, 5):
        v = dithering_velocity(0.02, q, period, periods)
        steps = v * period / q
        assert v >= 0.02 and v - 0.02 < q / period
        assert steps - np.floor(steps) == pytest.approx(1 / periods, abs=1e-6)
    assert dithering_velocity(0.02, 0.0, period, 3) == 0.02  # an ideal encoder


def test_a_travel_of_whole_steps_is_retargeted():
    # a ramp of exactly 1000 steps per period (a loop that lags the traverse): the factor
    # brings it to 1000 + 1/3; a travel already spread needs none
    n, q, periods = 500, 1e-7, 3
    k = np.arange(4 * n)
    y = np.round((1000.0 * k / n) + 3 * np.sin(2 * np.pi * 7 * k / n)) * q
    assert travel_steps(y, n, 1, periods, q) == pytest.approx(1000.0, abs=0.01)
    factor = dither_factor(y, n, 1, periods, q)
    assert factor * 1000.0 == pytest.approx(1000 + 1 / 3, rel=1e-6)
    spread = np.round((1000 + 1 / 3) * k / n) * q
    assert dither_factor(spread, n, 1, periods, q) is None
    info = quantisation_floor(y, n, 1, periods, q)
    assert info["repeats"] and info["white"]
    assert info["floor"] == pytest.approx(2 * q / np.sqrt(12 * n))  # no averaging gain


def test_an_encoder_that_barely_moves_has_the_bound_as_floor():
    # less than a step per sample: the error follows the motion; the floor is the largest
    # line its power q^2 / 12 can make, q / sqrt(6)
    n, q = 400, 1e-7
    k = np.arange(3 * n)
    y = np.round(0.8 * np.sin(2 * np.pi * 3 * k / n)) * q
    info = quantisation_floor(y, n, 1, 2, q)
    assert not info["white"] and info["floor"] == pytest.approx(q / np.sqrt(6))


def test_the_cli_flags_the_lines(runner, tmp_path):
    out = tmp_path / "flex"
    result = runner.invoke(app, ["frf", "flexible", "--out", str(out), "--no-figures"])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "frf.csv")
    summary = json.loads((out / "frf.json").read_text())
    flagged = table["quantisation_limited"].to_numpy() == 1
    quant = summary["quantisation"]
    assert quant["flagged_tones"] == flagged.sum() > 0
    lo, hi = quant["flagged_ranges_hz"][-1]
    assert hi == pytest.approx(table["frequency_hz"].iloc[-1])
    assert lo == pytest.approx(table["frequency_hz"][flagged].min())
    assert any("quantisation_limited" in w for w in summary["warnings"])
    assert "quantisation-limited" in result.output and "warning:" in result.output


def test_a_loop_that_lags_the_traverse_gets_it_retargeted():
    # the default PD against a spring K lags the ramp by a growing amount: the stage travels
    # kp / (kp + K) of the traverse; with K = 100.5 N/m that is within 0.01 of a whole
    # number of steps per period, and one more run retargets it to whole + 1/3
    sine = BUILTIN_SCENARIOS["sine"]
    sc = sine.replace(axis=sine.axis.replace(K=100.5))
    res = measure_frf(sc, f_min=20.0, n_tones=60)
    assert res.context["checks"]["dither_pass"]
    steps = res.quantisation["steps_per_period"]
    assert steps - np.floor(steps) == pytest.approx(1 / 3, abs=0.01)
    assert res.quantisation["averaging_share"] == pytest.approx(1 / 9, abs=0.01)
