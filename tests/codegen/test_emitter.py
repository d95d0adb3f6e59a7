"""The generated text: self-contained, every field documented."""

from __future__ import annotations

import re

import pytest
from codegen_helpers import ALL

from servogantry.codegen import generate
from servogantry.codegen.emitter import describe
from servogantry.controllers import ASMC, SMC
from servogantry.controllers import asmc as asmc_module


@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
def test_only_math_h_no_allocation_no_io(float32):
    for name in ALL:
        code = generate(name, float32=float32)
        text = code.header + code.source
        includes = re.findall(r"#include\s*(\S+)", text)
        assert includes == [f'"{code.name}.h"', "<math.h>"]
        for call in ("malloc", "calloc", "free(", "printf", "memcpy", "memset", "static double"
                     if float32 else "static float"):  # fmt: skip
            assert call not in text, (name, call)
        if float32:
            code_only = re.sub(r"/\*.*?\*/", "", text, flags=re.S)  # comments may say "double"
            assert "double" not in code_only
            assert re.search(r"\b(exp|sqrt|pow|fabs)\(", code.source) is None


@pytest.mark.parametrize("name", ALL)
def test_every_struct_field_has_a_unit(name):
    code = generate(name)
    fields = re.findall(r"^    (?:double|float|unsigned long|\w+) (\w+); +/\*\*< (.*) \*/$",
                        code.header, flags=re.M)  # fmt: skip
    # all law, velocity, state and signal fields, plus the composite ones
    module_names = {f.split(".", 1)[-1] for f in code.param_fields}
    assert module_names <= {f for f, _ in fields}
    for field, doc in fields:
        if field in ("law", "velocity", "initial", "signals"):
            continue
        assert re.search(r"\[[^\]]+\]", doc), (field, doc)  # e.g. [1/s], [-]


def test_pydantic_descriptions_take_precedence_over_the_table():
    assert describe("lam", asmc_module, ASMC()) == ASMC.model_fields["lam"].description
    assert describe("gamma1", asmc_module, ASMC()) == asmc_module.FIELD_DOCS["gamma1"]
    assert "eq. (8)" in describe("lam", asmc_module, SMC())


def test_equations_of_the_specification_are_cited():
    code = generate("asmc")
    for eq in ("(2)", "(4)", "(6)", "(7)", "(8)", "(9)", "(10)", "(11)", "(12)", "(13)", "(14)",
               "(15)"):  # fmt: skip
        assert f"eq. {eq}" in code.header, eq
