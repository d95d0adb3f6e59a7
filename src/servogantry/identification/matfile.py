"""MATLAB ``.mat`` data files: one numeric vector variable per column.

A ``.mat`` file holds the columns as top-level variables, each a real
numeric vector (``n x 1`` or ``1 x n``, any numeric class), all of one
length; their names are the column names (``time``, ``position``, ...,
or any names given a column map, :mod:`~servogantry.identification.columns`).
Other variables (scalars, text, structs) are ignored unless named. Files
of MATLAB v4 to v7 (``save -v7``, ``scipy.io.savemat``) are read with
:func:`scipy.io.loadmat`; v7.3 files are HDF5 and need the optional
package h5py (else :class:`~servogantry.identification.schema.DataError`
says to save with ``-v7`` or to install h5py). The file is checked (regular
file, size) by :func:`~servogantry.models.files.check_data_file` first.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from servogantry.identification.schema import REQUIRED_COLUMNS, DataError
from servogantry.models.base import ParameterError
from servogantry.models.files import check_data_file

__all__ = ["NUMERIC_CLASSES", "read_mat"]

#: MATLAB classes read as numbers.
NUMERIC_CLASSES = frozenset(
    {"double", "single", *(f"{s}int{b}" for s in ("", "u") for b in (8, 16, 32, 64))}
)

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


def _describe(shape: tuple[int, ...], cls: str) -> str:
    return "text" if cls == "char" else f"{'x'.join(map(str, shape)) or 'scalar'} {cls}"


def read_mat(path: str | Path, names: Mapping[str, str]) -> pd.DataFrame:
    """The named variables of a ``.mat`` file as a table.

    Parameters
    ----------
    path : str or Path
        The ``.mat`` file.
    names : mapping
        Documented column -> variable name (e.g. ``ColumnSpec.sources()``);
        the required columns' variables must exist, the others are read if
        present.

    Returns
    -------
    pandas.DataFrame
        One column per variable read, named as the variable, float64.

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
    for column, var in names.items():
        if var not in inventory:
            if column in REQUIRED_COLUMNS:
                raise DataError(
                    f"{path.name}: no variable {var!r} for column {column!r} (variables: "
                    f"{held}); name it with the column map ({column}=VARIABLE)"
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
    lengths = {var: int(np.prod(inventory[var][0])) for var in wanted.values()}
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
    return pd.DataFrame({var: arr.astype(np.float64).ravel() for var, arr in arrays.items()})
