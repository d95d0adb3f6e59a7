"""Parameter sweeps: sweep files, a resumable result store, local and Dask runners, reports."""

from servogantry.sweeps.spec import Distribution, SweepSpec, build_run, load_sweep, parse_sweep

__all__ = ["Distribution", "SweepSpec", "build_run", "load_sweep", "parse_sweep"]
