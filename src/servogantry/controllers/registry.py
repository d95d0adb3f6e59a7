"""The one registry of the built-in controllers: names, kinds, law modules.

Everything that needs "every controller" reads it from here: the command
line and scenario files (:data:`CONTROLLERS`, :func:`controller_class`), the
simulator's compiled dispatch (:func:`controller_step`, :data:`KNOWN_KINDS`)
and the C code generator (:data:`LAW_MODULES`). It imports every law; the
laws import only :mod:`servogantry.controllers.base`, never this module.

The dispatch by kind is a static chain of comparisons on an integer (rather
than a kernel passed as a first-class function): that keeps the loops that
call it cacheable on disk by numba.
"""

from __future__ import annotations

import sys
from types import ModuleType

import numba as nb

from servogantry.compiled import INLINE
from servogantry.controllers import asmc, cascade, openloop, pd, pid, pid_lugre
from servogantry.controllers.asmc import ASMC, SMC
from servogantry.controllers.asmc_variants import ASMCFixed, ASMCIntegral
from servogantry.controllers.base import Controller
from servogantry.controllers.cascade import Cascade
from servogantry.controllers.names import CONTROLLER_NAMES
from servogantry.controllers.openloop import OpenLoopCommand
from servogantry.controllers.pd import PD
from servogantry.controllers.pid import PID
from servogantry.controllers.pid_lugre import PIDLuGre
from servogantry.models.base import ParameterError

#: Controllers by the name used on the command line and in scenario files.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (ASMC, SMC, PID, PD, PIDLuGre, ASMCIntegral, ASMCFixed, Cascade)
}
if tuple(CONTROLLERS) != CONTROLLER_NAMES:  # pragma: no cover - caught by any test run
    raise ImportError(f"controllers.names.CONTROLLER_NAMES {CONTROLLER_NAMES} differs from "
                      f"the registry's {tuple(CONTROLLERS)}")  # fmt: skip

#: Law module of each kernel kind: the module of its step kernel, which holds its
#: ``LAYOUT``, ``STATE_LAYOUT``, ``SIGNALS`` and ``FIELD_DOCS`` (named configurations of a
#: law, such as :mod:`~servogantry.controllers.asmc_variants`, live elsewhere).
LAW_MODULES: dict[int, ModuleType] = {
    cls.kind: sys.modules[cls.kernel.py_func.__module__]
    for cls in (OpenLoopCommand, *CONTROLLERS.values())
}

#: Every id :func:`controller_step` knows.
KNOWN_KINDS = frozenset(LAW_MODULES)


def controller_class(name: str, field: str = "controller") -> type[Controller]:
    """The built-in controller called ``name``.

    Parameters
    ----------
    name : str
        A name of :data:`CONTROLLERS` (``"asmc"``, ``"pid"``, ...).
    field : str
        What the name was given as, for the error message.

    Returns
    -------
    type of Controller

    Raises
    ------
    ParameterError
        Naming ``field`` and the known names, if there is none.
    """
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(CONTROLLERS))
        raise ParameterError(f"{field}: {name!r} is not one of {known}") from None


@nb.njit(**INLINE)
def controller_step(kind, p, s, y, v, t, ref, sig):
    """Run the step kernel of controller ``kind``; returns the command [V]."""
    if kind == asmc.KIND:
        return asmc.asmc_step(p, s, y, v, t, ref, sig)
    if kind == pid.KIND:
        return pid.pid_step(p, s, y, v, t, ref, sig)
    if kind == pid_lugre.KIND:
        return pid_lugre.pid_lugre_step(p, s, y, v, t, ref, sig)
    if kind == pd.KIND:
        return pd.pd_step(p, s, y, v, t, ref, sig)
    if kind == cascade.KIND:
        return cascade.cascade_step(p, s, y, v, t, ref, sig)
    if kind == openloop.KIND:
        return openloop.open_loop_step(p, s, y, v, t, ref, sig)
    return 0.0
