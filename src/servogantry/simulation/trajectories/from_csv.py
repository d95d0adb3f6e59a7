"""References from CSV files: read, check, spline-fit, sample.

:func:`fit_csv` reads and checks a file of sampled positions and fits the
smoothing splines (shared with the 2-D
:class:`~servogantry.simulation.paths.CsvPath`); :class:`CsvTrajectory` is
the 1-D reference built on it.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydantic import Field, field_validator, model_validator

from servogantry.simulation.trajectories.base import Trajectory, check_sample_times

#: Fewest rows a CSV trajectory may have (the smoothing spline needs 5).
MIN_CSV_SAMPLES = 5


@dataclass(frozen=True)
class CsvFit:
    """Smoothing splines through the sampled positions of a CSV file.

    Attributes
    ----------
    t : ndarray, shape (m,)
        The file's time stamps [s], strictly increasing.
    raw : ndarray, shape (m, k)
        The file's positions [m], one column per axis.
    smoothed : ndarray, shape (m, k)
        The splines at ``t`` [m] (equal to ``raw`` when ``lam = 0``).
    splines : tuple
        Per column ``(x(t), x'(t), x''(t))`` as :class:`scipy.interpolate.BSpline`.
    """

    t: np.ndarray
    raw: np.ndarray
    smoothed: np.ndarray
    splines: tuple

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity, acceleration of every column at ``t``.

        Before the first and after the last time stamp the end positions
        are held with zero velocity and acceleration.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Sample instants [s].

        Returns
        -------
        ndarray, shape (n, k, 3)
            ``[:, column, (position [m], velocity [m/s], acceleration [m/s^2])]``.
        """
        out = np.zeros((t.size, len(self.splines), 3))
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        ti = t[inside]
        for j, (x, v, a) in enumerate(self.splines):
            out[inside, j, 0] = x(ti)
            out[inside, j, 1] = v(ti)
            out[inside, j, 2] = a(ti)
            out[t < self.t[0], j, 0] = self.smoothed[0, j]
            out[t > self.t[-1], j, 0] = self.smoothed[-1, j]
        return out


def _read_columns(
    path: str, columns: tuple[str, ...], units: tuple[tuple[str, str], ...] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """Time and position columns of a record (servogantry.records), SI, validated."""
    from servogantry.records import DataError, read_record

    quantities = {"time": "s", **dict.fromkeys(columns, "m")}
    wanted = ("time", *columns)
    try:
        record = read_record(path, quantities, required=set(wanted), units=dict(units))
    except DataError as err:
        raise ValueError(str(err)) from None
    n = record.columns["time"].size
    if n < MIN_CSV_SAMPLES:
        raise ValueError(
            f"{record.source}: {n} data rows: at least {MIN_CSV_SAMPLES} samples are needed"
        )
    missing = [c for c in wanted if c not in record.columns]
    if missing:
        raise ValueError(f"{record.source}: column {', '.join(missing)} missing")
    return record.columns["time"], np.column_stack([record.columns[c] for c in columns])


@functools.lru_cache(maxsize=16)
def _fit_csv_cached(
    path: str,
    columns: tuple[str, ...],
    lam: float | None,
    stamp: tuple[int, int],
    units: tuple[tuple[str, str], ...] = (),
) -> CsvFit:
    from scipy.interpolate import make_smoothing_spline

    t, raw = _read_columns(path, columns, units)
    splines = []
    for j in range(raw.shape[1]):
        spline = make_smoothing_spline(t, raw[:, j], lam=lam)
        splines.append((spline, spline.derivative(1), spline.derivative(2)))
    smoothed = np.column_stack([s[0](t) for s in splines])
    for arr in (t, raw, smoothed):
        arr.flags.writeable = False  # shared through the cache
    return CsvFit(t=t, raw=raw, smoothed=smoothed, splines=tuple(splines))


def fit_csv(
    path: str, columns: tuple[str, ...], lam: float | None = None, units: dict | None = None
) -> CsvFit:
    """Read, validate and spline-fit a file of sampled positions.

    The file is read by the reading layer (:func:`servogantry.records.read_record`):
    any format it knows (CSV, TSV, semicolon text with metadata lines, Parquet,
    MATLAB, TDMS, MDF 4), or a record file (``.yaml``) that names the columns,
    their units and gains. A data file names (case-insensitively) a time column
    ``t`` or ``time`` [s] and the position columns [m] in its header row (or as
    ``#N`` in a record file). Checks: readable, columns present, at least
    ``MIN_CSV_SAMPLES`` rows, every value a finite number, time strictly
    increasing, no gap (each message names the file, column and line). Each position column
    gets the cubic smoothing spline of
    :func:`scipy.interpolate.make_smoothing_spline`, which minimises
    ``sum_i (x_i - x(t_i))^2 + lam int x''(t)^2 dt``. For samples spaced
    ``h`` apart this acts as the low-pass filter
    ``1 / (1 + (f / f_c)^4)`` with ``f_c = (lam h)^(-1/4) / (2 pi)``, so
    ``lam = 1 / (h (2 pi f_c)^4)`` keeps content below ``f_c`` [Hz] (e.g.
    h = 1 ms, f_c = 20 Hz: lam = 4.0e-6 s^3). Results are cached per
    (path, columns, lam, file modification time and size).

    Parameters
    ----------
    path : str
        The CSV file.
    columns : tuple of str
        Position column names, lower case (``("x",)`` or ``("x", "y")``).
    units : dict, optional
        Logged units of a data file's columns, ``{"time": "ms", "x": "mm"}``
        (any unit pint knows); default SI.
    lam : float or None
        Smoothing parameter [s^3], >= 0: 0 interpolates, larger is
        smoother; None chooses it by generalised cross-validation (slow:
        seconds for a few thousand rows).

    Returns
    -------
    CsvFit

    Raises
    ------
    ValueError
        The message names the file, the column and the data row.
    """
    try:
        st = os.stat(path)
    except OSError as err:
        raise ValueError(f"file {path!r}: cannot read ({err.strerror or err})") from None
    stamp = (st.st_mtime_ns, st.st_size)
    return _fit_csv_cached(path, tuple(columns), lam, stamp, tuple(sorted((units or {}).items())))


class CsvTrajectory(Trajectory):
    """Sampled positions from a CSV file, smoothed by a spline.

    The file (at most 1 GiB; any format of :mod:`servogantry.records`, or a
    record file) has one row per set-point:

    ========== ====== ======== ==========================================
    column     unit   required meaning
    ========== ====== ======== ==========================================
    ``t``      s      yes      time stamps, strictly increasing; any
                               spacing (uniform not needed)
    ``x``      m      yes      reference position; another name with
                               ``column`` (e.g. ``y``)
    ========== ====== ======== ==========================================

    Header names are matched case-insensitively (surrounding spaces
    ignored); other columns are ignored. At least 5 rows, every value a
    finite number; units SI unless ``units`` says otherwise (see
    :func:`fit_csv` for the checks, run at construction, and their messages). Between the
    samples the reference is the cubic smoothing spline through them
    (``lam = 0``: it passes through every sample); velocity and
    acceleration are its derivatives. Outside the file's time range the
    end positions are held with zero velocity and acceleration (so velocity
    steps there unless the data start and end at rest).

    Parameters
    ----------
    path : str
        The CSV file (relative paths: to the working directory).
    column : str
        Position column used, e.g. ``"x"`` or ``"y"`` (case-insensitive).
    units : dict
        Logged units, ``{"time": "ms", "x": "mm"}`` (any unit pint knows);
        default SI. A record file (``path: run.yaml``) gives them per file.
    lam : float or None
        Smoothing parameter [s^3], >= 0: 0 (default) interpolates the
        samples (for clean, planned positions), ``1 / (h (2 pi f_c)^4)``
        filters noisy ones above about ``f_c`` [Hz] (``h`` the sample
        spacing, see :func:`fit_csv`); None chooses it by generalised
        cross-validation (slow for long files).
    """

    kind: ClassVar[str] = "csv"
    path: str
    column: str = "x"
    lam: float | None = Field(0.0, ge=0, description="smoothing parameter [s^3]")
    units: dict[str, str] = Field(default_factory=dict, description="logged units")

    @field_validator("path", mode="before")
    @classmethod
    def _path_like(cls, v):
        return os.fspath(v) if isinstance(v, os.PathLike) else v

    @model_validator(mode="after")
    def _readable(self) -> CsvTrajectory:
        self.fit()
        return self

    def fit(self) -> CsvFit:
        """The file's data and splines (cached; see :func:`fit_csv`).

        Returns
        -------
        CsvFit
        """
        return fit_csv(self.path, (self.column.strip().lower(),), self.lam, self.units)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample instants [s]; finite, non-decreasing.

        Returns
        -------
        ndarray, shape (n, 3)
            ``[yd, yd', yd'']`` [m, m/s, m/s^2].
        """
        t = check_sample_times(t, "CsvTrajectory.sample")
        return self.fit().evaluate(t)[:, 0, :]
