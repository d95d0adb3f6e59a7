"""Equal-activity tuning (comparison protocol 2), gains files and the stored gains."""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.tuning.gains_files import (
        GainsFile,
        GainsFileError,
        check_gains_apply,
        gains_file,
        read_gains_file,
        stage_hash,
        stored_gains,
        tuned_gains,
        write_gains_file,
    )
    from servogantry.tuning.tuner import (
        TUNABLE,
        ActivityBudget,
        TuningResult,
        activity_budget,
        total_evaluations,
        tune,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "TUNABLE",
    "ActivityBudget",
    "GainsFile",
    "GainsFileError",
    "TuningResult",
    "activity_budget",
    "check_gains_apply",
    "gains_file",
    "read_gains_file",
    "stage_hash",
    "stored_gains",
    "total_evaluations",
    "tune",
    "tuned_gains",
    "write_gains_file",
]
