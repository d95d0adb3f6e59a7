"""Command filters (controllers/filters.py): designs, the compiled chain, the clip window.

Spec: each notch or low-pass is designed in continuous time and discretised
with Tustin prewarped at its own frequency, so the discrete response at that
frequency is the continuous one (a notch's depth, a low-pass's corner);
unity gain at DC. The compiled chain is a cascade of second-order sections
in transposed direct form II. The law clips its command to the window of
commands whose filtered command stays within ``+-u_max``, so its
anti-windup sees the filtered, clipped command. A notch lowers the measured
open loop at its frequency by its depth there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

import servogantry as sg
from servogantry.controllers import PID
from servogantry.controllers.filters import (
    SECTION,
    LowPass,
    Notch,
    chain_response,
    filter_apply,
    filter_window,
    pack_filters,
)
from servogantry.frequency.frf import measure_loop
from servogantry.models import Axis
from servogantry.models.base import ParameterError
from servogantry.simulation.scenario import BUILTIN_SCENARIOS, Scenario
from servogantry.simulation.trajectories import Hold

TS = 1e-4

DESIGNS = [
    Notch(frequency_hz=300.0),
    Notch(frequency_hz=1200.0, width=0.05, depth_db=-20.0),
    Notch(frequency_hz=4500.0, width=1.0, depth_db=-6.0),
    LowPass(frequency_hz=800.0),
    LowPass(frequency_hz=2000.0, damping_ratio=0.3),
    LowPass(frequency_hz=150.0, order=1),
    LowPass(frequency_hz=4000.0, order=1),
]


def _continuous(filt, f_hz):
    """``num(s) / den(s)`` at ``s = j 2 pi f``, from the coefficients of ``s^2, s, 1``."""
    num, den = filt.continuous()
    s = 2j * math.pi * f_hz
    return np.polyval(num, s) / np.polyval(den, s)


@pytest.mark.parametrize("filt", DESIGNS, ids=repr)
def test_discrete_response_at_the_prewarp_frequency_is_the_continuous_one(filt):
    packed, _ = pack_filters([filt], TS)
    f0 = filt.frequency_hz
    h = complex(chain_response(packed, f0, TS))
    assert abs(h - _continuous(filt, f0)) < 1e-9
    assert abs(chain_response(packed, 0.0, TS) - 1.0) < 1e-12  # unity DC gain


@pytest.mark.parametrize("filt", DESIGNS, ids=repr)
def test_tustin_coefficients_match_scipy_bilinear_with_prewarping(filt):
    # s = c (z - 1) / (z + 1) with c = w / tan(w Ts / 2): scipy's bilinear at fs = c / 2
    w = 2 * math.pi * filt.frequency_hz
    c = w / math.tan(w * TS / 2)
    num, den = filt.continuous()
    b, a = scipy.signal.bilinear(np.trim_zeros(num, "f"), np.trim_zeros(den, "f"), fs=c / 2)
    b, a = np.pad(b, (0, 3 - b.size)), np.pad(a, (0, 3 - a.size))
    packed, _ = pack_filters([filt], TS)
    b0, b1, b2, a1, a2 = packed[1:]
    np.testing.assert_allclose([b0, b1, b2, a1, a2], [*b / a[0], *(a[1:] / a[0])], atol=1e-12)


def test_notch_depth_and_low_pass_corners_are_exact():
    cases = [
        (Notch(frequency_hz=300.0, depth_db=-40.0), -40.0),
        (Notch(frequency_hz=2500.0, width=0.5, depth_db=-12.5), -12.5),
        (LowPass(frequency_hz=800.0), 20 * math.log10(1 / math.sqrt(2))),  # -3.01 dB
        (LowPass(frequency_hz=800.0, damping_ratio=0.25), 20 * math.log10(1 / (2 * 0.25))),
        (LowPass(frequency_hz=800.0, order=1), 20 * math.log10(1 / math.sqrt(2))),
    ]
    for filt, expected_db in cases:
        packed, _ = pack_filters([filt], TS)
        h = chain_response(packed, filt.frequency_hz, TS)
        assert abs(20 * math.log10(abs(h)) - expected_db) < 1e-9, filt


def test_a_chain_responds_as_the_product_of_its_sections():
    chain = [Notch(frequency_hz=300.0), LowPass(frequency_hz=800.0)]
    chain.append(LowPass(frequency_hz=90.0, order=1))
    packed, state = pack_filters(chain, TS)
    assert packed[0] == 3 and packed.size == 1 + 3 * SECTION and state.shape == (6,)
    f = np.geomspace(1.0, 4900.0, 50)
    product = np.prod([chain_response(pack_filters([c], TS)[0], f, TS) for c in chain], axis=0)
    np.testing.assert_allclose(chain_response(packed, f, TS), product, rtol=1e-12)


def test_filter_apply_matches_scipy_lfilter_on_random_input():
    chain = [
        Notch(frequency_hz=300.0),
        Notch(frequency_hz=1100.0, width=0.1, depth_db=-25.0),
        LowPass(frequency_hz=800.0),
        LowPass(frequency_hz=2500.0, order=1),
    ]
    packed, state = pack_filters(chain, TS)
    x = np.random.default_rng(3).normal(size=4000)
    y = np.array([filter_apply(packed, state, xi) for xi in x])
    expected = x
    for i in range(len(chain)):
        b0, b1, b2, a1, a2 = packed[1 + SECTION * i : 1 + SECTION * (i + 1)]
        expected = scipy.signal.lfilter([b0, b1, b2], [1.0, a1, a2], expected)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_the_window_is_where_the_filtered_command_reaches_u_max():
    chain = [Notch(frequency_hz=300.0), LowPass(frequency_hz=800.0)]
    packed, state = pack_filters(chain, TS)
    rng = np.random.default_rng(5)
    for xi in rng.normal(scale=5.0, size=200):  # some memory in the chain
        filter_apply(packed, state, xi)
    u_max, offset = 10.0, 0.7
    lo, hi = filter_window(packed, state, u_max, offset)
    for c, target in ((lo, -u_max), (hi, u_max)):
        trial = state.copy()
        assert abs(filter_apply(packed, trial, c) + offset - target) < 1e-9
    assert lo < hi


def test_without_filters_the_window_is_plus_minus_u_max():
    packed, state = pack_filters([], TS)
    assert filter_window(packed, state, 10.0, 0.0) == (-10.0, 10.0)
    assert filter_apply(packed, state, 3.25) == 3.25


def test_saturated_pid_freezes_its_integral_exactly_when_the_filtered_command_clips():
    u_max = Axis().u_max
    chain = [Notch(frequency_hz=300.0), LowPass(frequency_hz=800.0)]
    result = sg.simulate(PID(), trajectory=Hold(position=5e-3), duration=0.3, Ts=TS,
                         command_filters=chain)  # fmt: skip
    assert result.success, result.message
    u, integral = result["command"], result["integral"]
    assert np.abs(u).max() <= u_max  # (a) the applied command never exceeds u_max
    clipped = np.abs(u) >= u_max * (1 - 1e-9)
    assert 20 < clipped.sum() < 0.5 * u.size  # the 5 mm step saturates, then the loop settles
    change = np.diff(integral, prepend=0.0)  # the logged integral is after the sample's update
    # (b) while the applied (filtered, clipped) command is at +-u_max, no integration
    assert np.all(change[clipped] == 0.0)
    # (c) elsewhere it integrates the error the law saw: I += Ts (yd - y)
    error = result["reference"] - result["measured_position"]
    assert np.count_nonzero(error[~clipped]) > 100
    np.testing.assert_allclose(change[~clipped], TS * error[~clipped], rtol=1e-9, atol=1e-18)


def test_a_notch_lowers_the_measured_open_loop_by_its_depth_there():
    sine = BUILTIN_SCENARIOS["sine"]
    notch = Notch(frequency_hz=400.0)
    plain = measure_loop(sine, "pid")
    notched = measure_loop(sine.replace(command_filters=[notch]), "pid")
    f = plain.frequencies_hz
    assert np.array_equal(f, notched.frequencies_hz)
    i = int(np.argmin(np.abs(f - notch.frequency_hz)))
    assert abs(f[i] - notch.frequency_hz) < 10.0
    drop_db = 20 * math.log10(abs(notched.open_loop[i]) / abs(plain.open_loop[i]))
    assert drop_db <= -20.0
    # L = F C P: the measured drop is the chain's response at that tone (within 1 dB)
    packed, _ = pack_filters([notch], sine.Ts)
    predicted = 20 * math.log10(abs(chain_response(packed, f[i], sine.Ts)))
    assert abs(drop_db - predicted) < 1.0


@pytest.mark.parametrize("frequency_hz", [5000.0, 7000.0])
def test_a_filter_at_or_above_nyquist_is_refused_in_simulate_and_in_a_scenario(frequency_hz):
    bad = [LowPass(frequency_hz=100.0), {"kind": "notch", "frequency_hz": frequency_hz}]
    with pytest.raises(ParameterError, match=r"command_filters\[1\]\.frequency_hz.*Nyquist"):
        sg.simulate(sg.PD(), duration=0.01, Ts=TS, command_filters=bad)
    with pytest.raises(ParameterError, match=r"command_filters\[1\]\.frequency_hz.*Nyquist"):
        Scenario(Ts=TS, command_filters=bad)


@pytest.mark.parametrize(
    ("entry", "pattern"),
    [
        ({"kind": "notch", "frequency_hz": 300.0, "width": 0.0}, r"width.*greater than 0"),
        ({"kind": "notch", "frequency_hz": 300.0, "width": 1.5}, r"width.*less than or equal to 1"),
        ({"kind": "notch", "frequency_hz": 300.0, "depth_db": 0.0}, r"depth_db.*less than 0"),
        ({"kind": "notch", "frequency_hz": 300.0, "depth_db": 6.0}, r"depth_db.*less than 0"),
        ({"kind": "band-pass", "frequency_hz": 300.0}, r"kind = 'band-pass'.*low-pass.*notch"),
        ({"frequency_hz": 300.0}, r"kind = None.*low-pass.*notch"),
        ({"kind": "low-pass", "frequency_hz": 300.0, "order": 3}, r"order"),
        ({"kind": "notch", "frequency_hz": 300.0, "widht": 0.1}, r"widht.*unknown key"),
    ],
)
def test_bad_filters_are_refused_naming_the_field(entry, pattern):
    with pytest.raises(ParameterError, match=pattern):
        Scenario(command_filters=[entry])
    with pytest.raises(ParameterError, match=pattern):
        sg.simulate(sg.PD(), duration=0.01, Ts=TS, command_filters=[entry])
    assert issubclass(ParameterError, ValueError)
