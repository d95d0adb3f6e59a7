"""The result of one run: time, named signals (layout (time, signal)), status, parameters."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from servogantry.about import package_version

if TYPE_CHECKING:
    import pandas as pd  # on first use: 0.3 s to import

#: Signals every run logs, at the sample instants t_k, in SI units.
CORE_SIGNALS: tuple[str, ...] = (
    "reference",  # yd [m]
    "reference_velocity",  # yd' [m/s]
    "reference_acceleration",  # yd'' [m/s^2]
    "position",  # true x1 [m]
    "velocity",  # true x2 [m/s]
    "z",  # true bristle deflection [m]
    "friction_force",  # true F_f [N]
    "disturbance",  # d [N]
    "command",  # applied u after saturation [V]
    "measured_position",  # encoder output seen by the controller [m]
    "velocity_estimate",  # [m/s]
    "error",  # x1 - yd [m]
)

#: SI unit of each of :data:`CORE_SIGNALS` (the axis labels of :meth:`SimulationResult.plot`).
SIGNAL_UNITS: dict[str, str] = {
    "reference": "m",
    "reference_velocity": "m/s",
    "reference_acceleration": "m/s²",
    "position": "m",
    "velocity": "m/s",
    "z": "m",
    "friction_force": "N",
    "disturbance": "N",
    "command": "V",
    "measured_position": "m",
    "velocity_estimate": "m/s",
    "error": "m",
}


def signal_label(name: str) -> str:
    """``"name [unit]"``: the unit of a core signal (:data:`SIGNAL_UNITS`) or of a built-in
    controller's signal (its law's ``FIELD_DOCS``); a signal of unknown unit keeps its name."""
    if name in SIGNAL_UNITS:
        return f"{name} [{SIGNAL_UNITS[name]}]"
    from servogantry.controllers.registry import LAW_MODULES

    for module in LAW_MODULES.values():
        doc = getattr(module, "FIELD_DOCS", {}).get(name, "")
        if name in getattr(module, "SIGNALS", ()) and "[" in doc:
            return f"{name} [{doc.rsplit('[', 1)[1].split(']', 1)[0]}]"
    return name


class Status(enum.IntEnum):
    """Outcome of a run; ``str(status)`` and ``print(status)`` give the name (``OK``), the one
    spelling used in ``metrics.json``, trace metadata and sweep results."""

    OK = 0
    NON_FINITE_STATE = 1
    POSITION_LIMIT = 2
    NON_FINITE_COMMAND = 3
    COMMAND_LIMIT = 4

    @property
    def message(self) -> str:
        return {
            Status.OK: "finished",
            Status.NON_FINITE_STATE: "diverged: plant state became NaN or inf",
            Status.POSITION_LIMIT: "position limit reached: position beyond position_limit",
            Status.NON_FINITE_COMMAND: "diverged: controller returned NaN or inf",
            Status.COMMAND_LIMIT: "diverged: controller command beyond command_limit",
        }[self]

    def __str__(self) -> str:
        return self.name

    def __format__(self, spec: str) -> str:
        return format(self.name, spec)


#: Parquet writer options of the traces: lossless float64, byte-stream-split + zstd (about
#: 60 % of the raw size, several times faster than the dictionary default for float signals);
#: columns with few distinct values (the quantised encoder output, constant signals) take a
#: dictionary instead (:func:`parquet_options`).
PARQUET_OPTIONS = {"compression": "zstd", "compression_level": 3, "write_statistics": False}


#: Evenly spaced samples of a column looked at first: when nearly all of them differ (a
#: continuous signal), the column is taken to have many distinct values without counting
#: them all (the choice decides the encoding only, never what is stored).
DISTINCT_PROBE = 4096


def parquet_options(columns: dict[str, np.ndarray]) -> dict:
    """Writer options of :meth:`SimulationResult.to_parquet` for these columns: a dictionary
    for a column with fewer distinct values than a quarter of its samples."""

    def few_distinct(v: np.ndarray) -> bool:
        probe = v[:: max(1, v.size // DISTINCT_PROBE)]
        if not probe.size or np.unique(probe).size > 0.9 * probe.size:
            return False
        return np.unique(v).size * 4 < v.size

    few = [c for c, v in columns.items() if few_distinct(v)]
    return {
        **PARQUET_OPTIONS,
        "use_dictionary": few,
        "column_encoding": {c: "BYTE_STREAM_SPLIT" for c in columns if c not in few},
    }


@dataclass
class SimulationResult:
    """One run.

    Attributes
    ----------
    time : array, shape (n,)
        Sample instants [s].
    signals : array, shape (n, m)
        Signal values; column j is ``signal_names[j]`` (SI units).
    signal_names : tuple of str
        ``CORE_SIGNALS`` then the controller's internal signals.
    status : Status
        ``Status.OK`` or why the run stopped early (what ran is kept).
    params : dict
        Every parameter of the run (plant, friction, sensor with its seed,
        controller, trajectory, ...): enough to reproduce it exactly.
    stats : dict
        ``rhs_evaluations``, ``wall_seconds`` (includes numba compilation on
        the first call of a process), ``samples``, ``min_substeps``.
    version : str
        servogantry version that produced the run.
    """

    time: np.ndarray
    signals: np.ndarray
    signal_names: tuple[str, ...]
    status: Status
    params: dict
    stats: dict
    version: str = field(default_factory=package_version)

    @property
    def success(self) -> bool:
        return self.status == Status.OK

    @property
    def message(self) -> str:
        """What happened; a position-limit stop says which limit and when."""
        if self.status == Status.POSITION_LIMIT:
            limit = self.params.get("position_limit")
            at = float(self.time[-1]) + float(self.params.get("Ts", 0.0)) if self.time.size else 0.0
            what = "position limit"
            if isinstance(limit, int | float):
                what = f"position limit {limit:g} m"
            return (
                f"{what} reached at t = {at:.4g} s (|position| beyond position_limit: a "
                "safety stop, not necessarily a divergence)"
            )
        return self.status.message

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[:, self.signal_names.index(name)]
        except ValueError:
            raise KeyError(
                f"no signal {name!r}; available: {', '.join(self.signal_names)}"
            ) from None

    def to_pandas(self) -> pd.DataFrame:
        """Signals as a DataFrame indexed by ``time`` [s]; metadata in ``df.attrs``."""
        import pandas as pd

        df = pd.DataFrame(self.signals, columns=list(self.signal_names))
        df.index = pd.Index(self.time, name="time")
        df.attrs.update(self.metadata())
        return df

    def metadata(self) -> dict:
        return {
            "servogantry_version": self.version,
            "status": self.status.name,
            "params": self.params,
            "stats": self.stats,
        }

    def to_csv(self, path: str | Path, every: int = 1) -> Path:
        """Write signals as a plain CSV (one header row: ``time`` then the signal names; SI
        units) and the metadata as JSON beside it (``<stem>.json``).

        The CSV needs no reader options: ``pandas.read_csv(path)``, MATLAB
        ``readtable(path)`` and spreadsheets read it as it is. ``every`` keeps one sample in
        ``every`` (1: all). Values are written with 17 significant digits (exact float64).
        """
        path = Path(path)
        df = self.to_pandas().iloc[::every]
        df.to_csv(path, float_format="%.17g", lineterminator="\n")
        meta = {**self.metadata(), "every": every, "columns": ["time", *self.signal_names]}
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1) + "\n")
        return path

    def to_mat(self, path: str | Path, every: int = 1) -> Path:
        """Write a MATLAB ``.mat`` file (v5, ``scipy.io.savemat``): one column vector per
        signal under its own name, ``time``, and ``metadata`` (the JSON text)."""
        from scipy.io import savemat

        path = Path(path)
        data = {"time": self.time[::every, None]}
        for j, name in enumerate(self.signal_names):
            data[name] = self.signals[::every, j : j + 1]
        data["metadata"] = json.dumps({**self.metadata(), "every": every})
        savemat(path, data, do_compression=False, oned_as="column")
        return path

    def to_parquet(self, path: str | Path, every: int = 1) -> Path:
        """Write signals as Parquet (lossless float64, :func:`parquet_options`); metadata in
        the schema under ``servogantry``. ``every`` keeps one sample in ``every`` (1: all)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        rows = np.ascontiguousarray(self.signals[::every].T)  # one contiguous row per signal
        columns = {"time": np.ascontiguousarray(self.time[::every])}
        columns |= {name: rows[j] for j, name in enumerate(self.signal_names)}
        # zero-copy float64 columns; ``pa.table`` would import pandas (0.3 s) to check for it
        arrays = [pa.Array.from_buffers(pa.float64(), v.size, [None, pa.py_buffer(v)])
                  for v in columns.values()]  # fmt: skip
        table = pa.Table.from_arrays(arrays, names=list(columns))
        meta = {b"servogantry": json.dumps({**self.metadata(), "every": every}).encode()}
        pq.write_table(table.replace_schema_metadata(meta), path, **parquet_options(columns))
        return path

    @classmethod
    def read_parquet(cls, path: str | Path) -> SimulationResult:
        """Read back a file written by :meth:`to_parquet`."""
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        meta = json.loads(table.schema.metadata[b"servogantry"])
        df = table.to_pandas()
        names = tuple(c for c in df.columns if c != "time")
        return cls(
            time=df["time"].to_numpy(),
            signals=df[list(names)].to_numpy(),
            signal_names=names,
            status=Status[meta["status"]],
            params=meta["params"],
            stats=meta["stats"],
            version=meta["servogantry_version"],
        )

    def plot(self, signals: tuple[str, ...] = ("reference", "position", "error", "command")):
        """Figure with one panel per signal (SI units, in each axis label); returns the
        matplotlib Figure."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(signals), 1, sharex=True, figsize=(8, 2 * len(signals)))
        for ax, name in zip(np.atleast_1d(axes), signals, strict=True):
            ax.plot(self.time, self[name], lw=0.8)
            ax.set_ylabel(signal_label(name))
            ax.grid(True, alpha=0.3)
        np.atleast_1d(axes)[-1].set_xlabel("time [s]")
        fig.tight_layout()
        return fig
