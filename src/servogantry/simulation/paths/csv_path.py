"""A 2-D path from sampled (t, x, y) positions in a CSV file."""

from __future__ import annotations

import os
from typing import ClassVar

import numpy as np
from pydantic import Field, field_validator, model_validator

from servogantry.simulation.paths.base import Trajectory2D
from servogantry.simulation.paths.distance import check_points, nearest_on_polyline
from servogantry.simulation.trajectories import check_sample_times, fit_csv


class CsvPath(Trajectory2D):
    """Sampled (t, x, y) positions from a CSV file, spline-smoothed.

    The file (any format of :mod:`servogantry.records`, or a record file)
    has columns ``t`` [s], ``x`` and ``y`` [m] (other units with ``units``);
    the checks of :func:`servogantry.simulation.trajectories.fit_csv` run at
    construction. Each axis gets a cubic smoothing spline (velocity and
    acceleration are its derivatives); outside the file's time range the
    end points are held with zero velocity and acceleration. Contour error
    is the distance to the nearest segment of the polyline through the
    smoothed positions at the file's time stamps (the file's points when
    ``lam = 0``); reversals are found from the samples (generic
    :meth:`Trajectory2D.reversal_times`).

    Parameters
    ----------
    path : str
        The CSV file (relative paths: to the working directory).
    units : dict
        Logged units, ``{"time": "ms", "x": "mm", "y": "mm"}`` (any unit
        pint knows); default SI.
    lam : float or None
        Smoothing parameter [s^3], >= 0: 0 (default) interpolates,
        ``1 / (h (2 pi f_c)^4)`` filters above about ``f_c`` [Hz] (``h``
        the sample spacing; see ``fit_csv``); None chooses it per axis by
        generalised cross-validation (slow for long files).
    """

    kind: ClassVar[str] = "csv-path"
    path: str
    lam: float | None = Field(0.0, ge=0, description="smoothing parameter [s^3]")
    units: dict[str, str] = Field(default_factory=dict, description="logged units")

    @field_validator("path", mode="before")
    @classmethod
    def _path_like(cls, v):
        return os.fspath(v) if isinstance(v, os.PathLike) else v

    @model_validator(mode="after")
    def _readable(self) -> CsvPath:
        self.fit()
        return self

    def fit(self):
        """The file's data and splines (cached).

        Returns
        -------
        servogantry.simulation.trajectories.CsvFit
        """
        return fit_csv(self.path, ("x", "y"), self.lam, self.units)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Positions, velocities and accelerations at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 2, 3)
            ``[:, axis, (position [m], velocity [m/s], acceleration [m/s^2])]``.
        """
        t = check_sample_times(t, "CsvPath.sample")
        return self.fit().evaluate(t)

    def contour_error(self, points: np.ndarray) -> np.ndarray:
        """Distance to the sampled polyline (nearest segment).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Actual positions [m].

        Returns
        -------
        ndarray, shape (n,)
            Distance [m].
        """
        p = check_points(points, "CsvPath.contour_error")
        return nearest_on_polyline(p, self.fit().smoothed)[0]

    @property
    def natural_duration(self) -> float:
        """The file's last time stamp [s]."""
        return float(self.fit().t[-1])
