"""Reference trajectories: position, velocity and acceleration at the sample instants.

One-dimensional references (one axis) live here; 2-D paths for the gantry
are in :mod:`servogantry.simulation.paths`. Every reference is a frozen
:class:`~servogantry.models.base.Params` model whose ``sample(t)`` gives
``[yd, yd', yd'']`` [m, m/s, m/s^2] at the sample instants ``t`` [s]; the
kinds of ``TRAJECTORIES`` are what a scenario file names in
``trajectory: {kind: ..., ...}``.

One module per family:

- ``base``: :class:`Trajectory`, the base, and :func:`check_sample_times`;
- ``sines``: :class:`Sine`, :class:`MultiSine` and :class:`Chirp`;
- ``setpoints``: :class:`Hold` and the jerk-limited :class:`PointToPoint`;
- ``from_csv``: :class:`CsvTrajectory` and the spline fit :func:`fit_csv`.
"""

from __future__ import annotations

from servogantry.simulation.trajectories.base import Trajectory, check_sample_times
from servogantry.simulation.trajectories.from_csv import (
    MIN_CSV_SAMPLES,
    CsvFit,
    CsvTrajectory,
    fit_csv,
)
from servogantry.simulation.trajectories.setpoints import Hold, PointToPoint
from servogantry.simulation.trajectories.sines import Chirp, MultiSine, Sine

__all__ = [
    "MIN_CSV_SAMPLES",
    "TRAJECTORIES",
    "Chirp",
    "CsvFit",
    "CsvTrajectory",
    "Hold",
    "MultiSine",
    "PointToPoint",
    "Sine",
    "Trajectory",
    "check_sample_times",
    "fit_csv",
]

#: Every 1-D kind, by the name a scenario file gives it (``kind: ...``).
TRAJECTORIES: dict[str, type[Trajectory]] = {
    cls.kind: cls for cls in (Sine, PointToPoint, Hold, MultiSine, Chirp, CsvTrajectory)
}
