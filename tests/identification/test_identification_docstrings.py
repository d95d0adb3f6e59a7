"""Every public parameter of servogantry.identification is documented (numpydoc).

The same checks as tests/test_docstrings.py (whose helpers are reused) on the
``__all__`` of ``servogantry.identification``: fields of the parameter types
and arguments of the functions, in numpydoc ``Parameters`` sections.
"""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path

import pytest

import servogantry.identification as ident
from servogantry.models.base import Params

_spec = importlib.util.spec_from_file_location(
    "servogantry_test_docstrings", Path(__file__).resolve().parents[1] / "test_docstrings.py"
)
_checker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_checker)

PUBLIC = [(name, getattr(ident, name)) for name in ident.__all__]
PARAM_CLASSES = [
    pytest.param(obj, id=name)
    for name, obj in PUBLIC
    if isinstance(obj, type) and issubclass(obj, Params)
]
FUNCTIONS = [pytest.param(obj, id=name) for name, obj in PUBLIC if inspect.isfunction(obj)]
DOCUMENTED = [
    pytest.param(obj, id=name) for name, obj in PUBLIC if isinstance(obj, type) or callable(obj)
]


def test_the_api_is_collected():
    assert {p.id for p in PARAM_CLASSES} >= {
        "PlantExperiment",
        "StaticExperiment",
        "DynamicExperiment",
        "Multisine",
        "VelocitySweep",
    }
    assert {p.id for p in FUNCTIONS} >= {"fit_plant", "fit_static", "fit_dynamic", "load_data"}


@pytest.mark.parametrize("cls", PARAM_CLASSES)
def test_every_parameter_field_is_documented(cls):
    assert not _checker.undocumented_fields(cls)


@pytest.mark.parametrize("func", FUNCTIONS)
def test_every_function_parameter_is_documented(func):
    assert inspect.getdoc(func)
    assert not _checker.undocumented_arguments(func)


@pytest.mark.parametrize("obj", DOCUMENTED)
def test_every_class_and_function_has_a_short_summary(obj):
    doc = inspect.getdoc(obj)
    assert doc, obj
    # numpydoc: summary line under 64 characters
    assert len(doc.splitlines()[0]) < 64, doc.splitlines()[0]
