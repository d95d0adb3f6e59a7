"""Parameter sweeps: sweep files, a resumable result store, local and Dask runners, reports."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.sweeps.spec import Distribution, SweepSpec, build_run, load_sweep, parse_sweep

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = ["Distribution", "SweepSpec", "build_run", "load_sweep", "parse_sweep"]
