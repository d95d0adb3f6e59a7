"""Fair comparison of controllers on a scenario: both protocols, outputs, figures.

Protocol 1 (``"bandwidth"``) runs every controller at the same design
bandwidth; protocol 2 (``"activity"``) with gains tuned by
:mod:`servogantry.tuning` to the same control-activity budget. This package
sits above the simulator and the tuner, and below the command line.
"""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.comparison.figures import comparison_figures, gantry_figures
    from servogantry.comparison.output import write_comparison
    from servogantry.comparison.run import (
        PROTOCOLS,
        Comparison,
        gantry_metrics,
        protocol_controller,
        run_comparison,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "PROTOCOLS",
    "Comparison",
    "comparison_figures",
    "gantry_figures",
    "gantry_metrics",
    "protocol_controller",
    "run_comparison",
    "write_comparison",
]
