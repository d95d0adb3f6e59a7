"""A generated C99 real-time runner: controller, supervisor, UDP client, timing, log.

``servogantry codegen CONTROLLER --runner --out DIR`` writes the folder of a
standalone POSIX program (:func:`generate_runner`, composed from a controller
name and a scenario by :func:`servogantry.cli.codegen.build_runner`;
``docs/runner.md``);
:func:`read_runner_log` reads its log back, :func:`runner_log_to_parquet`
(``servogantry runner-log LOG --out FILE.parquet``) converts it.

- :mod:`~servogantry.codegen.runner.generator`: the folder;
- :mod:`~servogantry.codegen.runner.supervisor`: the supervisor in C;
- :mod:`~servogantry.codegen.runner.logformat`: the binary table format of
  its log, its reference and its replay files.
"""

from servogantry.codegen.runner.generator import (
    DEFAULT_HW,
    DEFAULT_MAX_LATE_PERIODS,
    MAX_LATE,
    MAX_RATE,
    REFERENCE_COLUMNS,
    REPLAY_INPUT_COLUMNS,
    REPLAY_OUTPUT_COLUMNS,
    RUNNER_LOG_COLUMNS,
    RunnerCode,
    check_max_late,
    check_rate,
    generate_runner,
)
from servogantry.codegen.runner.logformat import (
    INT_COLUMNS,
    read_runner_log,
    read_runner_table,
    runner_log_to_parquet,
    write_runner_table,
)
from servogantry.codegen.runner.supervisor import SupervisorSpec, supervisor_c

__all__ = [
    "DEFAULT_HW",
    "DEFAULT_MAX_LATE_PERIODS",
    "INT_COLUMNS",
    "MAX_LATE",
    "MAX_RATE",
    "REFERENCE_COLUMNS",
    "REPLAY_INPUT_COLUMNS",
    "REPLAY_OUTPUT_COLUMNS",
    "RUNNER_LOG_COLUMNS",
    "RunnerCode",
    "SupervisorSpec",
    "check_max_late",
    "check_rate",
    "generate_runner",
    "read_runner_log",
    "read_runner_table",
    "runner_log_to_parquet",
    "supervisor_c",
    "write_runner_table",
]
