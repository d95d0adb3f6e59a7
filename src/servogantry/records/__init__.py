"""The reading layer: a measured record as it comes, in SI on one time grid.

Every command that takes a measured record (``identify``, ``validate``,
``frf --data``, references and paths from files) reads it here:

- :mod:`~.spec`: the record file (YAML) and the single-file shorthand;
- :mod:`~.formats`: CSV/TSV/semicolon text (:mod:`~.text`), Parquet, MATLAB
  (:mod:`~.matfile`), NI TDMS and ASAM MDF 4;
- :mod:`~.units`: logged units and gains to SI through pint;
- :mod:`~.read`: conversion, tares, clocks, combination, provenance;
- :mod:`~.derive`: the position from the velocity when a log has only that.
"""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.records.derive import integrate
    from servogantry.records.errors import DataError, DataWarning
    from servogantry.records.formats import FORMATS
    from servogantry.records.read import GAP_FACTOR, INTERPOLATION, Record, read_record, record_spec
    from servogantry.records.spec import (
        RECORD_SUFFIXES,
        FileSpec,
        RecordSpec,
        read_record_file,
        single_file,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "FORMATS",
    "GAP_FACTOR",
    "INTERPOLATION",
    "RECORD_SUFFIXES",
    "DataError",
    "DataWarning",
    "FileSpec",
    "Record",
    "RecordSpec",
    "integrate",
    "read_record",
    "read_record_file",
    "record_spec",
    "single_file",
]
