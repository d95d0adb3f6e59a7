"""The HTML report: one self-contained file from a run folder, a frontier, a sweep result
or an identification output (``servogantry report``); ``servogantry run`` and
``servogantry frontier`` write one too."""

from servogantry.comparison.report.sources import (
    ReportSourceError,
    write_frontier_report,
    write_identification_report,
    write_report,
    write_run_report,
    write_sweep_report,
)

__all__ = [
    "ReportSourceError",
    "write_frontier_report",
    "write_identification_report",
    "write_report",
    "write_run_report",
    "write_sweep_report",
]
