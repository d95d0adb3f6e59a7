"""Sine, multi-sine and chirp references (trajectories/sines.py).

Independent references: the existing :class:`Sine` for the multi-sine,
``scipy.signal.chirp`` for the chirp phase, and central finite differences
of each reference's own positions for its velocity and acceleration (two
formulations of one quantity).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_helpers import _central_differences
from scipy.signal import chirp as scipy_chirp

from servogantry.simulation.trajectories import Chirp, MultiSine, Sine


def test_multisine_is_the_sum_of_its_sines():
    ms = MultiSine(
        amplitudes=(1e-3, 2e-4, 5e-5),
        frequencies=(0.5, 3.0, 11.0),
        phases=(0.1, -1.0, 2.0),
        offset=3e-4,
    )
    t = np.linspace(0.0, 3.0, 3001)
    parts = [
        Sine(amplitude=A, frequency=f, phase=p).sample(t)
        for A, f, p in zip(ms.amplitudes, ms.frequencies, ms.phases, strict=True)
    ]
    expected = sum(parts)
    expected[:, 0] += ms.offset
    scale = np.max(np.abs(expected), axis=0)
    # same formulas summed in another order: rounding only (a few ulp of each column's scale)
    np.testing.assert_allclose(ms.sample(t), expected, rtol=0, atol=1e-14 * scale.max())
    np.testing.assert_allclose(ms.sample(t)[:, 1], expected[:, 1], rtol=0, atol=1e-14 * scale[1])
    # no phases given: all zero
    assert np.array_equal(
        MultiSine(amplitudes=(1e-3,), frequencies=(2.0,)).sample(t),
        Sine(amplitude=1e-3, frequency=2.0).sample(t),
    )


@pytest.mark.parametrize(
    "ref",
    [
        pytest.param(MultiSine(amplitudes=(1e-3, 2e-4), frequencies=(0.5, 7.0)), id="multi-sine"),
        pytest.param(Chirp(amplitude=1e-3, f0=0.5, f1=8.0, sweep_duration=2.0), id="chirp-lin"),
        pytest.param(
            Chirp(
                amplitude=1e-3, f0=0.5, f1=8.0, sweep_duration=2.0, method="logarithmic", phase=0.4
            ),
            id="chirp-log",
        ),
    ],
)
def test_1d_derivatives_match_finite_differences(ref):
    t = np.linspace(0.01, 1.99, 997)  # inside the sweep (the chirp's f' steps at 0 and T)
    h = 1e-5
    out = ref.sample(t)
    v_fd = _central_differences(lambda s: ref.sample(s)[:, 0], t, h)
    a_fd = _central_differences(lambda s: ref.sample(s)[:, 1], t, h)
    # central-difference truncation h^2/6 max|x'''| with max|x'''| <= A (2 pi 8)^3 ~ 130 m/s^3:
    # 2e-9 m/s; rounding eps |x| / h ~ 2e-14 m/s
    np.testing.assert_allclose(out[:, 1], v_fd, rtol=0, atol=5e-9)
    # same for the acceleration: h^2/6 max|x''''| ~ 1.7e-7 m/s^2 (x'''' <= A (2 pi 8)^4 ~ 6.5e3)
    np.testing.assert_allclose(out[:, 2], a_fd, rtol=0, atol=5e-7)


@pytest.mark.parametrize("method", ["linear", "logarithmic"])
def test_chirp_phase_matches_scipy_within_the_sweep(method):
    ch = Chirp(amplitude=1e-3, f0=0.2, f1=6.0, sweep_duration=3.0, method=method, phase=0.3)
    t = np.linspace(0.0, 3.0, 6001)
    # scipy: cos(Phi + phi), so sin(phase + Phi) = cos(Phi + phase - pi/2)
    ref = 1e-3 * scipy_chirp(
        t, f0=0.2, t1=3.0, f1=6.0, method=method, phi=np.degrees(0.3 - np.pi / 2)
    )
    # same phase law, differently written: rounding of phases up to ~60 rad (1e-14 rad) times A
    np.testing.assert_allclose(ch.sample(t)[:, 0], ref, rtol=0, atol=1e-16)
    _, f, _ = ch.frequency(t)
    assert f[0] == pytest.approx(0.2, rel=1e-15) and f[-1] == pytest.approx(6.0, rel=1e-12)


def test_chirp_holds_its_end_frequencies_outside_the_sweep_continuously():
    ch = Chirp(amplitude=1e-3, f0=1.0, f1=4.0, sweep_duration=2.0)
    T, eps = 2.0, 1e-9
    before, after = ch.sample([T - eps, T + eps])
    # continuous position and velocity at T: over 2 ns they change by at most
    # |x'| 2e-9 <= 0.025 * 2e-9 = 5e-11 m and |x''| 2e-9 <= 0.7 * 2e-9 = 1.4e-9 m/s
    assert after[0] == pytest.approx(before[0], abs=1e-10)
    assert after[1] == pytest.approx(before[1], abs=3e-9)
    late = np.linspace(3.0, 4.0, 101)
    _, f, f_dot = ch.frequency(late)
    assert np.all(f == 4.0) and np.all(f_dot == 0.0)
    early = ch.frequency(np.array([-1.0]))
    assert early[1][0] == 1.0 and early[0][0] == pytest.approx(-2 * np.pi, rel=1e-15)
