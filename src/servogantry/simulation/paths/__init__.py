"""Two-dimensional reference paths for the X-Y gantry.

Every path is a frozen :class:`~servogantry.models.base.Params` model with

- ``sample(t)``: an (n, 2, 3) array ``[:, axis, k]``, axis 0 = x and
  1 = y, k = 0, 1, 2 for position [m], velocity [m/s] and acceleration
  [m/s^2] at the instants ``t`` [s];
- ``contour_error(points)``: the distance [m] from each actual point to the
  desired *path* (geometric, not the time-synchronous error);
- ``reversal_times(t)``: the instants where the reference velocity of
  either axis changes sign (for the quadrant-glitch metric of
  :func:`servogantry.simulation.contour.contour_metrics`);
- ``natural_duration``: the time [s] by which one traversal is complete
  (a scenario duration covering it), or None.

The kinds of ``TRAJECTORIES_2D`` are what a scenario file names:
``trajectory: {kind: circle, radius: 2e-3, frequency: 0.5}``,
``{kind: lissajous, ...}``, ``{kind: csv-path, path: run.csv}`` or a line-and-arc
path ``{kind: path, start: [0, 0], segments: [{type: line, end: [4e-3, 0]},
{type: arc, center: [4e-3, 1e-3], sweep: 1.5707963267948966}, ...],
feed: 0.01}`` (what :func:`square` and :func:`star` build; it serialises back
to the same mapping with ``{"kind": p.kind, **p.model_dump()}``).

One module per concept:

- ``base``: :class:`Trajectory2D` and the generic reversal search;
- ``distance``: distances from points to segments, arcs and polylines;
- ``circle``, ``lissajous``: the analytic curves;
- ``segments``: line and arc segments and their geometry;
- ``segment_path``: :class:`SegmentPath`, a feed-rate profile along them;
- ``builders``: :func:`square` and :func:`star`;
- ``csv_path``: :class:`CsvPath`, sampled positions from a file.
"""

from __future__ import annotations

from servogantry.simulation.paths.base import (
    REVERSAL_MERGE_TIME,
    REVERSAL_ZERO_FRACTION,
    Trajectory2D,
)
from servogantry.simulation.paths.builders import square, star
from servogantry.simulation.paths.circle import Circle
from servogantry.simulation.paths.csv_path import CsvPath
from servogantry.simulation.paths.lissajous import LISSAJOUS_VERTICES, Lissajous
from servogantry.simulation.paths.segment_path import SegmentPath
from servogantry.simulation.paths.segments import (
    CORNER_ANGLE_TOLERANCE,
    ArcSegment,
    LineSegment,
    Segment,
)

__all__ = [
    "CORNER_ANGLE_TOLERANCE",
    "LISSAJOUS_VERTICES",
    "REVERSAL_MERGE_TIME",
    "REVERSAL_ZERO_FRACTION",
    "TRAJECTORIES_2D",
    "ArcSegment",
    "Circle",
    "CsvPath",
    "LineSegment",
    "Lissajous",
    "Segment",
    "SegmentPath",
    "Trajectory2D",
    "square",
    "star",
]

TRAJECTORIES_2D: dict[str, type[Trajectory2D]] = {
    cls.kind: cls for cls in (Circle, SegmentPath, Lissajous, CsvPath)
}
