"""The built-in controllers' names, in the registry's order, known without importing a law.

The command line's help texts read them here (importing the laws means
loading numba); :data:`~servogantry.controllers.registry.CONTROLLERS` is
checked against them when it is built.
"""

CONTROLLER_NAMES = ("asmc", "smc", "pid", "pd", "pid-lugre", "asmc-integral", "asmc-fixed",
                    "cascade")  # fmt: skip
