"""Modules loaded on first use: a command imports only what it uses.

python-control and SciPy's signal module take about 1.5 s to import; every
command imports the frequency layer (the tuner stands on it), but only the
frequency-response commands use them. :func:`lazy_module` puts a module into
``sys.modules`` whose body runs on the first attribute access (the standard
library's :class:`importlib.util.LazyLoader`), so ``import servogantry`` stays
light and a later ``import control`` anywhere gets the same module.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType


def lazy_module(name: str) -> ModuleType:
    """The module ``name``, its body run on first attribute access (already imported:
    the module itself)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ModuleNotFoundError(f"no module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
