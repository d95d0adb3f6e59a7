"""The result of one run: time, named signals (layout (time, signal)), status, parameters."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd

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


class Status(enum.IntEnum):
    """Outcome of a run."""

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
            Status.POSITION_LIMIT: "diverged: position beyond position_limit",
            Status.NON_FINITE_COMMAND: "diverged: controller returned NaN or inf",
            Status.COMMAND_LIMIT: "diverged: controller command beyond command_limit",
        }[self]


def package_version() -> str:
    try:
        return version("servogantry")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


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

    def to_csv(self, path: str | Path) -> Path:
        """Write signals as CSV; the first line is ``# {json metadata}``."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            fh.write("# " + json.dumps(self.metadata()) + "\n")
            self.to_pandas().to_csv(fh, float_format="%.17g")
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write signals as Parquet; metadata in the schema under ``servogantry``."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        table = pa.Table.from_pandas(self.to_pandas().reset_index(), preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[b"servogantry"] = json.dumps(self.metadata()).encode()
        pq.write_table(table.replace_schema_metadata(meta), path)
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
        """Figure with one panel per signal; returns the matplotlib Figure."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(signals), 1, sharex=True, figsize=(8, 2 * len(signals)))
        for ax, name in zip(np.atleast_1d(axes), signals, strict=True):
            ax.plot(self.time, self[name], lw=0.8)
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3)
        np.atleast_1d(axes)[-1].set_xlabel("time [s]")
        fig.tight_layout()
        return fig
