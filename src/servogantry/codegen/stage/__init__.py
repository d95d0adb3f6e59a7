"""The virtual stage in C (``servogantry virtual-hw --backend c``): generate and build.

:func:`build_stage` completes the template ``templates/virtual_stage.c`` with
the plant C of :func:`servogantry.codegen.plant_c.plant_c` and the stage's
parameters, given as plain values (those of
:func:`servogantry.realtime.virtual_hw.c_backend.c_stage_values`), and
compiles it; running it is the realtime side's
(:func:`~servogantry.realtime.virtual_hw.c_backend.run_stage`).

- :mod:`~servogantry.codegen.stage.generator`: source, build, cache folder.
"""

from servogantry.codegen.stage.generator import (
    C_FLAGS,
    PROGRAM_NAME,
    SOURCE_NAME,
    build_stage,
    default_build_dir,
    stage_source,
)

__all__ = [
    "C_FLAGS",
    "PROGRAM_NAME",
    "SOURCE_NAME",
    "build_stage",
    "default_build_dir",
    "stage_source",
]
