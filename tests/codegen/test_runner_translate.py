"""The translator's additions for the runner's supervisor: ``math.isfinite``, a helper
called as a statement, parameter defaults; what stays refused."""

from __future__ import annotations

import math

import pytest

from servogantry.codegen.translate import Scalar, Struct, TranslationError, Translator

P = Struct("P", ("a", "b"))


def finite_or_zero(x):
    return x if math.isfinite(x) else 0.0


def _bump(p, x):
    p[0] = p[0] + x
    return p[0]


def bumps(p, x):
    _bump(p, x)
    return p[1]


def _pair(x):
    return x, x


def discards_a_pair(x):
    _pair(x)
    return x


def with_default(x, y=math.nan):
    return x + y


def test_isfinite_is_the_c99_macro_in_either_precision():
    for float32 in (False, True):
        t = Translator("tt", float32=float32)
        fn = t.function(finite_or_zero, {"x": Scalar()})
        assert "isfinite(x)" in fn.code
        assert "isfinitef" not in fn.code


def test_a_helper_called_as_a_statement_is_called_for_its_effect():
    t = Translator("tt")
    fn = t.function(bumps, {"p": P, "x": Scalar()})
    assert "(void)tt_bump(p, x);" in fn.code
    assert "P *p" in fn.code and "const P *p" not in fn.code  # written through the helper


def test_a_tuple_returning_call_as_a_statement_is_refused():
    with pytest.raises(TranslationError, match="unpack it"):
        Translator("tt").function(discards_a_pair, {"x": Scalar()})


def test_a_default_is_ignored_every_parameter_is_bound():
    fn = Translator("tt").function(with_default, {"x": Scalar(), "y": Scalar()})
    assert "double x, double y" in fn.code
