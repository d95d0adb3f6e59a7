"""One file of a record, in any supported format, as named columns.

:func:`read_columns` reads the columns a record names from one file:

=================== ===================================================================
suffix              reader
=================== ===================================================================
``.csv .tsv .txt``  :mod:`~servogantry.records.text` (metadata lines, header detection)
``.dat .asc``       the same
``.parquet .pq``    pyarrow (metadata ``servogantry`` in the schema kept)
``.mat``            :mod:`~servogantry.records.matfile` (v4-v7 scipy, v7.3 h5py)
``.tdms``           npTDMS (optional extra ``tdms``): channels ``group/channel`` or
                    ``channel``; the time of a waveform channel from its ``wf_increment``
``.mf4 .mdf``       asammdf (optional extra ``mdf``): channels by name, time from the master
=================== ===================================================================

A column is named by the file's header name (exact, else the one that matches
ignoring case and blanks) or as ``#N``, the N-th column counted from 1. The
labelled unit of a column (a units row, TDMS ``unit_string``, MDF channel unit)
comes along for :mod:`~servogantry.records.read` to use or check.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.models.files import check_data_file
from servogantry.records.errors import DataError

__all__ = ["FORMATS", "OWN_TIME_FORMATS", "FileColumns", "read_columns", "resolve_column"]

TEXT_SUFFIXES = frozenset({".csv", ".tsv", ".txt", ".dat", ".asc"})
#: Format of each suffix.
FORMATS: dict[str, str] = {
    **{s: "text" for s in sorted(TEXT_SUFFIXES)},
    ".parquet": "parquet",
    ".pq": "parquet",
    ".mat": "mat",
    ".tdms": "tdms",
    ".mf4": "mdf",
    ".mdf": "mdf",
}

#: Formats whose channels carry their own time base.
OWN_TIME_FORMATS = frozenset({"tdms", "mdf"})


@dataclass
class FileColumns:
    """The columns read from one file.

    Attributes
    ----------
    values : dict
        Quantity -> float64 samples, as logged.
    labels : dict
        Quantity -> the unit the file labels it with ("" when none).
    names : dict
        Quantity -> the file's name of the column.
    own_time : ndarray or None
        The file's own time base [s] (TDMS waveform, MDF master), if any.
    layout : str
        How the file was read, for provenance.
    metadata : dict
        A servogantry file's JSON metadata (empty otherwise).
    """

    values: dict[str, np.ndarray]
    labels: dict[str, str] = field(default_factory=dict)
    names: dict[str, str] = field(default_factory=dict)
    own_time: np.ndarray | None = None
    layout: str = ""
    metadata: dict = field(default_factory=dict)
    first_line: int | None = None

    def where(self, row: int) -> str:
        """How messages name sample ``row`` (0-based): its line in a text file."""
        return (
            f"line {self.first_line + row + 1}"
            if self.first_line is not None
            else (f"sample {row + 1}")
        )


def _json(raw) -> dict:
    try:
        return meta if isinstance(meta := json.loads(raw), dict) else {}
    except (ValueError, RecursionError, TypeError):
        return {}


def resolve_column(ref: str, names: Sequence[str], where: str) -> str | None:
    """The file's column that ``ref`` names (``#N`` or a name); None if absent.

    Raises
    ------
    DataError
        ``#N`` out of range, or a name that matches several columns.
    """
    ref = ref.strip()
    if ref.startswith("#") and ref[1:].isdigit():
        k = int(ref[1:])
        if not 1 <= k <= len(names):
            raise DataError(f"{where}: column {ref}: the file has {len(names)} columns (#1 to "
                            f"#{len(names)})")  # fmt: skip
        return names[k - 1]
    if ref in names:
        return ref
    folded = [n for n in names if " ".join(str(n).split()).lower() == " ".join(ref.split()).lower()]
    if len(folded) > 1:
        raise DataError(f"{where}: column {ref!r} matches {folded}: name it exactly")
    return folded[0] if folded else None


#: The remedy for a missing column, by how the columns were named.
HINTS = {
    "record": "name it in the record's columns ({q}: NAME or #N)",
    "options": "map it with --columns {q}=COLUMN (#N for the N-th column)",
}


def _pick(
    refs: Mapping[str, Sequence[str]], names: Sequence[str], required: set[str], where: str,
    hint: str = "record",
) -> dict[str, str]:  # fmt: skip
    """Quantity -> the file's column, for every quantity found."""
    out = {}
    for quantity, candidates in refs.items():
        for ref in candidates:
            hit = resolve_column(ref, names, where)
            if hit is not None:
                out[quantity] = hit
                break
        else:
            if quantity in required:
                shown = ", ".join(map(str, names[:40])) + (" ..." if len(names) > 40 else "")
                raise DataError(
                    f"{where}: no column {candidates[0]!r} for {quantity} (columns: {shown}); "
                    + HINTS[hint].format(q=quantity)
                )
    return out


def _text(path: Path, refs, required, options, hint) -> FileColumns:
    from servogantry.records.text import detect_layout, read_text_table

    layout = detect_layout(path, **options)
    chosen = _pick(refs, layout.names, required, path.name, hint)
    values = read_text_table(path, layout, list(dict.fromkeys(chosen.values())))
    meta = {}
    if layout.comments and layout.comments[0].startswith("# {"):
        meta = _json(layout.comments[0][2:])
    labels = {q: layout.units[layout.names.index(c)] for q, c in chosen.items()}
    return FileColumns(
        values={q: values[c] for q, c in chosen.items()},
        labels=labels,
        names=chosen,
        layout=layout.describe(),
        metadata=meta,
        first_line=layout.data_line,
    )


def _parquet(path: Path, refs, required, options, hint) -> FileColumns:
    import pyarrow.parquet as pq

    try:
        pf = pq.ParquetFile(path)
        names = list(pf.schema_arrow.names)
        chosen = _pick(refs, names, required, path.name, hint)
        table = pf.read(columns=list(dict.fromkeys(chosen.values())))
        raw = (pf.schema_arrow.metadata or {}).get(b"servogantry")
    except DataError:
        raise
    except Exception as err:  # pyarrow raises several types
        raise DataError(f"{path.name}: cannot read as Parquet ({str(err)[:300]})") from None
    values = {}
    for q, c in chosen.items():
        col = table.column(c)
        try:
            values[q] = col.to_numpy(zero_copy_only=False).astype(np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{path.name}: column {c!r} ({col.type}) is not numeric") from None
    return FileColumns(values=values, names=chosen, layout="Parquet",
                       metadata=_json(raw) if raw else {})  # fmt: skip


def _mat(path: Path, refs, required, options, hint) -> FileColumns:
    from servogantry.records.matfile import read_mat

    frame = read_mat(path, {q: tuple(c) for q, c in refs.items()}, required)
    chosen = frame.attrs["chosen"]
    return FileColumns(
        values={q: frame[v].to_numpy() for q, v in chosen.items()}, names=chosen, layout="MATLAB"
    )


def _optional(module: str, extra: str, path: Path):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise DataError(
            f"{path.name}: reading {path.suffix} files needs the optional package "
            f'{module.split(".")[0]}: pip install "servogantry[{extra}]"'
        ) from None


def _same_base(times: dict[str, np.ndarray], path: Path) -> np.ndarray | None:
    first = None
    for name, t in times.items():
        if first is None:
            first = (name, t)
        elif t.shape != first[1].shape or not np.array_equal(t, first[1]):
            raise DataError(
                f"{path.name}: channels {first[0]!r} ({first[1].size} samples) and {name!r} "
                f"({t.size} samples) have different time bases: list the file once more in "
                "the record for the channels of each rate"
            )
    return None if first is None else first[1]


def _tdms(path: Path, refs, required, options, hint) -> FileColumns:
    from servogantry.records.matfile import check_size

    nptdms = _optional("nptdms", "tdms", path)
    try:
        tdms = nptdms.TdmsFile.open(path)  # metadata only; channels read on demand
    except Exception as err:
        raise DataError(f"{path.name}: cannot read as TDMS ({str(err)[:300]})") from None
    with tdms:
        return _tdms_channels(path, tdms, refs, required, hint, check_size)


def _tdms_channels(path, tdms, refs, required, hint, check_size) -> FileColumns:
    channels = {}
    for group in tdms.groups():
        for ch in group.channels():
            channels[f"{group.name}/{ch.name}"] = ch
    plain = {}
    for full, ch in channels.items():
        plain.setdefault(ch.name, []).append(full)
    names = list(channels) + [n for n, fulls in plain.items() if len(fulls) == 1]
    folded = {}
    for n, fulls in plain.items():
        folded.setdefault(n.lower(), []).extend(fulls)
    for q, candidates in refs.items():
        if q not in required:  # an optional quantity under an ambiguous name: not read
            continue
        for ref in candidates:
            groups = folded.get(ref.strip().lower(), ())
            if len(groups) > 1 and ref not in channels:
                raise DataError(f"{path.name}: channel {ref!r} is in several groups "
                                f"({', '.join(groups)}): name it as group/channel")  # fmt: skip
    chosen = _pick(refs, names, required, path.name, hint)
    chosen = {q: c if c in channels else plain[c][0] for q, c in chosen.items()}
    check_size(path, sum(len(channels[c]) for c in set(chosen.values())))
    values, labels, times = {}, {}, {}
    for q, c in chosen.items():
        ch = channels[c]
        try:
            values[q] = np.asarray(ch[:], dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{path.name}: channel {c!r} is not numeric") from None
        labels[q] = str(ch.properties.get("unit_string", ""))
        if q != "time" and "wf_increment" in ch.properties:
            times[c] = np.asarray(ch.time_track(), dtype=np.float64)
    own = _same_base(times, path)
    if own is not None and "time" not in chosen:
        chosen["time"] = "the channels' time base (wf_increment)"
    return FileColumns(values=values, labels=labels, names=chosen, layout="TDMS", own_time=own)


def _mdf(path: Path, refs, required, options, hint) -> FileColumns:
    from servogantry.records.matfile import check_size

    asammdf = _optional("asammdf", "mdf", path)
    try:
        mdf = asammdf.MDF(path)
    except Exception as err:
        raise DataError(f"{path.name}: cannot read as MDF ({str(err)[:300]})") from None
    try:
        return _mdf_channels(path, mdf, refs, required, hint, check_size)
    except DataError:
        raise
    except Exception as err:  # asammdf's own exceptions for a damaged or odd file
        raise DataError(f"{path.name}: cannot read as MDF ({str(err)[:300]})") from None
    finally:
        mdf.close()


def _mdf_channels(path, mdf, refs, required, hint, check_size) -> FileColumns:
    masters = dict(mdf.masters_db)  # group -> index of its master (time) channel
    entries = {
        name: [(g, c) for g, c in where if masters.get(g) != c]
        for name, where in mdf.channels_db.items()
    }
    entries = {name: where for name, where in entries.items() if where}  # masters: the time
    chosen = _pick(refs, list(entries), required, path.name, hint)
    values, labels, times = {}, {}, {}
    for q, c in list(chosen.items()):
        if len(entries[c]) > 1 and q not in required:
            del chosen[q]  # an optional quantity under a name several groups hold: not read
            continue
        if len(entries[c]) > 1:
            groups = ", ".join(str(g) for g, _ in entries[c])
            raise DataError(f"{path.name}: channel {c!r} is in data groups {groups}: the file "
                            "holds it several times; export the one you mean")  # fmt: skip
        group, index = entries[c][0]
        check_size(path, int(mdf.groups[group].channel_group.cycles_nr), f"channel {c!r}")
        sig = mdf.get(c, group=group, index=index)
        try:
            values[q] = np.asarray(sig.samples, dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{path.name}: channel {c!r} is not numeric") from None
        labels[q] = str(sig.unit or "")
        if q != "time":
            times[c] = np.asarray(sig.timestamps, dtype=np.float64)
    own = _same_base(times, path)
    if own is not None and "time" not in chosen:
        chosen["time"] = "the channels' master (time) channel"
    return FileColumns(values=values, labels=labels, names=chosen, layout="MDF", own_time=own)


_READERS = {"text": _text, "parquet": _parquet, "mat": _mat, "tdms": _tdms, "mdf": _mdf}


def read_columns(
    path: Path,
    refs: Mapping[str, Sequence[str]],
    required: set[str],
    *,
    skip_rows: int | None = None,
    header_rows: int | None = None,
    hint: str = "record",
) -> FileColumns:
    """Read the columns ``refs`` names from one file.

    Parameters
    ----------
    path : Path
        The file; its suffix chooses the reader (:data:`FORMATS`).
    refs : mapping
        Quantity -> the column names to try in order (``#N`` or names).
    required : set of str
        Quantities that must be found.
    skip_rows, header_rows : int, optional
        Text files: override the layout detection (:mod:`~.text`).
    hint : str
        ``"record"`` or ``"options"``: the remedy a missing column's message gives.

    Returns
    -------
    FileColumns

    Raises
    ------
    DataError
        No such file, an unknown format, an unreadable file, a required
        column missing (listing the file's columns), columns of unequal length.
    """
    suffix = path.suffix.lower()
    if not path.exists():
        raise DataError(f"{path}: no such file")
    if suffix not in FORMATS:
        raise DataError(f"{path.name}: unknown data format {suffix!r}; the formats are "
                        f"{', '.join(FORMATS)}")  # fmt: skip
    try:
        check_data_file(path, "data file")
    except ParameterError as err:
        raise DataError(str(err)) from None
    kind = FORMATS[suffix]
    if kind != "text" and (skip_rows is not None or header_rows is not None):
        raise DataError(f"{path.name}: skip_rows and header_rows apply to text files only")
    options = {"skip_rows": skip_rows, "header_rows": header_rows}
    out = _READERS[kind](path, refs, required, options, hint)
    lengths = {q: v.size for q, v in out.values.items()}
    if len(set(lengths.values())) > 1:
        raise DataError(f"{path.name}: the columns differ in length ({lengths})")
    return out
