"""The record file: what a measurement is, file by file (YAML, safe loader).

A record file describes one measurement made of one or more data files::

    files:
      - path: a3NI.csv                      # relative to the record file
        columns: {time: "#1", force: "#2"}  # a header name, or #N (1-based)
        units: {time: s, force: V}          # the logged unit of each column
        scale: {force: "-200 N/V"}          # physical = scale x logged
        tare: {force: [0.0, 0.005]}         # subtract the mean over [t0, t1) [s]
      - path: a3MR.csv
        columns: {time: Time, velocity: Analog 1}
        units: {time: ms, velocity: rpm}
        scale: {velocity: "-20 mm/rev"}
        offset: -0.004                      # [s] added to this file's clock

Each file entry (:class:`FileSpec`) names its columns for the quantities the
command reads (``time``, ``position``, ``velocity``, ``command``, ``force`` for
identification; ``time``, ``position`` or ``x``, ``y`` for references). A
quantity comes from one file; the first file's time is the record's grid
(:mod:`~servogantry.records.read`). The single-file options ``--columns`` and
``--units`` build the same description (:func:`single_file`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from pydantic import Field, field_validator, model_validator

from servogantry.models.base import ParameterError, Params
from servogantry.models.files import read_yaml_mapping
from servogantry.records.errors import DataError

__all__ = ["RECORD_SUFFIXES", "FileSpec", "RecordSpec", "read_record_file", "single_file"]

#: Suffixes of a record file.
RECORD_SUFFIXES = frozenset({".yaml", ".yml"})
#: Most files in one record.
MAX_FILES = 16


class FileSpec(Params):
    """One data file of a record.

    Parameters
    ----------
    path : str
        The data file; relative paths are relative to the record file.
    columns : dict
        Quantity -> the file's column: a header name, ``#N`` (N-th column,
        1-based) or a channel / variable name. Unmapped quantities are looked
        up under their own name.
    units : dict
        Quantity -> the unit it is logged in (any unit pint knows: ``ms``,
        ``rpm``, ``in``, ``µm``, ...). Default: the file's units row or label,
        else SI.
    scale : dict
        Quantity -> gain, ``physical = scale x logged``: a number or text with
        sign and units (``"-200 N/V"``, ``"-20 mm/rev"``, ``"0.1 um/count"``).
    tare : dict
        Quantity -> ``[t0, t1]`` [s] on the file's clock (after ``offset``):
        the mean over ``t0 <= t < t1`` is subtracted (after the scale).
    offset : float
        [s] added to this file's time; any finite value.
    sample_period : float or None
        [s], > 0: the file has no time column; sample k is at
        ``k * sample_period`` (before ``offset``).
    skip_rows : int or None
        Text files: lines before the header row (or before the data when
        ``header_rows`` is 0); default detected.
    header_rows : int or None
        Text files: 0 (none), 1 (names) or 2 (names, units); default detected.
    """

    path: str
    columns: dict[str, str] = Field(default_factory=dict)
    units: dict[str, str] = Field(default_factory=dict)
    scale: dict[str, float | str] = Field(default_factory=dict)
    tare: dict[str, tuple[float, float]] = Field(default_factory=dict)
    offset: float = 0.0
    sample_period: float | None = Field(None, gt=0.0)
    skip_rows: int | None = Field(None, ge=0, le=100_000)
    header_rows: int | None = Field(None, ge=0, le=2)

    @model_validator(mode="before")
    @classmethod
    def _plain_values(cls, data):
        # YAML gives lists; numbers may be written as ints
        if isinstance(data, dict):
            data = dict(data)
            for key in ("offset", "sample_period"):
                if isinstance(data.get(key), int) and not isinstance(data.get(key), bool):
                    data[key] = float(data[key])
            if isinstance(data.get("tare"), dict):
                data["tare"] = {
                    k: tuple(float(x) if isinstance(x, int) and not isinstance(x, bool) else x
                             for x in v) if isinstance(v, list | tuple) else v
                    for k, v in data["tare"].items()
                }  # fmt: skip
        return data

    @field_validator("path")
    @classmethod
    def _path(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must name a data file")
        return v

    @field_validator("tare")
    @classmethod
    def _windows(cls, v: dict) -> dict:
        for name, (t0, t1) in v.items():
            if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
                raise ValueError(f"tare.{name} = [{t0}, {t1}]: needs finite t0 < t1 [s]")
        return v

    @field_validator("offset")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("must be finite [s]")
        return v


class RecordSpec(Params):
    """A measurement: its files (:class:`FileSpec`), the first one's clock the grid.

    Parameters
    ----------
    files : tuple of FileSpec
        1 to 16 files.
    base : str
        Folder the files' relative paths start from (the record file's).
    source : str
        How messages and provenance name the record (the record file's name).
    from_options : bool
        Built from the ``--columns``/``--units`` shorthand (messages say so).
    """

    files: tuple[FileSpec, ...] = Field(min_length=1, max_length=MAX_FILES)
    base: str = "."
    source: str = "record"
    from_options: bool = False

    @model_validator(mode="before")
    @classmethod
    def _files(cls, data):
        if isinstance(data, dict) and isinstance(data.get("files"), list | tuple):
            files = []
            for i, f in enumerate(data["files"]):
                if isinstance(f, FileSpec):
                    files.append(f)
                elif isinstance(f, dict):
                    try:
                        files.append(FileSpec.from_dict(f))
                    except ParameterError as err:
                        raise ValueError(f"files[{i}]: {err}") from None
                else:
                    raise ValueError(f"files[{i}]: must be a mapping with at least path:")
            data = {**data, "files": tuple(files)}
        return data

    def check_quantities(self, quantities: Mapping[str, str]) -> None:
        """Refuse a column, unit, scale or tare for a quantity the reader does not know."""
        known = ", ".join(quantities)
        owner: dict[str, int] = {}
        for i, f in enumerate(self.files):
            for key in ("columns", "units", "scale", "tare"):
                for name in getattr(f, key):
                    if name not in quantities:
                        raise DataError(
                            f"{self.source}: files[{i}] ({f.path}): {key}.{name}: not a "
                            f"quantity here; the quantities are {known}"
                        )
            for name in f.columns:
                if name != "time" and name in owner:
                    raise DataError(
                        f"{self.source}: {name} is mapped in files[{owner[name]}] and "
                        f"files[{i}]: each quantity comes from one file"
                    )
                owner.setdefault(name, i)
            for key in ("units", "scale", "tare"):
                for name in getattr(f, key):
                    if name not in f.columns and i > 0:
                        raise DataError(f"{self.source}: files[{i}] ({f.path}): {key}.{name} "
                                        f"without columns.{name}")  # fmt: skip
            if f.sample_period is not None and "time" in f.columns:
                raise DataError(f"{self.source}: files[{i}] ({f.path}): sample_period and "
                                "columns.time: give one of the two")  # fmt: skip

    def file_path(self, f: FileSpec) -> Path:
        """The data file's path (relative paths from :attr:`base`)."""
        p = Path(f.path).expanduser()
        return p if p.is_absolute() else Path(self.base) / p


def read_record_file(path: str | Path) -> RecordSpec:
    """Read a record file (YAML, safe loader, size and nesting limits).

    Parameters
    ----------
    path : str or Path
        The record file (``.yaml``); its data files' relative paths start from
        its folder.

    Returns
    -------
    RecordSpec

    Raises
    ------
    DataError
        Unreadable YAML, unknown keys, bad values (naming the key and the
        allowed range).
    """
    path = Path(path)
    try:
        raw = read_yaml_mapping(path, "record file")  # its messages name the file
        if "files" not in raw:
            raise DataError(f"{path.name}: a record file needs files: (a list of data files, "
                            "each with path:)")  # fmt: skip
        extra = sorted(set(raw) - {"files"})
        if extra:
            raise DataError(f"{path.name}: unknown key(s) {', '.join(extra)}; a record file "
                            "has files: only")  # fmt: skip
        files = raw["files"]
        if not isinstance(files, list) or not 1 <= len(files) <= MAX_FILES:
            raise DataError(f"{path.name}: files must be a list of 1 to {MAX_FILES} data files, "
                            "each a mapping with at least path:")  # fmt: skip
        entries = []
        for i, f in enumerate(files):
            if not isinstance(f, dict):
                raise DataError(f"{path.name}: files[{i}] must be a mapping with at least path:")
            try:
                entries.append(FileSpec.from_dict(f))
            except ParameterError as err:
                detail = str(err).removeprefix("invalid parameters:").strip()
                raise DataError(f"{path.name}: files[{i}]: {detail}") from None
        return RecordSpec(files=tuple(entries), base=str(path.parent), source=path.name)
    except ParameterError as err:
        text = str(err)
        raise DataError(text if path.name in text[:200] else f"{path.name}: {text}") from None


def single_file(
    path: str | Path,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
) -> RecordSpec:
    """The record of one data file with a column map and units (``--columns``, ``--units``).

    Parameters
    ----------
    path : str or Path
        The data file.
    columns : mapping, optional
        Quantity -> the file's column (a header name or ``#N``).
    units : mapping, optional
        Quantity -> its logged unit (any unit pint knows).

    Returns
    -------
    RecordSpec
        With ``from_options`` set (messages then name the options).

    Raises
    ------
    DataError
        A map or units that are not text.
    """
    path = Path(path)
    try:
        f = FileSpec(path=str(path), columns=dict(columns or {}), units=dict(units or {}))
        return RecordSpec(files=(f,), base=".", source=path.name, from_options=True)
    except ParameterError as err:
        raise DataError(str(err)) from None
