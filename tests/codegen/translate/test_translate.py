"""What the translator accepts is computed as numba computes it."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from codegen_helpers import REF

from servogantry.codegen.translate import (
    REAL,
    Constant,
    Scalar,
    Struct,
    Translator,
)
from servogantry.controllers import asmc, pid, velocity

K = 3
SCALE = 2.5


@nb.njit(inline="always")
def _difference(a, b):
    """A helper returning a tuple (C: out-pointer)."""
    return a - b, a > b


@nb.njit
def tricky(a, b, c):
    """Groupings C must keep, Python's min/max, int / int, helpers, math."""
    x = a - (b - c)  # not a - b - c
    y = a / (b * c) + (a - b) * c
    z = -(a * b) - -c
    q, bigger = _difference(x, y)
    w = 1.0 if bigger and not (a < 0.0 or c > 1.0) else (-1.0 if q < 0.0 else 0.0)
    n = 7 / 2
    m = int(a * 10.0)
    if a > b:
        r = min(a, b, c)
    elif b > c:
        r = max(a, b)
    else:
        r = -abs(c)
    r += SCALE * K
    return (
        x + y * z + w * n + m + r
        + abs(c) ** b + math.exp(-a * a) + math.sqrt(abs(b)) + math.sin(a) * math.pi
    )  # fmt: skip


def test_translated_arithmetic_is_numba_bit_for_bit(tmp_path, compile_scalar):
    entry, source = compile_scalar(tricky, (REAL, REAL, REAL), tmp_path)
    rng = np.random.default_rng(7)
    args = rng.uniform(-2.0, 2.0, (2000, 3))
    # no zero divisors: numba raises ZeroDivisionError where C gives inf
    args[:4] = [[0.0, 1.0, 2.0], [1.0, 1.0, 1.0], [-1.0, 0.5, -0.0625], [2.0, -2.0, 0.5]]
    got = np.array([entry(*row) for row in args])
    expected = np.array([tricky(*row) for row in args])
    # the same IEEE operations in the same order: equal bit for bit (NaN == NaN here)
    np.testing.assert_array_equal(got, expected)
    assert "a - (b - c)" in source and "(double)7 / 2" in source
    assert "/* not a - b - c */" in source  # comments travel with their statement


def test_float32_translation_uses_float_and_f_functions(tmp_path, compile_scalar):
    entry, source = compile_scalar(tricky, (REAL, REAL, REAL), tmp_path, float32=True)
    assert "double" not in source.replace("(double)", "")
    assert "expf(" in source and "sqrtf(" in source and "2.5f" in source
    got, expected = entry(0.3, 1.2, -0.7), tricky(0.3, 1.2, -0.7)
    # single precision: about 10 float32 roundings of O(10) terms (eps32 = 1.2e-7)
    np.testing.assert_allclose(got, expected, rtol=1e-5)


def shadowing(a):
    double = a * 2.0
    pow = double + 1.0  # a C name on purpose
    return pow * math.exp(a)


def test_locals_named_like_c_keywords_are_renamed(tmp_path, compile_scalar):
    entry, source = compile_scalar(shadowing, (REAL,), tmp_path)
    assert "double double_ = a * 2.0;" in source and "pow_ * exp(a)" in source
    assert entry(0.75) == shadowing(0.75)  # the same three operations


def _source(func, bindings=None, prefix="tt"):
    t = Translator(prefix)
    names = func.__code__.co_varnames[: func.__code__.co_argcount]
    t.function(func, bindings or {n: Scalar() for n in names})
    return "\n".join(f.code for f in t.functions.values())


def test_struct_indices_become_named_fields():
    code = _source(
        pid.pid_step,
        {
            "p": Struct("P", pid.LAYOUT), "s": Struct("S", pid.STATE_LAYOUT),
            "y": Scalar(), "v": Scalar(), "t": Scalar(),
            "ref": REF, "sig": Struct("G", pid.SIGNALS),
        },
    )  # fmt: skip
    assert "p->Kp * er + p->Ki * s->integral" in code
    assert "sig->integral = s->integral;" in code
    assert "const P *p" in code and "S *s" in code  # parameters read-only, state written
    assert ", double t" not in code  # unused parameters are dropped


def test_module_constants_become_defines():
    t = Translator("cg")
    t.function(
        velocity.estimate_velocity,
        {"vp": Struct("VP", velocity.PARAM_LAYOUT), "vs": Struct("VS", velocity.STATE_LAYOUT),
         "y": Scalar(), "v_true": Constant("NAN")},
    )  # fmt: skip
    assert t.defines == {"CG_VELOCITY_IDEAL": "2", "CG_VELOCITY_LOWPASS": "0"}


def test_asmc_kernel_keeps_its_equation_comments():
    t = Translator("asmc")
    names = asmc.asmc_step.py_func.__code__.co_varnames[:7]
    bindings = dict(
        zip(names, (Struct("P", asmc.LAYOUT), Struct("S", asmc.STATE_LAYOUT), Scalar(),
                    Scalar(), Scalar(), REF,
                    Struct("G", asmc.SIGNALS)), strict=True)
    )  # fmt: skip
    fn = t.function(asmc.asmc_step, bindings)
    for text in ("/* (12) */", "/* (13) */", "/* (14) */", "/* dual observer (10)-(11) */"):
        assert text in fn.code
    assert "ASMC step [V]: eqs. (8)-(15)" in fn.code  # the docstring
    assert "st->theta1_hat += Ts * (-p->gamma1 * z0 * s);" in fn.code
