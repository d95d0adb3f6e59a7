"""Every public parameter is documented (numpydoc).

In the spirit of python-control's ``control/tests/docstrings_test.py``: for the
public API (the ``__all__`` of ``servogantry``, ``servogantry.friction``,
``servogantry.controllers`` and ``servogantry.simulation``)

- every field of every exported :class:`Params` subclass is named in the
  numpydoc ``Parameters`` section of the class docstring or of a base class
  docstring along the MRO (inherited fields may be documented once, in the base);
- every exported function has a docstring whose ``Parameters`` section names
  each of its parameters (``self``/``cls`` and ``*args`` excepted).

A parameter line may document several names, ``lam, k1 : float``, and may omit
the type (``bandwidth_hz, lam, k1``); only the unindented name lines of the
section count, not mentions in descriptions.
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

from servogantry.models.base import Params

PUBLIC_MODULES = (
    "servogantry",
    "servogantry.friction",
    "servogantry.controllers",
    "servogantry.simulation",
)
# numpydoc: "Other Parameters" holds the rarely used ones and counts as documentation
PARAMETER_SECTIONS = ("Parameters", "Other Parameters")
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")


def documented_parameters(doc: str | None) -> set[str]:
    """Names on the parameter lines of the numpydoc Parameters sections of ``doc``."""
    if not doc:
        return set()
    lines = inspect.cleandoc(doc).splitlines()
    names: set[str] = set()
    i = 0
    while i < len(lines) - 1:
        if lines[i].strip() in PARAMETER_SECTIONS and _UNDERLINE.match(lines[i + 1]):
            i += 2
            while i < len(lines):
                line = lines[i]
                nxt = lines[i + 1] if i + 1 < len(lines) else ""
                if line.strip() and _UNDERLINE.match(nxt):
                    break  # the next section's header
                if line.strip() and not line[0].isspace():
                    head = line.split(":", 1)[0]
                    names.update(n.strip().lstrip("*") for n in head.split(",") if n.strip())
                i += 1
        else:
            i += 1
    return names


def undocumented_fields(cls: type[Params]) -> list[str]:
    """Model fields of ``cls`` named in no Parameters section along its MRO."""
    documented: set[str] = set()
    for klass in cls.__mro__:
        documented |= documented_parameters(vars(klass).get("__doc__"))
    return [name for name in cls.model_fields if name not in documented]


def undocumented_arguments(func) -> list[str]:
    """Parameters of ``func`` not named in its docstring's Parameters section."""
    documented = documented_parameters(inspect.getdoc(func))
    missing = []
    for name, p in inspect.signature(func).parameters.items():
        if name in ("self", "cls") or p.kind is inspect.Parameter.VAR_POSITIONAL:
            continue
        if name not in documented:
            missing.append(name)
    return missing


def _public_objects():
    """(qualified name, object) of every name in the public ``__all__`` lists, first seen."""
    seen: dict[int, tuple[str, object]] = {}
    for module_name in PUBLIC_MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            obj = getattr(module, name)
            seen.setdefault(id(obj), (f"{module_name}.{name}", obj))
    return list(seen.values())


PUBLIC = _public_objects()
PARAM_CLASSES = [
    pytest.param(obj, id=qualname)
    for qualname, obj in PUBLIC
    if isinstance(obj, type) and issubclass(obj, Params)
]
FUNCTIONS = [
    pytest.param(obj, id=qualname)
    for qualname, obj in PUBLIC
    if inspect.isfunction(obj) or (callable(obj) and hasattr(obj, "py_func"))
]


# --- the API under test -----------------------------------------------------------------------


def test_the_public_api_is_collected():
    # guards against a silently empty parametrisation (e.g. a renamed __all__)
    names = {p.id for p in PARAM_CLASSES}
    assert {"servogantry.LuGre", "servogantry.controllers.ASMC", "servogantry.Axis"} <= names
    assert {p.id for p in FUNCTIONS} >= {
        "servogantry.simulate",
        "servogantry.tracking_metrics",
        "servogantry.friction.force_response",
    }


@pytest.mark.parametrize("cls", PARAM_CLASSES)
def test_every_parameter_field_is_documented(cls):
    missing = undocumented_fields(cls)
    assert not missing, (
        f"{cls.__module__}.{cls.__qualname__}: fields {missing} are not named in the "
        "Parameters section of its docstring or of a base class docstring"
    )


@pytest.mark.parametrize("func", FUNCTIONS)
def test_every_function_parameter_is_documented(func):
    assert inspect.getdoc(func), f"{func.__module__}.{func.__qualname__} has no docstring"
    missing = undocumented_arguments(func)
    assert not missing, (
        f"{func.__module__}.{func.__qualname__}: parameters {missing} are not named in the "
        "Parameters section of its docstring"
    )


# --- the checker itself -------------------------------------------------------------------------


class _Base(Params):
    """A base.

    Parameters
    ----------
    a, b : float
        Two values, with a colon: in the description
        c : float
            (an indented line is description, not a parameter)
    d
        No type given.

    Returns
    -------
    e : float
        Not a parameter.
    """

    a: float = 1.0
    b: float = 2.0
    c: float = 3.0
    d: float = 4.0


class _Child(_Base):
    """Inherits a, b, d from the base docstring; documents nothing of its own."""

    f: float = 5.0


def _sample(x, y, *args, z=1.0, **kwargs):
    """A function.

    Parameters
    ----------
    x : int
    *args
        Ignored (and need not be documented).
    z : float, optional

    Other Parameters
    ----------------
    **kwargs
        Extras.
    """


def test_checker_parses_groups_typeless_lines_and_stops_at_the_next_section():
    assert documented_parameters(_Base.__doc__) == {"a", "b", "d"}
    assert undocumented_fields(_Base) == ["c"]


def test_checker_follows_the_mro_and_reports_new_fields():
    assert undocumented_fields(_Child) == ["c", "f"]


def test_checker_reports_undocumented_function_arguments():
    assert undocumented_arguments(_sample) == ["y"]
    assert documented_parameters(None) == set()
    assert undocumented_arguments(lambda q: q) == ["q"]
