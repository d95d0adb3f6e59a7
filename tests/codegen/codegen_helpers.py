"""Constants shared by the codegen test files."""

from servogantry.codegen.translate import Vector
from servogantry.controllers import CONTROLLERS

#: Every registered controller, by command-line name.
ALL = sorted(CONTROLLERS)
#: The reference ``ref = [yd, yd', yd'']`` as separate C scalars.
REF = Vector(("yd", "yd_dot", "yd_ddot"))
