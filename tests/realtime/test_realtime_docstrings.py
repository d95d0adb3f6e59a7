"""Every public parameter of ``servogantry.realtime`` is documented (numpydoc).

Applies the checker of ``tests/test_docstrings.py`` to the ``__all__`` of
``servogantry.realtime``: every field of its ``Params`` types, every parameter of
its functions and of the public methods of its classes.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
from pathlib import Path

import pytest

import servogantry.realtime as rt
from servogantry.models.base import Params

_spec = importlib.util.spec_from_file_location(
    "servogantry_docstring_checker", Path(__file__).parents[1] / "test_docstrings.py"
)
checker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checker)

PUBLIC = [(name, getattr(rt, name)) for name in rt.__all__]
PARAMS = [pytest.param(obj, id=name) for name, obj in PUBLIC
          if isinstance(obj, type) and issubclass(obj, Params)]  # fmt: skip
CALLABLES = []
for name, obj in PUBLIC:
    if inspect.isfunction(obj) or hasattr(obj, "py_func"):
        CALLABLES.append(pytest.param(obj, id=name))
    elif isinstance(obj, type) and not issubclass(obj, Params):
        if obj.__init__ is not object.__init__ and "__init__" in vars(obj):
            # constructor parameters live in the class docstring (numpydoc)
            CALLABLES.append(pytest.param(obj, id=name))
        for meth_name, meth in vars(obj).items():
            if not meth_name.startswith("_") and inspect.isfunction(meth):
                CALLABLES.append(pytest.param(meth, id=f"{name}.{meth_name}"))


def test_collected():
    assert {p.id for p in PARAMS} >= {"SupervisorConfig", "Fault", "FaultSchedule"}
    assert {p.id for p in CALLABLES} >= {"simulate_supervised", "Supervisor", "RealtimeLoop"}


@pytest.mark.parametrize("cls", PARAMS)
def test_every_field_is_documented(cls):
    assert not checker.undocumented_fields(cls), checker.undocumented_fields(cls)


@pytest.mark.parametrize("func", CALLABLES)
def test_every_parameter_is_documented(func):
    assert inspect.getdoc(func), f"{func.__qualname__} has no docstring"
    target = func.__init__ if isinstance(func, type) else func
    doc = inspect.getdoc(func)
    if dataclasses.is_dataclass(func):  # result records document their fields as Attributes
        doc = doc.replace("\nAttributes\n", "\nParameters\n")
    documented = checker.documented_parameters(doc)
    missing = [
        n for n, p in inspect.signature(target).parameters.items()
        if n not in ("self", "cls") and p.kind is not inspect.Parameter.VAR_POSITIONAL
        and n not in documented
    ]  # fmt: skip
    assert not missing, f"{func.__qualname__}: {missing} not in its Parameters section"
