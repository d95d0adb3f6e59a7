"""MATLAB ``.mat`` data files: a numeric vector per column.

A ``.mat`` file holds the columns as variables, each a real numeric vector
(``n x 1`` or ``1 x n``, any numeric class), all of one length; their names
are the column names (``time``, ``position``, ..., or any names a record's
column map gives, :mod:`~servogantry.records.spec`). A column may also be a
field of a struct, ``log.time`` or ``out.signals.pos``, and a column or row of
a matrix, ``data(:,2)`` or ``data(2,:)`` (counted from 1, as in MATLAB), the
two combined too: ``log.y(:,1)``. Other variables are ignored unless named. Files
of MATLAB v4 to v7 (``save -v7``, ``scipy.io.savemat``) are read with
:func:`scipy.io.loadmat`; v7.3 files are HDF5 and need the optional
package h5py (else :class:`~servogantry.records.errors.DataError`
says to save with ``-v7`` or to install h5py). The file is checked (regular
file, size) by :func:`~servogantry.models.files.check_data_file` first.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.models.base import ParameterError
from servogantry.models.files import DATA_MAX_BYTES, check_data_file
from servogantry.records.errors import DataError

__all__ = ["MAX_VALUES", "NUMERIC_CLASSES", "check_size", "read_mat"]

#: MATLAB classes read as numbers.
NUMERIC_CLASSES = frozenset(
    {"double", "single", *(f"{s}int{b}" for s in ("", "u") for b in (8, 16, 32, 64))}
)

#: Most values read from one file (1 GiB of float64).
MAX_VALUES = DATA_MAX_BYTES // 8

#: name -> (shape, MATLAB class) of a file's variables.
Inventory = dict[str, tuple[tuple[int, ...], str]]


def _v5(path: Path) -> tuple[Inventory, Callable[[list[str]], dict[str, np.ndarray]]]:
    from scipy.io import loadmat, whosmat

    inventory = {name: (tuple(shape), cls) for name, shape, cls in whosmat(path)}

    def load(names: list[str]) -> dict[str, np.ndarray]:
        raw = loadmat(path, variable_names=names, squeeze_me=False, mat_dtype=False)
        return {n: np.asarray(raw[n]) for n in names}

    return inventory, load


def _v73(path: Path) -> tuple[Inventory, Callable[[list[str]], dict[str, np.ndarray]]]:
    try:
        import h5py
    except ImportError:
        raise DataError(
            f"{path.name}: a MATLAB v7.3 (HDF5) .mat file, which needs the optional package "
            "h5py: install it (pip install h5py), or save the file as v7 in MATLAB "
            "(save(..., '-v7'))"
        ) from None

    inventory: Inventory = {}
    with h5py.File(path, "r") as f:
        for name, obj in f.items():
            if name.startswith("#"):  # MATLAB's references group
                continue
            if isinstance(obj, h5py.Dataset):
                cls = obj.attrs.get("MATLAB_class", b"")
                cls = cls.decode() if isinstance(cls, bytes) else str(cls)
                if not cls and obj.dtype.kind in "fiu":
                    cls = "double"
                inventory[name] = (tuple(obj.shape[::-1]), cls)  # MATLAB order
            else:
                inventory[name] = ((1, 1), "struct")

    def load(names: list[str]) -> dict[str, np.ndarray]:
        with h5py.File(path, "r") as f:
            return {n: np.asarray(f[n][()]) for n in names}

    return inventory, load


#: A variable, its struct fields and a matrix column or row: ``log.data(:,2)``.
_REF = re.compile(
    r"^(?P<top>[A-Za-z]\w*)(?P<fields>(?:\.[A-Za-z]\w*)*)"
    r"(?:\(\s*(?P<rows>:|\d+)\s*,\s*(?P<cols>:|\d+)\s*\))?$"
)


def _walk(path: Path, major: int, ref: str, match: re.Match) -> np.ndarray:
    """The array a struct-field / matrix-index reference names."""
    top, fields = match["top"], [f for f in match["fields"].split(".") if f]
    if major == 2:
        import h5py

        with h5py.File(path, "r") as f:
            obj = f[top]
            for name in fields:
                if not isinstance(obj, h5py.Group) or name not in obj:
                    have = ", ".join(k for k in obj) if isinstance(obj, h5py.Group) else "none"
                    raise DataError(f"{path.name}: {ref}: no field {name!r} (fields: {have})")
                obj = obj[name]
            if not isinstance(obj, h5py.Dataset):
                raise DataError(f"{path.name}: {ref} is a struct, not numbers (fields: "
                                f"{', '.join(obj)})")  # fmt: skip
            check_size(path, int(np.prod(obj.shape)), ref)  # the declared size, before reading
            arr = np.asarray(obj[()]).T  # HDF5 stores MATLAB arrays transposed
    else:
        from scipy.io import loadmat

        try:
            obj = loadmat(path, variable_names=[top], simplify_cells=True)[top]
        except MemoryError:
            raise DataError(f"{path.name}: {top} does not fit in memory as declared") from None
        for name in fields:
            if not isinstance(obj, dict) or name not in obj:
                have = ", ".join(obj) if isinstance(obj, dict) else "none"
                raise DataError(f"{path.name}: {ref}: no field {name!r} (fields: {have})")
            obj = obj[name]
        if isinstance(obj, dict):
            raise DataError(f"{path.name}: {ref} is a struct, not numbers (fields: "
                            f"{', '.join(obj)})")  # fmt: skip
        arr = np.asarray(obj)
    if arr.dtype.kind not in "fiu" or np.iscomplexobj(arr):
        raise DataError(f"{path.name}: {ref} is {arr.dtype}: must be real numbers")
    rows, cols = match["rows"], match["cols"]
    if rows is not None:
        if (rows == ":") == (cols == ":"):
            raise DataError(f"{path.name}: {ref}: index one column (:,k) or one row (k,:)")
        arr = np.atleast_2d(arr)
        k, axis = (int(cols), 1) if rows == ":" else (int(rows), 0)
        if not 1 <= k <= arr.shape[axis]:
            raise DataError(f"{path.name}: {ref}: index {k} outside 1 to {arr.shape[axis]} "
                            f"({'x'.join(map(str, arr.shape))} array)")  # fmt: skip
        arr = arr[:, k - 1] if axis == 1 else arr[k - 1, :]
    if sum(d > 1 for d in arr.shape) > 1:
        raise DataError(f"{path.name}: {ref} is a {'x'.join(map(str, arr.shape))} array: name "
                        "one column, e.g. (:,1)")  # fmt: skip
    return arr.astype(np.float64).ravel()


def check_size(path: Path, values: int, what: str = "the columns") -> None:
    """Refuse a declared size beyond :data:`MAX_VALUES` before anything is allocated."""
    if values > MAX_VALUES:
        raise DataError(
            f"{path.name}: {what} declare {values:,} values ({values * 8 / 2**30:.3g} GiB as "
            f"float64), more than the limit of {MAX_VALUES:,} (1 GiB): a damaged file, or a "
            "record to cut into parts"
        )


def _describe(shape: tuple[int, ...], cls: str) -> str:
    return "text" if cls == "char" else f"{'x'.join(map(str, shape)) or 'scalar'} {cls}"


def read_mat(
    path: str | Path, names: Mapping[str, str | Sequence[str]], required: Collection[str] = ()
) -> pd.DataFrame:
    """The named variables of a ``.mat`` file as a table.

    Parameters
    ----------
    path : str or Path
        The ``.mat`` file.
    names : mapping
        Quantity -> variable name, or the names to try in order; the variables
        of the ``required`` quantities must exist, the others are read if present.
    required : collection of str
        The quantities whose variables must exist.

    Returns
    -------
    pandas.DataFrame
        One column per variable read, named as the variable, float64;
        ``attrs["chosen"]`` maps each quantity found to the variable read.

    Raises
    ------
    DataError
        Not a readable ``.mat`` file, a v7.3 file without h5py, a required
        variable missing (listing the file's variables), a variable that is
        not a real numeric vector, or vectors of different lengths.
    """
    path = Path(path)
    try:
        check_data_file(path, "data file")
    except ParameterError as err:
        raise DataError(str(err)) from None
    from scipy.io.matlab import matfile_version

    try:
        major, _ = matfile_version(str(path))
    except Exception as err:  # scipy raises several types for a non-MAT file
        raise DataError(f"{path.name}: not a MATLAB .mat file ({str(err)[:300]})") from None
    try:
        inventory, load = _v73(path) if major == 2 else _v5(path)
    except DataError:
        raise
    except Exception as err:
        raise DataError(f"{path.name}: cannot read as a .mat file ({str(err)[:300]})") from None
    held = ", ".join(f"{n} ({_describe(*v)})" for n, v in inventory.items()) or "none"
    wanted: dict[str, str] = {}
    walked: dict[str, np.ndarray] = {}
    chosen: dict[str, str] = {}
    for column, candidates in names.items():
        if isinstance(candidates, str):
            candidates = (candidates,)
        # the first candidate the file holds (a plain name, or a struct/matrix reference)
        var = next(
            (
                c
                for c in candidates
                if (m := _REF.match(c.replace(" ", ""))) and m["top"] in inventory
            ),
            candidates[0],
        )
        match = _REF.match(var.replace(" ", ""))
        if match and (match["fields"] or match["rows"]) and match["top"] in inventory:
            walked[var] = _walk(path, major, var, match)
            chosen[column] = var
            continue
        if var not in inventory:
            if column in required:
                raise DataError(
                    f"{path.name}: no variable {var!r} for column {column!r} (variables: "
                    f"{held}); name it in the column map ({column}: VARIABLE)"
                )
            continue
        shape, cls = inventory[var]
        if cls not in NUMERIC_CLASSES or sum(d > 1 for d in shape) > 1 or len(shape) > 2:
            raise DataError(
                f"{path.name}: variable {var!r} (column {column!r}) is {_describe(shape, cls)}: "
                f"must be a real numeric vector (n x 1 or 1 x n) of class "
                f"{', '.join(sorted(NUMERIC_CLASSES))}"
            )
        wanted[column] = var
        chosen[column] = var
    lengths = {var: int(np.prod(inventory[var][0])) for var in wanted.values()}
    check_size(path, sum(lengths[v] for v in dict.fromkeys(wanted.values())))
    lengths.update({var: arr.size for var, arr in walked.items()})
    if len(set(lengths.values())) > 1:
        raise DataError(
            f"{path.name}: the column vectors differ in length "
            f"({', '.join(f'{v}: {n}' for v, n in lengths.items())}): every column needs one "
            "value per sample"
        )
    try:
        arrays = load(list(dict.fromkeys(wanted.values())))
    except Exception as err:
        raise DataError(f"{path.name}: cannot read as a .mat file ({str(err)[:300]})") from None
    for var, arr in arrays.items():
        if np.iscomplexobj(arr) or arr.dtype.kind not in "fiu":
            raise DataError(f"{path.name}: variable {var!r} is {arr.dtype}: must be real numbers")
    out = {var: arr.astype(np.float64).ravel() for var, arr in arrays.items()}
    frame = pd.DataFrame({**out, **walked})
    frame.attrs["chosen"] = chosen
    return frame
