"""The kernel translator: one C unit, one function at a time.

:class:`Translator` holds one C translation unit (the translated functions,
the ``#define`` constants, the ``min``/``max`` helpers); ``_FunctionTranslator``
translates one Python function for one set of parameter bindings, in two
passes: the types (:mod:`servogantry.codegen.translate.inference`), then the
code (:mod:`servogantry.codegen.translate.statements` and
:mod:`servogantry.codegen.translate.expressions`).
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from servogantry.codegen.translate.bindings import Binding, CFunction, Vector, _Local
from servogantry.codegen.translate.expressions import _ExpressionWriter
from servogantry.codegen.translate.inference import _TypeInference
from servogantry.codegen.translate.source import _c_comment, _comments, _kernel_function
from servogantry.codegen.translate.statements import _StatementWriter
from servogantry.codegen.translate.subset import BOOL, C_RESERVED, INT, REAL, TranslationError


@dataclass
class Translator:
    """Translate kernels and everything they call into one C translation unit.

    Parameters
    ----------
    prefix : str
        Prefix of every emitted C name (functions ``prefix_*``, macros ``PREFIX_*``).
    float32 : bool
        Emit ``float`` arithmetic (literals with ``f``, ``expf``, ...) instead of ``double``.
    """

    prefix: str
    float32: bool = False
    functions: dict[tuple, CFunction] = field(default_factory=dict)
    defines: dict[str, str] = field(default_factory=dict)
    helpers: set[str] = field(default_factory=set)
    _names: set[str] = field(default_factory=set)

    @property
    def real(self) -> str:
        """The C floating-point type."""
        return "float" if self.float32 else "double"

    @property
    def ctypes(self) -> dict[str, str]:
        return {REAL: self.real, INT: "int", BOOL: "int"}

    def literal(self, value: float) -> str:
        """C literal of a finite float (shortest round-trip decimal)."""
        if not math.isfinite(value):
            raise TranslationError(f"non-finite constant {value!r} cannot be emitted")
        text = repr(float(value))
        return text + ("f" if self.float32 else "")

    def math_name(self, name: str) -> str:
        return name + ("f" if self.float32 else "")

    def function(self, func: Callable, bindings: Mapping[str, Binding]) -> CFunction:
        """Translate ``func`` (a numba dispatcher or plain function) for ``bindings``.

        Parameters
        ----------
        func : callable
            The kernel; its Python source is translated.
        bindings : mapping
            How each parameter is passed (:class:`Scalar`, :class:`Struct`,
            :class:`Vector` or :class:`Constant`), by parameter name.

        Returns
        -------
        CFunction
            The translated function (also stored, with its callees, in
            ``functions`` in dependency order).
        """
        py = _kernel_function(func)
        key = (py.__module__, py.__qualname__, tuple(sorted(bindings.items(), key=str)))
        if key in self.functions:
            return self.functions[key]
        fn = _FunctionTranslator(self, py, dict(bindings)).translate()
        self.functions[key] = fn
        return fn

    def unique_c_name(self, base: str) -> str:
        name, i = base, 2
        while name in self._names:
            name, i = f"{base}_{i}", i + 1
        self._names.add(name)
        return name

    def define(self, module: str, name: str, value: int | float) -> str:
        """``#define`` for a module-level constant; returns the macro name."""
        macro = f"{self.prefix}_{module.rsplit('.', 1)[-1]}_{name.lstrip('_')}".upper()
        code = str(value) if isinstance(value, int) else self.literal(value)
        if self.defines.get(macro, code) != code:
            raise TranslationError(f"constant {module}.{name}: macro {macro} already defined")
        self.defines[macro] = code
        return macro

    def helper_definitions(self) -> list[str]:
        """C definitions of the ``min``/``max`` helpers used (Python semantics)."""
        r, out = self.real, []
        for kind, op in (("min", "<"), ("max", ">")):
            if kind in self.helpers:
                out.append(
                    f"/* Python's {kind}(a, b): b if b {op} a else a (numba compiles it so) */\n"
                    f"static {r} {self.prefix}_{kind}({r} a, {r} b)\n"
                    f"{{\n    return b {op} a ? b : a;\n}}\n"
                )
        return out


class _FunctionTranslator(_TypeInference, _StatementWriter, _ExpressionWriter):
    """Translate one Python function for one set of parameter bindings."""

    def __init__(self, owner: Translator, py: Callable, bindings: dict[str, Binding]) -> None:
        self.t = owner
        self.py = py
        self.where = f"{py.__module__}.{py.__qualname__}"
        self.globals = py.__globals__
        if py.__closure__:
            raise TranslationError(f"{self.where}: closures are not translatable")
        try:
            lines, self.first_line = inspect.getsourcelines(py)
        except (OSError, TypeError) as err:
            raise TranslationError(f"{self.where}: source not available ({err})") from None
        self.source = textwrap.dedent("".join(lines))
        tree = ast.parse(self.source)
        if len(tree.body) != 1 or not isinstance(tree.body[0], ast.FunctionDef):
            raise TranslationError(f"{self.where}: expected a single function definition")
        self.node: ast.FunctionDef = tree.body[0]
        self.comments = _comments(self.source)
        args = self.node.args
        if args.vararg or args.kwarg or args.kwonlyargs or args.posonlyargs:
            self.fail(self.node, "only plain positional parameters are translatable")
        # a default value is ignored: every parameter is bound (callers pass every argument)
        self.param_names = [a.arg for a in args.args]
        if set(self.param_names) != set(bindings):
            raise TranslationError(
                f"{self.where}: bindings {sorted(bindings)} do not match the parameters "
                f"{self.param_names}"
            )
        self.bindings = bindings
        self.locals: dict[str, _Local] = {}
        self.used: set[str] = set()
        self.written: set[str] = set()
        self.returns: tuple[str, ...] | None = None
        self.discards = 0
        self.out_names: tuple[str, ...] = ()
        self.declared: set[str] = set()
        self.last_line = 0
        for name, b in bindings.items():
            for c_name in b.names if isinstance(b, Vector) else (name,):
                if c_name in C_RESERVED or not c_name.isidentifier():
                    self.fail(self.node, f"parameter {c_name!r} is not usable as a C name")
        self.vector_names = {e for b in bindings.values() if isinstance(b, Vector) for e in b.names}

    # --- errors and names ---

    def fail(self, node: ast.AST, message: str):
        line = self.first_line + getattr(node, "lineno", 1) - 1
        raise TranslationError(f"{self.where} (line {line}): {message}")

    def _check_name(self, name: str, node: ast.AST) -> None:
        if name in self.vector_names:
            self.fail(node, f"local {name!r} clashes with an element of an array parameter")

    def _cname(self, name: str) -> str:
        if name == "_":
            return name
        if name in C_RESERVED or name.lower().startswith(self.t.prefix.lower() + "_"):
            return name + "_"
        return name

    # --- top level ---

    def translate(self) -> CFunction:
        body = list(self.node.body)
        doc = ast.get_docstring(self.node, clean=True)
        if doc is not None:
            body = body[1:]
        self._infer_block(body)
        self._plan_declarations(body)
        if self.returns is None:
            self.fail(self.node, "a kernel must return a value")
        self.c_name = self.t.unique_c_name(f"{self.t.prefix}_{self.node.name.lstrip('_')}")
        self.out_names = tuple(f"ret{i}" for i in range(1, len(self.returns)))
        body_code = self._block(body, 1)
        for name, local in self.locals.items():
            if local.reads == 0 and name != "_":
                self.fail(self.node, f"local {name!r} is assigned but never read")
        fn = CFunction(
            c_name=self.c_name,
            py_name=self.where,
            params=[(n, self.bindings[n]) for n in self.param_names],
            returns=self.returns,
            used=set(self.used),
            written=set(self.written),
        )
        ctypes = self.t.ctypes
        params = [decl for _, _, decl in fn.c_params(ctypes)]
        params += [
            f"{ctypes[r]} *{o}" for r, o in zip(self.returns[1:], self.out_names, strict=True)
        ]
        signature = f"static {ctypes[self.returns[0]]} {self.c_name}({', '.join(params) or 'void'})"
        head = f"/* {self.where}\n"
        if doc:
            head += "".join(f" * {_c_comment(line)}".rstrip() + "\n" for line in doc.splitlines())
        head += " */\n"
        fn.code = f"{head}{signature}\n{{\n{body_code}}}\n"
        return fn
