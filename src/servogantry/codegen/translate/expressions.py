"""Pass 2 of the kernel translator: expressions and calls.

Each expression becomes its C code with its C precedence; every grouping
that C would read differently is parenthesised, so that the C arithmetic is
the numba kernel's, operation for operation, in Python's order.
"""

from __future__ import annotations

import ast
import inspect

from servogantry.codegen.translate.bindings import CFunction, Constant, Struct, Vector
from servogantry.codegen.translate.source import _kernel_function
from servogantry.codegen.translate.subset import (
    _AND,
    _BINOPS,
    _CMPOPS,
    _COND,
    _EQ,
    _OR,
    _PRIMARY,
    _UNARY,
    INT,
    MATH_CONSTANTS,
    MATH_PREDICATES,
    REAL,
)


class _ExpressionWriter:
    """Pass 2 of ``_FunctionTranslator``: expressions, calls."""

    # expressions: (code, precedence)

    def _expr(self, node: ast.expr) -> tuple[str, int]:
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool):
                return ("1" if v else "0"), _PRIMARY
            if isinstance(v, int):
                return str(v), _PRIMARY if v >= 0 else _UNARY
            return self.t.literal(v), _PRIMARY if v >= 0 else _UNARY
        if isinstance(node, ast.Name):
            name = node.id
            if name in self.locals:
                self._read(name)
                return self.locals[name].cname, _PRIMARY
            if name in self.bindings:
                b = self.bindings[name]
                if isinstance(b, Constant):
                    return b.code, _PRIMARY
                self.used.add(name)
                return name, _PRIMARY
            value = self._global(node)
            return self.t.define(self.py.__module__, name, value), _PRIMARY
        if isinstance(node, ast.Subscript):
            return self._load_binding(node), _PRIMARY
        if isinstance(node, ast.Attribute):
            return self.t.literal(MATH_CONSTANTS[self._math_attr(node)]), _PRIMARY
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                a, b = self._expr(node.left)[0], self._expr(node.right)[0]
                return f"{self.t.math_name('pow')}({a}, {b})", _PRIMARY
            op, prec = _BINOPS[type(node.op)]
            left_item = self._expr(node.left)
            if (
                isinstance(node.op, ast.Div)
                and self._type(node.left) == INT
                and self._type(node.right) == INT
            ):
                # Python's true division of two ints
                left_item = (f"({self.t.real}){self._paren(left_item, _UNARY, strict=False)}",
                             _UNARY)  # fmt: skip
            left = self._paren(left_item, prec, strict=False)
            right = self._paren(self._expr(node.right), prec, strict=True)
            return f"{left} {op} {right}", prec
        if isinstance(node, ast.UnaryOp):
            code, prec = self._expr(node.operand)
            if isinstance(node.op, ast.Not):
                return f"!{self._paren((code, prec), _UNARY, strict=True)}", _UNARY
            if isinstance(node.op, ast.UAdd):
                return code, prec
            inner = self._paren((code, prec), _UNARY, strict=True)
            if inner.startswith("-"):
                inner = f"({inner})"
            return f"-{inner}", _UNARY
        if isinstance(node, ast.Compare):
            op, prec = _CMPOPS[type(node.ops[0])]
            left = self._paren(self._expr(node.left), prec, strict=True)
            right = self._paren(self._expr(node.comparators[0]), prec, strict=True)
            return f"{left} {op} {right}", prec
        if isinstance(node, ast.BoolOp):
            op, prec = ("&&", _AND) if isinstance(node.op, ast.And) else ("||", _OR)
            parts = [self._paren(self._expr(v), _EQ, strict=False) for v in node.values]
            return f" {op} ".join(parts), prec
        if isinstance(node, ast.IfExp):
            test = self._paren(self._expr(node.test), _COND, strict=True)
            body = self._paren(self._expr(node.body), _COND, strict=True)
            orelse = self._paren(self._expr(node.orelse), _COND, strict=True)
            return f"{test} ? {body} : {orelse}", _COND
        if isinstance(node, ast.Call):
            return self._call(node), _PRIMARY
        self.fail(node, f"expression {type(node).__name__} is outside the translatable subset")

    @staticmethod
    def _paren(item: tuple[str, int], prec: int, strict: bool) -> str:
        code, p = item
        if p < prec or (strict and p == prec and p != _PRIMARY):
            return f"({code})"
        return code

    def _call(self, node: ast.Call) -> str:
        f = node.func
        if isinstance(f, ast.Attribute):
            name = self._math_attr(f, call=True)
            args = ", ".join(self._expr(a)[0] for a in node.args)
            if name in MATH_PREDICATES:  # C99 type-generic macro
                return f"{name}({args})"
            return f"{self.t.math_name(name)}({args})"
        if f.id == "abs":
            return f"{self.t.math_name('fabs')}({self._expr(node.args[0])[0]})"
        if f.id in ("min", "max"):
            self.t.helpers.add(f.id)
            code = self._expr(node.args[0])[0]
            for a in node.args[1:]:  # numba reduces left to right
                code = f"{self.t.prefix}_{f.id}({code}, {self._expr(a)[0]})"
            return code
        if f.id == "int":
            arg = node.args[0]
            if self._type(arg) == INT:
                return self._expr(arg)[0]
            return f"(int){self._paren(self._expr(arg), _UNARY, strict=False)}"
        if f.id == "float":
            arg = node.args[0]
            if self._type(arg) == REAL:
                return self._expr(arg)[0]
            return f"({self.t.real}){self._paren(self._expr(arg), _UNARY, strict=False)}"
        callee = self._callee(node)
        if len(callee.returns) != 1:
            self.fail(node, "a tuple-returning function must be unpacked: a, b = f(...)")
        return self._call_user(node, callee, ())

    def _call_user(self, node: ast.Call, callee: CFunction, outs: tuple[str, ...]) -> str:
        """Argument codes for the callee's used parameters (dropping unused ones)."""
        params = list(inspect.signature(_kernel_function(self.globals[node.func.id])).parameters)
        args: dict[str, str] = {}
        for pname, arg in zip(params, node.args, strict=True):
            b = callee.params[params.index(pname)][1]
            if isinstance(b, Constant):
                continue
            if isinstance(b, Vector):
                for element in b.names:
                    if element in callee.used:
                        self.used.add(element)
                        args[element] = element
                continue
            if isinstance(b, Struct):
                if pname in callee.used:
                    self.used.add(arg.id)
                    if pname in callee.written:
                        self.written.add(arg.id)
                    args[pname] = arg.id
                continue
            if pname in callee.used:
                args[pname] = self._expr(arg)[0]
            elif any(isinstance(n, ast.Call) for n in ast.walk(arg)):
                self.fail(arg, "a call as the argument of an unused parameter")
        return callee.call(args, outs)
