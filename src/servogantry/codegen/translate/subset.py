"""The translatable subset: C types, operators, names; its error.

The names of :mod:`servogantry.codegen.translate` (whose docstring lists the
subset): the C types of values, the ``math`` functions and constants, the C
names a local must not shadow, the C operators with their precedence, and
:class:`TranslationError`, raised for anything outside the subset.
"""

from __future__ import annotations

import ast
import math

REAL = "real"
INT = "int"
BOOL = "bool"

#: ``math`` functions accepted, by arity (``numba`` maps them to the C library).
MATH_FUNCTIONS = {
    "exp": 1, "log": 1, "sqrt": 1, "sin": 1, "cos": 1, "tan": 1, "tanh": 1, "atan": 1,
    "fabs": 1, "atan2": 2,
}  # fmt: skip
#: ``math`` predicates accepted, by arity: booleans, emitted as the C99 ``math.h``
#: macro of the same name (type-generic: no ``f`` suffix in float32).
MATH_PREDICATES = {"isfinite": 1}
MATH_CONSTANTS = {"pi": math.pi, "e": math.e}

#: C keywords and math.h names a Python local must not shadow (renamed ``name_``).
C_RESERVED = frozenset(
    """
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch
    typedef union unsigned void volatile while _Bool _Complex _Imaginary NAN INFINITY exp
    expf log logf sqrt sqrtf sin sinf cos cosf tan tanf tanh tanhf atan atanf atan2 atan2f
    fabs fabsf pow powf isfinite isnan main
    """.split()  # noqa: SIM905
)

# C operator precedence (higher binds tighter)
_PRIMARY, _UNARY, _MUL, _ADD, _REL, _EQ, _AND, _OR, _COND = 100, 90, 80, 70, 60, 55, 40, 30, 20
_BINOPS = {ast.Add: ("+", _ADD), ast.Sub: ("-", _ADD), ast.Mult: ("*", _MUL), ast.Div: ("/", _MUL)}
_CMPOPS = {
    ast.Lt: ("<", _REL), ast.LtE: ("<=", _REL), ast.Gt: (">", _REL), ast.GtE: (">=", _REL),
    ast.Eq: ("==", _EQ), ast.NotEq: ("!=", _EQ),
}  # fmt: skip
_AUGOPS = {ast.Add: "+=", ast.Sub: "-=", ast.Mult: "*=", ast.Div: "/="}


class TranslationError(ValueError):
    """A kernel uses a construct outside the translatable subset."""
