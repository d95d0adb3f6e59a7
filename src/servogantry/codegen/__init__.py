"""C99 code generation of the controllers' step kernels, verified against the simulator.

- :func:`generate`: the ``<name>.h``/``<name>.c`` pair of a controller (parameter
  and state structs, ``<name>_init``, ``<name>_reset``, ``<name>_step``),
  translated from the very numba kernels the simulator runs
  (:mod:`servogantry.codegen.translate`).
- :func:`build`: compile with the machine's C compiler and load it (ctypes).
- :func:`simulate_with_c`: the simulator with the compiled C controller in the loop.
- :func:`controller_fmu`, :func:`plant_fmu`: FMI 2.0 and 3.0 co-simulation FMUs
  of a controller and of the plant (:mod:`servogantry.codegen.fmu`).
- :mod:`servogantry.codegen.runner`: the standalone C real-time runner of a
  controller with its supervisor (docs/runner.md).
- :mod:`servogantry.codegen.stage`: the virtual stage as a C program
  (``virtual-hw --backend c``).

See docs/codegen.md.
"""

from servogantry.codegen.build import STRICT_FLAGS, CController, CompilerError, build
from servogantry.codegen.fmu import controller_fmu, plant_fmu
from servogantry.codegen.generate import KERNEL_MODULES, GeneratedCode, generate
from servogantry.codegen.loop import simulate_with_c
from servogantry.codegen.translate import TranslationError, Translator

__all__ = [
    "KERNEL_MODULES",
    "STRICT_FLAGS",
    "CController",
    "CompilerError",
    "GeneratedCode",
    "TranslationError",
    "Translator",
    "build",
    "controller_fmu",
    "generate",
    "plant_fmu",
    "simulate_with_c",
]
