"""FMI 2.0 and 3.0 co-simulation units (FMUs) of the controllers and of the plant, from C.

- :func:`controller_fmu`: the generated C pair of a controller
  (:func:`servogantry.codegen.generate`) behind the FMI 2 or FMI 3 interface
  (``fmi=2`` or ``fmi=3``: the same model C and variables): inputs the
  measured position and the reference sample, output the command, parameters
  with units, the logged signals as outputs, the sample period as the step.
- :func:`plant_fmu`: one axis with its friction model, integrated as the
  simulator's RK4 (friction translated from the numba source).
- :func:`build_fmu`: compile an :class:`FmuModel` and zip it (binaries for the
  build platform and the C sources). The version-specific parts are
  ``model_description``/``wrapper``/``c_stubs`` (FMI 2) and
  ``model_description3``/``wrapper3``/``c_stubs3`` (FMI 3).

See docs/codegen.md, section "FMUs".
"""

from servogantry.codegen.fmu.api import (
    FMI_VERSIONS,
    SUPPORTED_FMI_VERSIONS,
    check_fmi_version,
    controller_fmu,
    plant_fmu,
)
from servogantry.codegen.fmu.build import FmuError, build_fmu, platform_folder
from servogantry.codegen.fmu.controller import CONTROLLER_INPUTS, controller_model
from servogantry.codegen.fmu.model_description import (
    FmuModel,
    Variable,
    base_exponents,
    model_description,
)
from servogantry.codegen.fmu.model_description3 import model_description3
from servogantry.codegen.fmu.plant import plant_model

__all__ = [
    "CONTROLLER_INPUTS",
    "FMI_VERSIONS",
    "SUPPORTED_FMI_VERSIONS",
    "FmuError",
    "FmuModel",
    "Variable",
    "base_exponents",
    "build_fmu",
    "check_fmi_version",
    "controller_fmu",
    "controller_model",
    "model_description",
    "model_description3",
    "plant_fmu",
    "plant_model",
    "platform_folder",
]
