"""Delimited text logs as they come: metadata lines, header or none, a units row.

A vendor's CSV, TSV, semicolon or whitespace-separated file (UTF-8, an optional
byte-order mark, ``\n``, ``\r\n`` or lone ``\r`` line ends) is read in two
passes. The first looks at the head of the file (at most :data:`HEAD_LINES`
lines) and finds, for each candidate delimiter (``,``, tab, ``;``, runs of
blanks; with ``;``, tab or blanks a decimal comma too), the data block at the
end of the head: its width is the commonest field count of the last 50 lines
holding a number, and it runs up over the lines of that width with at least one
number (so that a bad value inside the data is reported at its line) to its
first line of numbers only. The delimiter whose block is longest wins (then one
of more than one column, then the widest, then a decimal point), and the data
start at that block's first line. Of the lines before it (blank and ``#`` lines
passed over), the nearest ones of the data's width that are all text are the
header: a *names row* has non-empty, distinct entries; a text row of the same
width below it is a *units row* (its entries are the columns' labelled units).
Without a names row the columns are ``#1``, ``#2``, ...; everything above is
free-text metadata. Refused, naming the line: a line of numbers only, of
another width, just above the data (a broken data line); a line of the data's
width, numbers only, above the header (a second table: sessions appended); a
lone number in the metadata (a version, a rate) is fine. ``skip_rows`` (lines
before the header, or before the data when ``header_rows`` is 0) and
``header_rows`` (0, 1 names, 2 names and units) override the detection and
these checks. The second pass parses the data lines with pandas from a handle
positioned at the first of them and names the first line (1-based, as an
editor shows it) with another number of fields or a value that is not a number.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from servogantry.records.errors import DataError

__all__ = ["HEAD_LINES", "TextLayout", "detect_layout", "read_text_table"]

#: Lines of the head looked at to detect the layout.
HEAD_LINES = 400
#: Bytes of the head looked at, at most.
HEAD_BYTES = 1 << 20
#: Fewest numeric lines that make a data block.
MIN_DATA_LINES = 3
#: pandas' message for a line with too many fields.
_RAGGED = re.compile(r"Expected (?P<expected>\d+) fields in line (?P<line>\d+), saw (?P<saw>\d+)")
_DELIMITERS = {",": "comma", "\t": "tab", ";": "semicolon", " ": "blanks"}


@dataclass(frozen=True)
class TextLayout:
    """Where a text file's data, header and units row are (:func:`detect_layout`).

    Attributes
    ----------
    delimiter : str
        ``","``, ``"\\t"``, ``";"`` or ``" "`` (runs of blanks).
    decimal : str
        ``"."`` or ``","``.
    data_line : int
        0-based index of the first data line.
    width : int
        Fields per data line.
    names : tuple of str
        Column names (``#1``, ... without a names row).
    units : tuple of str
        The units row's entries ("" without one).
    metadata : tuple of str
        The free-text lines above the header (at most 20, for provenance).
    comments : tuple of str
        The ``#`` lines above the data (a servogantry file's first holds its
        JSON metadata).
    """

    delimiter: str
    decimal: str
    data_line: int
    width: int
    names: tuple[str, ...]
    units: tuple[str, ...] = ()
    metadata: tuple[str, ...] = field(default_factory=tuple)
    comments: tuple[str, ...] = field(default_factory=tuple)

    def describe(self) -> str:
        """One line for messages and provenance."""
        head = "a names row" + (" and a units row" if any(self.units) else "")
        if self.names[0] == "#1" and not any(self.units):
            head = "no header row"
        return (
            f"{_DELIMITERS[self.delimiter]}-separated, decimal {self.decimal!r}, {self.width} "
            f"columns, {head}, data from line {self.data_line + 1}"
        )


def _split(line: str, delimiter: str) -> list[str]:
    if delimiter == " ":
        fields = line.split()
    else:
        fields = next(csv.reader([line], delimiter=delimiter, skipinitialspace=True), [])
        fields = [f.strip() for f in fields]
    return fields


def _drop_trailing(lines: list[list[str]]) -> list[list[str]]:
    """Without the empty last field that a trailing delimiter gives the data lines."""
    tail = [f for f in lines if f][-50:]
    if len(tail) >= MIN_DATA_LINES and all(len(f) > 1 and f[-1] == "" for f in tail):
        return [f[:-1] if f and f[-1] == "" else f for f in lines]
    return lines


def _is_number(text: str, decimal: str) -> bool:
    if decimal == ",":
        if "." in text:
            return False
        text = text.replace(",", ".")
    try:
        float(text)
    except ValueError:
        return False
    return text.strip() != ""


def _data_like(fields: list[str], width: int, decimal: str) -> bool:
    return len(fields) == width and any(_is_number(f, decimal) for f in fields)


def _numeric_run(lines: list[list[str]], decimal: str) -> tuple[int, int]:
    """(first line, width) of the data block that ends the head; (len, 0) if none.

    Going up from the last line, the block holds the lines of the data's width
    with at least one number (so that a bad value or an empty field inside the
    data is reported at its line, not taken for the header); it starts at its
    first line that is all numbers.
    """
    end = len(lines)
    while end > 0 and not lines[end - 1]:
        end -= 1
    if end == 0:
        return len(lines), 0
    # the data's width: the commonest field count of the last lines (one ragged line at
    # the end of the head is then reported, not taken for the width)
    counts = [len(f) for f in lines[:end][-50:] if f and any(_is_number(x, decimal) for x in f)]
    if not counts:
        return len(lines), 0
    width = max(set(counts), key=counts.count)
    i = end
    if len(lines[end - 1]) != width:
        i = end - 1  # the block still ends at the last line: read_text_table refuses it
        while i > 0 and (not lines[i - 1] or _data_like(lines[i - 1], width, decimal)):
            i -= 1
        while i < end and not (lines[i] and all(_is_number(f, decimal) for f in lines[i])):
            i += 1
        return (i, width) if i < end else (len(lines), 0)
    while i > 0 and (not lines[i - 1] or _data_like(lines[i - 1], width, decimal)):
        i -= 1
    while i < end and not (lines[i] and all(_is_number(f, decimal) for f in lines[i])):
        i += 1
    return (i, width) if i < end else (len(lines), 0)


def _head(path: Path) -> tuple[list[str], bool]:
    # universal newlines (\n, \r\n, \r): the lines counted here are those readline gives
    with path.open(encoding="utf-8-sig", newline=None) as fh:
        text = fh.read(HEAD_BYTES)
        at_end = fh.read(1) == ""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines = lines[:-1]
    if not at_end and lines:
        lines = lines[:-1]  # the last line may be cut
    if len(lines) > HEAD_LINES:
        lines, at_end = lines[:HEAD_LINES], False
    return lines, at_end


def _is_names(fields: list[str], width: int, decimal: str) -> bool:
    return (
        len(fields) == width
        and all(f and not _is_number(f, decimal) for f in fields)
        and len(set(fields)) == width
    )


def _is_text_row(fields: list[str], width: int, decimal: str) -> bool:
    return len(fields) == width and not all(_is_number(f, decimal) for f in fields if f)


def detect_layout(
    path: Path, *, skip_rows: int | None = None, header_rows: int | None = None
) -> TextLayout:
    """The layout of a delimited text file (module docstring).

    Parameters
    ----------
    path : Path
        The file (UTF-8, checked by the caller).
    skip_rows : int, optional
        Lines before the header (or the data, with ``header_rows = 0``).
    header_rows : int, optional
        0 (no header), 1 (names), 2 (names, then units).

    Returns
    -------
    TextLayout

    Raises
    ------
    DataError
        No block of at least 3 numeric lines, or overrides that point at
        lines that are not what they say (naming the line).
    """
    raw, _ = _head(path)
    if not raw:
        raise DataError(f"{path.name}: the file is empty")
    best = None
    for delimiter in _DELIMITERS:
        decimals = (".",) if delimiter == "," else (".", ",")
        for decimal in decimals:
            lines = [_split(s, delimiter) if s.strip() else [] for s in raw]
            lines = _drop_trailing(lines)
            if skip_rows is not None:
                start = skip_rows + (header_rows or 0)
                width = len(lines[start]) if start < len(lines) else 0
                numeric = start < len(lines) and all(_is_number(f, decimal) for f in lines[start])
                first = start if numeric else len(lines)
            else:
                first, width = _numeric_run(lines, decimal)
            count = len(lines) - first
            score = (count, width > 1, width, decimal == ".")
            if width and (best is None or score > best[0]):
                best = (score, delimiter, decimal, first, width, lines)
    if best is not None:
        _, delimiter, decimal, first, width, lines = best
        header = [i for i in range(first) if lines[i] and not raw[i].lstrip().startswith("#")]
        if skip_rows is None and header and all(_is_number(f, decimal) for f in lines[header[-1]]):
            i = header[-1]
            raise DataError(
                f"{path.name}: line {i + 1} has {len(lines[i])} fields, the data lines after it "
                f"{width}: every data line needs the same fields (or, if the lines above line "
                f"{first + 1} are not data, give skip_rows in a record file)"
            )
    if best is None or best[0][0] < min(MIN_DATA_LINES, len(raw)):
        where = f"line {skip_rows + (header_rows or 0) + 1}" if skip_rows is not None else ""
        raise DataError(
            f"{path.name}: no block of numeric data lines found{' at ' + where if where else ''}"
            f" (looked at {len(raw)} lines, delimiters comma, tab, semicolon, blanks): a data "
            "file needs one sample per line, numbers separated by one of those"
        )
    names: list[str] | None = None
    units: list[str] = []
    if header_rows is not None:
        rows = header[-header_rows:] if header_rows else []
        if len(rows) < header_rows:
            raise DataError(
                f"{path.name}: header_rows {header_rows}: the data start at line {first + 1} "
                f"with {len(header)} non-blank line(s) above"
            )
        for i in rows:
            if len(lines[i]) != width:
                raise DataError(
                    f"{path.name}: line {i + 1} has {len(lines[i])} fields, the data "
                    f"{width}: a header row needs one entry per column"
                )
        if header_rows >= 1:
            names = lines[rows[0]]
        if header_rows == 2:
            units = lines[rows[1]]
        used = len(rows)
    else:
        used = 0
        near = header[-2:]
        pair = len(near) == 2 and _is_names(lines[near[0]], width, decimal)
        if pair and _is_text_row(lines[near[1]], width, decimal):
            names, units, used = lines[near[0]], lines[near[1]], 2
        elif near and _is_names(lines[near[-1]], width, decimal):
            names, used = lines[near[-1]], 1
    if names is None:
        names = [f"#{k}" for k in range(1, width + 1)]
    if len(set(names)) != len(names):
        raise DataError(f"{path.name}: the header row repeats a column name ({names})")
    meta_lines = header[: len(header) - used] if used else header
    # a line of the data's width, all numbers, above the table: a second table (appended)
    numeric = [
        i
        for i in meta_lines
        if len(lines[i]) == width and all(_is_number(f, decimal) for f in lines[i])
    ]
    if skip_rows is None and numeric:
        start = header[len(header) - used] if used else first
        raise DataError(
            f"{path.name}: line {numeric[0] + 1} holds a row of numbers above the table that "
            f"starts at line {start + 1} (data from line {first + 1}): the file holds more than "
            "one table (sessions appended?); cut it into one file per table, or give skip_rows "
            "in a record file"
        )
    return TextLayout(
        delimiter=delimiter,
        decimal=decimal,
        data_line=first,
        width=width,
        names=tuple(names),
        units=tuple(units) if units else ("",) * width,
        metadata=tuple(raw[i][:200] for i in meta_lines[:20]),
        comments=tuple(raw[i] for i in range(first) if raw[i].lstrip().startswith("#")),
    )


def _parse(fh, sep: str, layout: TextLayout, path: Path):
    """The data lines from the open file ``fh`` (at the first one) as text columns."""
    import pandas as pd

    try:
        return pd.read_csv(  # every column: a line with too many fields is refused
            fh,
            sep=sep,
            header=None,
            decimal=layout.decimal,
            skip_blank_lines=False,
            skipinitialspace=True,
            dtype=str,
            keep_default_na=False,
            na_filter=False,
            engine="c",
            on_bad_lines="error",
        )
    except pd.errors.ParserError as err:
        found = _RAGGED.search(str(err))  # pandas counts from the first data line
        what = (
            f"line {layout.data_line + int(found['line'])} has {found['saw']} fields, the data "
            f"lines before it {found['expected']}"
            if found
            else str(err)[:200]
        )
        raise DataError(
            f"{path.name}: {what}: every data line needs the same fields ({layout.describe()})"
        ) from None
    except (pd.errors.EmptyDataError, ValueError) as err:
        raise DataError(f"{path.name}: cannot read the data lines ({str(err)[:200]})") from None


def read_text_table(path: Path, layout: TextLayout, wanted: list[str]) -> dict[str, np.ndarray]:
    """The data lines' columns ``wanted`` (names of ``layout.names``) as float64.

    Raises
    ------
    DataError
        A line with another number of fields, or a value that is not a
        number (naming the line, 1-based, and the column).
    """
    import pandas as pd

    index = [layout.names.index(n) for n in wanted]
    sep = r"\s+" if layout.delimiter == " " else layout.delimiter
    with path.open(encoding="utf-8-sig", newline=None) as fh:
        for _ in range(layout.data_line):  # the lines counted as the head counts them
            fh.readline()
        frame = _parse(fh, sep, layout, path)
    # a file whose last lines are blank: drop them (and only them)
    blank = (frame.apply(lambda c: c.str.strip()) == "").all(axis=1).to_numpy()
    end = len(blank)
    while end > 0 and blank[end - 1]:
        end -= 1
    frame = frame.iloc[:end]
    out: dict[str, np.ndarray] = {}
    if frame.shape[1] < layout.width:
        raise DataError(f"{path.name}: the data lines have {frame.shape[1]} fields, the head "
                        f"{layout.width} ({layout.describe()})")  # fmt: skip
    for name, k in zip(wanted, index, strict=True):
        raw = frame[k]
        text = raw.str.strip()
        if layout.decimal == ",":
            text = text.str.replace(",", ".", regex=False)
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64)
        bad = np.flatnonzero(np.isnan(values) & ~text.str.lower().isin(["nan"]).to_numpy())
        if bad.size:
            row = int(bad[0])
            shown = raw.iloc[row]
            what = (
                "is empty"
                if not isinstance(shown, str) or not shown.strip()
                else (f"has {shown!r}")
            )
            raise DataError(
                f"{path.name}: line {layout.data_line + row + 1}, column {name!r} {what}: "
                f"expected a number (decimal {layout.decimal!r})"
                + (f" (and {bad.size - 1} more lines)" if bad.size > 1 else "")
            )
        out[name] = values
    return out
