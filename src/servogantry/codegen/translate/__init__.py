"""Translate the numba step kernels to C99, from their own Python source.

The controller kernels are written once, as ``numba.njit`` functions in a small
scalar subset of Python. :class:`Translator` reads the source of those very
functions (``inspect.getsource`` + :mod:`ast`) and emits equivalent C99, so the
simulator and the generated code share one description of each law. The
translator is strict: anything outside the subset below raises
:class:`TranslationError` naming the function, the line and the construct.

Accepted subset
---------------
Statements
    ``name = expr``; ``a, b = helper(...)`` (a helper returning a tuple);
    ``arr[INDEX] = expr``; augmented ``+= -= *= /=`` on a name or ``arr[INDEX]``;
    ``if``/``elif``/``else``; ``return expr`` or ``return a, b`` (helpers
    only); ``f(...)`` of a helper as a statement (its value discarded,
    ``(void)f(...)``); ``pass``; the docstring (emitted as a C comment, as are
    the ``#`` comments of the body).
Expressions
    float, int and bool literals; local names; module-level ``int``/``float``
    constants (emitted as ``#define``); ``+ - * /`` (``/`` of two ints is
    true division, as in Python); ``x ** y`` with a non-literal exponent
    (``pow``); unary ``-``, ``+`` and ``not``; one comparison per
    ``Compare``; ``and``/``or`` of booleans; ``a if c else b``;
    ``math.exp/log/sqrt/sin/cos/tan/tanh/atan/atan2/fabs``, ``math.pi``,
    ``math.e``; ``math.isfinite`` (a boolean, C99's ``isfinite``); ``abs``,
    ``min``, ``max`` (Python's semantics: ``min(a, b)`` is ``b < a ? b : a``,
    as numba compiles it), ``int(x)`` (truncation),
    ``float(x)``; calls of other numba or plain functions of the subset
    (translated as ``static`` C functions, specialised per argument binding).
Parameters
    Plain positional ones; a default value is ignored (every parameter is
    bound, and a translated call passes every argument).
Arrays
    A parameter bound to a :class:`Struct` is a C struct pointer: ``p[_LAM]``
    (the index a constant expression of literals and module ``int``
    constants) becomes ``p->lam`` through the packing layout (the struct's
    field names). A parameter bound to a :class:`Vector` (the reference
    ``ref``) becomes separate scalars, ``ref[1]`` -> ``yd_dot``.

Everything else (loops, slices, attributes other than ``math.*``,
``//``, ``%``, chained comparisons, keyword arguments, integer-literal
exponents, ...) is refused.

Arithmetic is emitted operation for operation, in Python's evaluation order
(every non-associative grouping parenthesised), so that C compiled without
value-changing optimisation (ISO C mode, no ``-ffast-math``, FP contraction off)
computes the same IEEE 754 results as the numba kernel.

Modules
-------
- :mod:`~servogantry.codegen.translate.subset`: the C types, operators and
  names of the subset, and :class:`TranslationError`;
- :mod:`~servogantry.codegen.translate.bindings`: how a parameter is passed
  (:class:`Scalar`, :class:`Struct`, :class:`Vector`, :class:`Constant`)
  and the translated :class:`CFunction`;
- :mod:`~servogantry.codegen.translate.source`: the Python function behind
  a numba dispatcher and its ``#`` comments;
- :mod:`~servogantry.codegen.translate.translator`: :class:`Translator`, one
  C translation unit, and the translation of one function;
- :mod:`~servogantry.codegen.translate.inference`: pass 1, the types;
- :mod:`~servogantry.codegen.translate.statements` and
  :mod:`~servogantry.codegen.translate.expressions`: pass 2, the C code.
"""

from servogantry.codegen.translate.bindings import (
    Binding,
    CFunction,
    Constant,
    Scalar,
    Struct,
    Vector,
)
from servogantry.codegen.translate.subset import (
    BOOL,
    C_RESERVED,
    INT,
    MATH_CONSTANTS,
    MATH_FUNCTIONS,
    MATH_PREDICATES,
    REAL,
    TranslationError,
)
from servogantry.codegen.translate.translator import Translator
from servogantry.compiled import announce_compilation

announce_compilation()  # a first compilation of this module's kernels says so

__all__ = [
    "BOOL",
    "C_RESERVED",
    "INT",
    "MATH_CONSTANTS",
    "MATH_FUNCTIONS",
    "MATH_PREDICATES",
    "REAL",
    "Binding",
    "CFunction",
    "Constant",
    "Scalar",
    "Struct",
    "TranslationError",
    "Translator",
    "Vector",
]
