"""Moved to :mod:`servogantry.comparison` (above the tuner); this path stays."""

from servogantry.comparison import (
    PROTOCOLS,
    Comparison,
    gantry_metrics,
    protocol_controller,
    run_comparison,
    write_comparison,
)

__all__ = [
    "PROTOCOLS",
    "Comparison",
    "gantry_metrics",
    "protocol_controller",
    "run_comparison",
    "write_comparison",
]
