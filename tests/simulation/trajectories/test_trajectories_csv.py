"""CSV references: spline fits, file checks (from_csv.py).

Independent references: the analytic derivatives of a sampled sine for the
CSV spline and the documented low-pass response of the smoothing
parameter. The file checks of :func:`fit_csv` run for the 1-D
:class:`CsvTrajectory` and the 2-D :class:`CsvPath` alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_helpers import _write_csv

from servogantry.models.base import ParameterError
from servogantry.simulation.paths import CsvPath
from servogantry.simulation.trajectories import CsvTrajectory, Sine


def test_csv_sine_reproduces_the_analytic_derivatives(sine_csv):
    """The issue's test: velocity and acceleration of a sampled sine, stated tolerance."""
    tr = CsvTrajectory(path=str(sine_csv))  # lam = 0: interpolating cubic spline
    t = np.linspace(0.0, 4.0, 8001)
    got = tr.sample(t)
    exact = Sine(amplitude=1e-3, frequency=0.5, phase=0.7).sample(t)
    inner = (t >= 0.05) & (t <= 3.95)  # 50 samples from the ends (end effect: see below)
    peak = np.max(np.abs(exact), axis=0)  # 1e-3 m, 3.1e-3 m/s, 9.9e-3 m/s^2
    # cubic spline, h = 1 ms, w = pi rad/s: the second-derivative error is h^2 w^2 / 12 =
    # 8.2e-7 of the peak (measured 8.2e-7); position and velocity errors are higher order
    # (measured 2.5e-13 and 8.7e-13 of the peak): bounds with margin
    np.testing.assert_allclose(got[inner, 0], exact[inner, 0], rtol=0, atol=1e-12 * peak[0])
    np.testing.assert_allclose(got[inner, 1], exact[inner, 1], rtol=0, atol=1e-11 * peak[1])
    np.testing.assert_allclose(got[inner, 2], exact[inner, 2], rtol=0, atol=2e-6 * peak[2])
    # at the ends the spline's natural end condition x'' = 0 differs from the sine's
    # x''(0) = -9.9e-3 sin(0.7) m/s^2; the error decays within ~20 samples: measured
    # 5.8e-4 of the peak velocity and 0.64 of the peak acceleration at the very ends
    edge = ~inner
    assert np.max(np.abs(got[edge, 1] - exact[edge, 1])) < 1e-3 * peak[1]
    assert np.max(np.abs(got[edge, 2] - exact[edge, 2])) < 0.7 * peak[2]


def test_csv_other_column_and_path_objects(sine_csv):
    tr = CsvTrajectory(path=sine_csv, column="Y")
    assert tr.path == str(sine_csv)
    t = np.linspace(1.0, 3.0, 11)
    # interpolation at the samples' resolution (see the test above for the bounds)
    np.testing.assert_allclose(
        tr.sample(t)[:, 0], 1e-3 * np.cos(np.pi * t + 0.7), rtol=0, atol=1e-15
    )


def test_csv_holds_the_end_values_outside_the_data(sine_csv):
    tr = CsvTrajectory(path=str(sine_csv))
    inside = tr.sample([0.0, 4.0])
    out = tr.sample([-1.0, -1e-6, 4.0 + 1e-6, 10.0])
    assert np.array_equal(out[:2, 0], [inside[0, 0]] * 2)
    assert np.array_equal(out[2:, 0], [inside[1, 0]] * 2)
    assert np.all(out[:, 1:] == 0.0)


def test_csv_smoothing_parameter_is_the_documented_low_pass(tmp_path):
    h, fc = 1e-3, 5.0
    t = np.arange(4001) * h
    path = _write_csv(tmp_path / "f.csv", {"t": t, "x": np.sin(2 * np.pi * fc * t)})
    lam = 1.0 / (h * (2 * np.pi * fc) ** 4)
    got = CsvTrajectory(path=str(path), lam=lam).sample(t[1000:3000])[:, 0]
    # |H(f_c)| = 1 / (1 + 1) = 1/2 (docstring of fit_csv); continuum approximation, measured 5e-10
    assert np.max(np.abs(got)) == pytest.approx(0.5, abs=1e-3)


BAD_CSVS = [
    pytest.param(None, ["missing.csv", "cannot read"], id="missing-file"),
    pytest.param(
        "t,y\n0,0\n1,1\n2,2\n3,3\n4,4\n", ["no column 'x' for x (columns: t, y)"], id="no-x"
    ),
    pytest.param(
        "x,y\n0,0\n1,1\n2,2\n3,3\n4,4\n", ["no column 'time' for time (columns: x, y)"], id="no-t"
    ),
    pytest.param("t,x,y\n0,0,0\n1,1,1\n2,2,2\n", ["3 data rows", "at least 5"], id="too-few"),
    pytest.param(
        "t,x,y\n0,0,0\n1,1,1\n1,2,2\n3,3,3\n4,4,4\n",
        ["not strictly increasing at line 4 (1.0 s after 1.0 s)"],
        id="repeated-time",
    ),
    pytest.param(
        "t,x,y\n0,0,0\n2,1,1\n1,2,2\n3,3,3\n4,4,4\n",
        ["not strictly increasing at line 4 (1.0 s after 2.0 s)"],
        id="decreasing-time",
    ),
    pytest.param(
        "t,x,y\n0,0,0\n1,nan,1\n2,2,2\n3,3,3\n4,4,4\n",
        ["x (column 'x') at line 3 is nan", "must be finite"],
        id="nan-position",
    ),
    pytest.param(
        "t,x,y\n0,0,0\n1,1,1\n2,abc,2\n3,3,3\n4,4,4\n",
        ["line 4, column 'x' has 'abc': expected a number"],
        id="not-a-number",
    ),
    pytest.param(
        "t,x,y\ninf,0,0\n1,1,1\n2,2,2\n3,3,3\n4,4,4\n",
        ["time (column 't') at line 2 is inf", "finite"],
        id="infinite-time",
    ),
    pytest.param("", ["bad.csv: the file is empty"], id="empty-file"),
]


@pytest.mark.parametrize(("text", "expected"), BAD_CSVS)
@pytest.mark.parametrize("cls", [CsvTrajectory, CsvPath])
def test_bad_csv_files_give_clear_errors(tmp_path, cls, text, expected):
    path = tmp_path / "missing.csv"
    if text is not None:
        path = tmp_path / "bad.csv"
        path.write_text(text)
    with pytest.raises(ParameterError) as err:
        cls(path=str(path))
    message = str(err.value)
    assert cls.__name__ in message and path.name in message
    for part in expected:
        assert part in message, message


def test_csv_path_needs_a_y_column(tmp_path):
    path = _write_csv(tmp_path / "x.csv", {"t": np.arange(6.0), "x": np.zeros(6)})
    CsvTrajectory(path=str(path))  # fine in 1-D
    with pytest.raises(ParameterError, match="no column 'y' for y"):
        CsvPath(path=str(path))
