"""Modules and package exports loaded on first use: a command imports only what it uses.

python-control and SciPy's signal module take about 1.5 s to import; every
command imports the frequency layer (the tuner stands on it), but only the
frequency-response commands use them. :func:`lazy_module` puts a module into
``sys.modules`` whose body runs on the first attribute access (the standard
library's :class:`importlib.util.LazyLoader`), so ``import servogantry`` stays
light and a later ``import control`` anywhere gets the same module.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import lazy_loader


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


def lazy_exports(
    package: str, path: str, submodules: tuple[str, ...] = ()
) -> tuple[Callable[[str], object], Callable[[], list]]:
    """``__getattr__`` and ``__dir__`` (PEP 562) of a package whose public names load on
    first use.

    The package lists its exports once, as ``from servogantry.X.y import name`` lines
    in an ``if TYPE_CHECKING:`` block of its ``__init__.py`` (``path``): type checkers
    and the API docs read them as imports, and this reads them from the source (the
    block's own lines, nothing else) for :func:`lazy_loader.attach`, so that
    ``package.name`` imports ``servogantry.X.y`` when it is first used; so does
    ``package.sub`` for each name of ``submodules`` (imported as ``package.sub``).
    """
    folder = Path(path).parent
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    blocks = [node for node in tree.body if isinstance(node, ast.If)
              and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"]  # fmt: skip
    exports: dict[str, list[str]] = {}
    for block in blocks:
        for node in block.body:
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith(
                package + "."
            ):
                raise ImportError(f"{path}: the TYPE_CHECKING block holds only "
                                  f"'from {package}.<module> import <names>' lines")  # fmt: skip
            names = [alias.name for alias in node.names if alias.asname is None]
            for name in names:  # importing that submodule would rebind the name to itself
                if (folder / f"{name}.py").exists() or (folder / name).is_dir():
                    raise ImportError(f"{path}: export {name!r} is also a submodule's name")
            exports.setdefault(node.module.removeprefix(package + "."), []).extend(names)
    getattr_, dir_, _ = lazy_loader.attach(package, list(submodules), submod_attrs=exports)
    return getattr_, dir_
