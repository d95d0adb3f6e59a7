"""Equal-activity tuning (comparison protocol 2), gains files and the stored gains."""

from servogantry.tuning.gains_file import (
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
