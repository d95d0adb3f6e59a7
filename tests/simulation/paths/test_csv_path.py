"""CSV path: contour error (paths/csv_path.py).

References: the file's own samples, segment midpoints and points offset
along the chord's normal (the distance then known exactly).
"""

from __future__ import annotations

import numpy as np
from path_offsets import OFFSETS

from servogantry.simulation.paths import CsvPath


def test_csv_path_contour_error_is_the_distance_to_its_polyline(tmp_path):
    t = np.arange(2001) * 1e-3
    x, y = 2e-3 * np.cos(np.pi * t), 2e-3 * np.sin(np.pi * t)
    path = tmp_path / "circle.csv"
    np.savetxt(path, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="")
    ref = CsvPath(path=str(path))
    vertices = np.column_stack([x, y])
    # zero at its own samples and at segment midpoints, up to the interpolating spline's
    # rounding of mm-scale values (ulp 4.3e-19 m)
    np.testing.assert_allclose(ref.contour_error(vertices), 0.0, atol=2e-18)
    mid = 0.5 * (vertices[:-1] + vertices[1:])
    np.testing.assert_allclose(ref.contour_error(mid), 0.0, atol=2e-18)
    # normal offsets of the segment midpoints (the chord's normal): exactly d
    chord = vertices[1:] - vertices[:-1]
    normal = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.hypot(*chord.T)[:, None]
    for d in OFFSETS:
        got = ref.contour_error(mid[100:-100] + d * normal[100:-100])
        np.testing.assert_allclose(got, abs(d), rtol=0, atol=4e-18)  # rounding, mm scale
