"""The translator refuses what is outside its subset, and where."""

from __future__ import annotations

import math

import pytest
from codegen_helpers import REF

from servogantry.codegen.translate import Scalar, Struct, TranslationError, Translator


def loop(a):
    x = 0.0
    for _ in range(3):
        x += a
    return x


def while_loop(a):
    while a > 0.0:
        a -= 1.0
    return a


def slicing(p):
    return p[1:]


def attribute(p):
    return p.shape[0]


def literal_power(a):
    return a**2


def floor_division(a, b):
    return a // b


def modulo(a, b):
    return a % b


def chained(a, b, c):
    x = a < b < c
    return 1.0 if x else 0.0


def keyword_call(a):
    return math.atan2(a, x=1.0)


def unknown_name(a):
    return a + undefined_thing  # noqa: F821


def computed_index(p, a):
    i = int(a)
    return p[i]


def no_return(a):
    a += 1.0


def number_and(a, b):
    return 1.0 if a and b else 0.0


def never_read(a):
    x = a * 2.0  # noqa: F841 (the construct under test)
    return a


def writes_vector(ref):
    ref[0] = 1.0
    return ref[0]


def mixed_types(a):
    x = 1
    if a > 0.0:
        x = 2.0
    return a * x


def list_literal(a):
    x = [a, a]
    return x[0]


def out_of_layout(p):
    return p[5]


def _pair(a):
    return a, a


def unpacked_wrong(a):
    x = _pair(a)
    return x


REFUSED = {
    loop: "For", while_loop: "While", slicing: "constant expression", attribute: "attribute",
    literal_power: "x \\*\\* <literal>", floor_division: "FloorDiv", modulo: "Mod",
    chained: "chained comparisons", keyword_call: "keyword", unknown_name: "not defined",
    computed_index: "constant expression", no_return: "must return", number_and: "booleans",
    never_read: "never read", writes_vector: "writable array", mixed_types: "both int and real",
    list_literal: "List", out_of_layout: "outside the layout", unpacked_wrong: "unpacked",
}  # fmt: skip


@pytest.mark.parametrize("func", REFUSED, ids=lambda f: f.__name__)
def test_constructs_outside_the_subset_are_refused(func):
    names = func.__code__.co_varnames[: func.__code__.co_argcount]
    layouts = {"p": Struct("P", ("a", "b")), "ref": REF}
    bindings = {n: layouts.get(n, Scalar()) for n in names}
    with pytest.raises(TranslationError, match=REFUSED[func]) as err:
        Translator("tt").function(func, bindings)
    # the message locates the construct in the source file
    assert f"{__name__}.{func.__name__} (line " in str(err.value)


def test_bindings_must_match_the_parameters():
    with pytest.raises(TranslationError, match="do not match the parameters"):
        Translator("tt").function(loop, {"b": Scalar()})
