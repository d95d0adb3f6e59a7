"""The one safe reader of user files: bytes, decoding, size, YAML structure.

Every file a user hands to servogantry (scenario, ``--params``, sweep and
fault files; identification data and CSV references) goes through this
module before anything parses it, so that a bad file always ends in a
:class:`~servogantry.models.base.ParameterError` naming the file (and the
line or key), never in a traceback, a hang or a memory blow-up:

* the path must be a regular file (links are followed): a directory, a
  device such as ``/dev/zero``, a FIFO or a socket is refused before it is
  opened for reading;
* its size must not exceed :data:`YAML_MAX_BYTES` (1 MiB) for YAML files
  or :data:`DATA_MAX_BYTES` (1 GiB) for data files, checked before reading
  (and the read itself stops at the limit);
* the text must be UTF-8 (a UTF-8 byte-order mark is accepted); anything
  else is reported with line and byte offset of the first bad byte;
* YAML is parsed with a safe loader (``1e-3`` is read as a float), and the
  document is checked before it is turned into Python objects: nesting at
  most :data:`MAX_DEPTH` (50) levels deep, at most :data:`MAX_NODES`
  (50 000) values with every alias counted at its full expansion (a
  "billion laughs" file is refused in a fraction of a second), no alias to
  a structure containing itself, every mapping key a string (else the
  message names its path, ``axis.1``), no key given twice in one mapping
  (the message gives both lines).
"""

from __future__ import annotations

import codecs
import os
import stat
from pathlib import Path
from typing import Any

from servogantry.models.base import ParameterError, describe_value
from servogantry.models.yaml_safe import MAX_DEPTH, MAX_NODES, load_yaml_text

__all__ = [
    "DATA_MAX_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "YAML_MAX_BYTES",
    "check_data_file",
    "check_regular_file",
    "check_utf8_file",
    "load_yaml_text",
    "read_text_file",
    "read_yaml_file",
    "read_yaml_mapping",
]

#: Largest YAML file read [bytes]: scenario, parameter, sweep and fault files are kilobytes.
YAML_MAX_BYTES = 2**20
#: Largest data file read [bytes] (identification CSV/Parquet, CSV references).
DATA_MAX_BYTES = 2**30


def _where(what: str, path: str | Path) -> str:
    return f"{what} {describe_value(str(path), limit=200)}"


def _kind_of(mode: int) -> str | None:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def _check_stat(st: os.stat_result, where: str, max_bytes: int) -> None:
    kind = _kind_of(st.st_mode)
    if kind is not None:
        raise ParameterError(f"{where}: is {kind}, not a regular file")
    if st.st_size > max_bytes:
        raise ParameterError(
            f"{where}: {st.st_size} bytes, more than the limit of {max_bytes} bytes "
            f"({max_bytes / 2**20:g} MiB) for this kind of file"
        )


def check_regular_file(path: str | Path, what: str, max_bytes: int) -> os.stat_result:
    """Refuse a path that is missing, not a regular file or larger than ``max_bytes``.

    Links are followed (a link to ``/dev/zero`` is a character device).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        How messages name it (e.g. ``"scenario file"``).
    max_bytes : int
        Size limit [bytes].

    Returns
    -------
    os.stat_result

    Raises
    ------
    ParameterError
        Naming the file and the reason.
    """
    where = _where(what, path)
    try:
        st = os.stat(path)
    except (OSError, ValueError) as err:  # ValueError: a NUL byte in the path
        reason = getattr(err, "strerror", None) or str(err)
        raise ParameterError(f"{where}: cannot read ({reason})") from None
    _check_stat(st, where, max_bytes)
    return st


def _read_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    where = _where(what, path)
    check_regular_file(path, what, max_bytes)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as err:
        raise ParameterError(f"{where}: cannot read ({err.strerror or err})") from None
    try:
        _check_stat(os.fstat(fd), where, max_bytes)  # replaced since the check?
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as err:
        raise ParameterError(f"{where}: cannot read ({err.strerror or err})") from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise ParameterError(f"{where}: more than the limit of {max_bytes} bytes")
    return b"".join(chunks)


def _decode_error(where: str, data: bytes, offset: int, line_base: int = 0) -> ParameterError:
    line = line_base + data.count(b"\n", 0, offset) + 1
    hint = "save it as UTF-8"
    if data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
        hint = "it looks like UTF-16: save it as UTF-8"
    return ParameterError(
        f"{where}: not UTF-8 text: byte 0x{data[offset]:02x} at line {line} (byte offset "
        f"{offset}) is not valid UTF-8; {hint}"
    )


def _decode(data: bytes, where: str) -> str:
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    elif data[:4] in (codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE):
        raise ParameterError(f"{where}: UTF-32 text is not supported: save it as UTF-8")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise _decode_error(where, data, err.start) from None
    nul = text.find("\0")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        raise ParameterError(
            f"{where}: a NUL character at line {line}: a binary file, or UTF-16 text "
            "(save it as UTF-8)"
        )
    return text


def read_text_file(path: str | Path, what: str, max_bytes: int = YAML_MAX_BYTES) -> str:
    """The text of a user file: checked (regular file, size), read, decoded as UTF-8.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        How messages name it.
    max_bytes : int
        Size limit [bytes]; default :data:`YAML_MAX_BYTES`.

    Returns
    -------
    str
        Without a UTF-8 byte-order mark.

    Raises
    ------
    ParameterError
        Missing, not a regular file, too large, not UTF-8 or containing NUL.
    """
    return _decode(_read_bytes(path, what, max_bytes), _where(what, path))


def check_utf8_file(path: str | Path, what: str, max_bytes: int = DATA_MAX_BYTES) -> None:
    """Check a (large) data file like :func:`read_text_file`, streaming, in bounded memory.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        How messages name it.
    max_bytes : int
        Size limit [bytes]; default :data:`DATA_MAX_BYTES`.

    Raises
    ------
    ParameterError
        Missing, not a regular file, too large, not UTF-8 or containing NUL.
    """
    where = _where(what, path)
    check_regular_file(path, what, max_bytes)
    decoder = codecs.getincrementaldecoder("utf-8")()
    offset, lines, first = 0, 0, True
    try:
        with open(path, "rb") as fh:
            while chunk := fh.read(1 << 20):
                if first and chunk[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
                    raise _decode_error(where, chunk, 0)
                first = False
                try:
                    decoder.decode(chunk)
                except UnicodeDecodeError as err:
                    raise _decode_error(where, chunk, err.start, lines) from None
                if b"\0" in chunk:
                    nul = chunk.index(b"\0")
                    line = lines + chunk.count(b"\n", 0, nul) + 1
                    raise ParameterError(
                        f"{where}: a NUL byte at line {line} (byte offset {offset + nul}): a "
                        "binary file, or UTF-16 text (save it as UTF-8)"
                    )
                lines += chunk.count(b"\n")
                offset += len(chunk)
                if offset > max_bytes:
                    raise ParameterError(f"{where}: more than the limit of {max_bytes} bytes")
            decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        raise ParameterError(f"{where}: not UTF-8 text: the file ends inside a character") from None
    except OSError as err:
        raise ParameterError(f"{where}: cannot read ({err.strerror or err})") from None


#: Data files read as binary (not decoded as text).
BINARY_DATA_SUFFIXES = frozenset({".parquet", ".pq", ".mat", ".tdms", ".mf4", ".mdf"})


def check_data_file(path: str | Path, what: str, max_bytes: int = DATA_MAX_BYTES) -> None:
    """Check a data file before a parser reads it: a regular file within ``max_bytes``,
    and, for a ``.csv`` (any other text), UTF-8 (:func:`check_utf8_file`).

    Parameters
    ----------
    path : str or Path
        The file; ``.parquet``/``.pq``/``.mat``/``.tdms``/``.mf4``/``.mdf`` files are
        binary (not decoded).
    what : str
        How messages name it.
    max_bytes : int
        Size limit [bytes]; default :data:`DATA_MAX_BYTES`.

    Raises
    ------
    ParameterError
        As :func:`check_regular_file` and :func:`check_utf8_file`.
    """
    if Path(path).suffix.lower() in BINARY_DATA_SUFFIXES:
        check_regular_file(path, what, max_bytes)
    else:
        check_utf8_file(path, what, max_bytes)


def read_yaml_file(path: str | Path, what: str) -> Any:
    """A YAML user file, read with :func:`read_text_file` and :func:`load_yaml_text`.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        How messages name it (e.g. ``"fault file"``).

    Returns
    -------
    Any
        The document (None for an empty file).
    """
    return load_yaml_text(read_text_file(path, what, YAML_MAX_BYTES), _where(what, path))


def read_yaml_mapping(path: str | Path, what: str) -> dict:
    """A YAML file's top-level mapping (see :func:`read_yaml_file`).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        How error messages name the file (e.g. ``"scenario file"``).

    Returns
    -------
    dict
        Empty for an empty file; ``ParameterError`` when unreadable, invalid
        or not a mapping.
    """
    data = read_yaml_file(path, what)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterError(
            f"{_where(what, path)}: top level must be a mapping of keys, not "
            f"{type(data).__name__} {describe_value(data)}"
        )
    return data
