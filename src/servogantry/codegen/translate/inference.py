"""Pass 1 of the kernel translator: the types of a function.

Every local gets one C type (``REAL``, ``INT`` or ``BOOL``) from its
assignments, every call its return types (translating the helpers it
calls), every ``arr[INDEX]`` its struct field or vector element; a
construct outside the subset is refused here, before any code is written.
"""

from __future__ import annotations

import ast
import inspect
import math
from typing import Any

from servogantry.codegen.translate.bindings import (
    Binding,
    CFunction,
    Constant,
    Scalar,
    Struct,
    Vector,
    _Local,
)
from servogantry.codegen.translate.source import _kernel_function
from servogantry.codegen.translate.subset import (
    _AUGOPS,
    _BINOPS,
    _CMPOPS,
    BOOL,
    INT,
    MATH_CONSTANTS,
    MATH_FUNCTIONS,
    MATH_PREDICATES,
    REAL,
)


class _TypeInference:
    """Pass 1 of ``_FunctionTranslator``: types, fields, callees."""

    # --- pass 1: types ---

    def _infer_block(self, stmts: list[ast.stmt]) -> None:
        for st in stmts:
            self._infer_stmt(st)

    def _set_local(self, name: str, typ: str, node: ast.AST) -> None:
        if name in self.bindings:
            b = self.bindings[name]
            if not isinstance(b, Scalar):
                self.fail(node, f"cannot assign to parameter {name!r} ({type(b).__name__})")
            if b.type != typ:
                self.fail(node, f"parameter {name!r} of type {b.type} assigned a {typ}")
            return
        local = self.locals.get(name)
        if local is None:
            self._check_name(name, node)
            self.locals[name] = _Local(typ, self._cname(name))
        elif local.type != typ:
            self.fail(node, f"{name!r} is assigned both {local.type} and {typ} values")

    def _infer_stmt(self, st: ast.stmt) -> None:
        if isinstance(st, ast.Assign):
            if len(st.targets) != 1:
                self.fail(st, "chained assignment a = b = ... is not translatable")
            target = st.targets[0]
            if isinstance(target, ast.Tuple):
                types = self._call_returns(st.value, len(target.elts))
                for elt, typ in zip(target.elts, types, strict=True):
                    if not isinstance(elt, ast.Name):
                        self.fail(elt, "tuple targets must be plain names")
                    if elt.id != "_":
                        self._set_local(elt.id, typ, elt)
                return
            typ = self._type(st.value)
            if isinstance(target, ast.Name):
                self._set_local(target.id, typ, target)
            elif isinstance(target, ast.Subscript):
                self._store_binding(target)
                if typ == BOOL:
                    self.fail(st, "storing a boolean into an array")
            else:
                self.fail(target, f"assignment to {type(target).__name__} is not translatable")
        elif isinstance(st, ast.AugAssign):
            if type(st.op) not in _AUGOPS:
                self.fail(st, f"augmented operator {type(st.op).__name__} is not translatable")
            typ = self._type(st.value)
            if isinstance(st.target, ast.Name):
                current = self._name_type(st.target)
                if _promote(current, typ) != current or current == BOOL:
                    self.fail(st, f"{st.target.id!r} ({current}) updated with a {typ} value")
            elif isinstance(st.target, ast.Subscript):
                self._store_binding(st.target)
            else:
                self.fail(st.target, "augmented assignment target must be a name or arr[i]")
        elif isinstance(st, ast.If):
            self._type(st.test)
            self._infer_block(st.body)
            self._infer_block(st.orelse)
        elif isinstance(st, ast.Return):
            if st.value is None:
                self.fail(st, "a bare return is not translatable (kernels return a value)")
            values = st.value.elts if isinstance(st.value, ast.Tuple) else [st.value]
            types = tuple(self._type(v) for v in values)
            if len(values) > 1:
                for v in values:
                    if any(isinstance(n, ast.Call) and self._is_user_call(n) for n in ast.walk(v)):
                        self.fail(v, "calls inside a tuple return are not translatable")
            if self.returns is None:
                self.returns = types
            elif len(types) != len(self.returns) or any(
                _promote(a, b) != a for a, b in zip(self.returns, types, strict=True)
            ):
                self.fail(st, f"return types {types} differ from an earlier {self.returns}")
        elif isinstance(st, ast.Pass):
            pass
        elif isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            pass  # a string or number statement: no effect
        elif (
            isinstance(st, ast.Expr)
            and isinstance(st.value, ast.Call)
            and isinstance(st.value.func, ast.Name)
            and self._is_user_call(st.value)
        ):
            # f(...) as a statement: a helper called for its effect, its value discarded
            if len(self._call_returns(st.value, len(self._callee(st.value).returns))) != 1:
                self.fail(st, "a tuple-returning call as a statement: unpack it, a, _ = f(...)")
        else:
            self.fail(st, f"statement {type(st).__name__} is outside the translatable subset")

    def _store_binding(self, target: ast.Subscript) -> None:
        if not isinstance(target.value, ast.Name):
            self.fail(target, "only arr[i] of a parameter array can be assigned")
        name = target.value.id
        b = self.bindings.get(name)
        if not isinstance(b, Struct):
            self.fail(target, f"{name!r} is not a writable array parameter")
        self._field(target)
        self.written.add(name)
        self.used.add(name)

    def _is_user_call(self, node: ast.Call) -> bool:
        return isinstance(node.func, ast.Name) and node.func.id not in (
            "abs", "min", "max", "int", "float",
        ) and callable(self.globals.get(node.func.id))  # fmt: skip

    def _name_type(self, node: ast.Name) -> str:
        name = node.id
        if name in self.locals:
            return self.locals[name].type
        if name in self.bindings:
            b = self.bindings[name]
            if isinstance(b, Scalar | Constant):
                return b.type
            self.fail(node, f"array parameter {name!r} used as a scalar")
        value = self._global(node)
        return INT if isinstance(value, int) else REAL

    def _global(self, node: ast.Name) -> Any:
        if node.id not in self.globals:
            self.fail(node, f"name {node.id!r} is not defined before use")
        value = self.globals[node.id]
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(
                node, f"global {node.id!r} ({type(value).__name__}) is not an int/float constant"
            )
        return value

    def _type(self, node: ast.expr) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool):
                return BOOL
            if isinstance(node.value, int):
                return INT
            if isinstance(node.value, float):
                return REAL
            self.fail(node, f"constant {node.value!r} is not a number")
        if isinstance(node, ast.Name):
            if node.id not in self.locals and node.id not in self.bindings:
                self._global(node)
            return self._name_type(node)
        if isinstance(node, ast.Subscript):
            self._load_binding(node)
            return REAL
        if isinstance(node, ast.BinOp):
            left, right = self._type(node.left), self._type(node.right)
            if BOOL in (left, right):
                self.fail(node, "arithmetic on booleans is not translatable")
            if isinstance(node.op, ast.Pow):
                if isinstance(node.right, ast.Constant):
                    self.fail(
                        node,
                        "x ** <literal> is not translatable: write x * x (numba "
                        "expands integer powers, C's pow would round differently)",
                    )
                return REAL
            if type(node.op) not in _BINOPS:
                self.fail(node, f"operator {type(node.op).__name__} is not translatable")
            if isinstance(node.op, ast.Div):
                return REAL
            return _promote(left, right)
        if isinstance(node, ast.UnaryOp):
            typ = self._type(node.operand)
            if isinstance(node.op, ast.Not):
                if typ != BOOL:
                    self.fail(node, "'not' applies to booleans only")
                return BOOL
            if isinstance(node.op, ast.USub | ast.UAdd):
                if typ == BOOL:
                    self.fail(node, "unary minus of a boolean")
                return typ
            self.fail(node, f"unary {type(node.op).__name__} is not translatable")
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                self.fail(node, "chained comparisons are not translatable")
            if type(node.ops[0]) not in _CMPOPS:
                self.fail(node, f"comparison {type(node.ops[0]).__name__} is not translatable")
            types = (self._type(node.left), self._type(node.comparators[0]))
            if BOOL in types and types != (BOOL, BOOL):
                self.fail(node, "comparison of a boolean with a number")
            return BOOL
        if isinstance(node, ast.BoolOp):
            for v in node.values:
                if self._type(v) != BOOL:
                    self.fail(v, "'and'/'or' operands must be booleans (comparisons)")
            return BOOL
        if isinstance(node, ast.IfExp):
            if self._type(node.test) != BOOL:
                self.fail(node.test, "the condition of 'a if c else b' must be a boolean")
            a, b = self._type(node.body), self._type(node.orelse)
            if BOOL in (a, b) and a != b:
                self.fail(node, "'a if c else b' mixes booleans and numbers")
            return _promote(a, b)
        if isinstance(node, ast.Attribute):
            self._math_attr(node)
            return REAL
        if isinstance(node, ast.Call):
            types = self._call_returns(node, 1)
            return types[0]
        self.fail(node, f"expression {type(node).__name__} is outside the translatable subset")

    def _math_attr(self, node: ast.Attribute, call: bool = False) -> str:
        if not (isinstance(node.value, ast.Name) and self.globals.get(node.value.id) is math):
            self.fail(node, "attribute access other than math.<name> is not translatable")
        table = (MATH_FUNCTIONS | MATH_PREDICATES) if call else MATH_CONSTANTS
        if node.attr not in table:
            self.fail(node, f"math.{node.attr} is not in the translatable subset")
        return node.attr

    def _call_returns(self, node: ast.expr, n: int) -> tuple[str, ...]:
        if not isinstance(node, ast.Call):
            self.fail(node, "a tuple assignment needs a call of a tuple-returning function")
        if node.keywords:
            self.fail(node, "keyword arguments are not translatable")
        if any(isinstance(a, ast.Starred) for a in node.args):
            self.fail(node, "*args in calls are not translatable")
        arg_types = [self._type(a) for a in node.args if not self._is_array_arg(a)]
        f = node.func
        if isinstance(f, ast.Attribute):
            name = self._math_attr(f, call=True)
            arity = {**MATH_FUNCTIONS, **MATH_PREDICATES}[name]
            if len(node.args) != arity:
                self.fail(node, f"math.{name} takes {arity} argument(s)")
            if BOOL in arg_types:
                self.fail(node, f"math.{name} of a boolean")
            result: tuple[str, ...] = (BOOL,) if name in MATH_PREDICATES else (REAL,)
        elif isinstance(f, ast.Name) and f.id in ("abs", "min", "max", "int", "float"):
            if f.id in ("abs", "int", "float") and len(node.args) != 1:
                self.fail(node, f"{f.id}() takes one argument")
            if f.id in ("min", "max") and len(node.args) < 2:
                self.fail(node, f"{f.id}() needs at least two arguments")
            if BOOL in arg_types or len(arg_types) != len(node.args):
                self.fail(node, f"{f.id}() of a boolean or an array")
            if f.id == "abs" and arg_types[0] != REAL:
                self.fail(node, "abs() of an int is not translatable (use a float)")
            if f.id in ("min", "max") and INT in arg_types:
                self.fail(node, f"{f.id}() of ints is not translatable (use floats)")
            result = (INT,) if f.id == "int" else (REAL,)
        elif isinstance(f, ast.Name):
            callee = self._callee(node)
            result = callee.returns
        else:
            self.fail(node, "only math.<f>, builtins and module functions can be called")
        if len(result) != n:
            self.fail(node, f"call returns {len(result)} value(s), {n} expected")
        return result

    def _is_array_arg(self, node: ast.expr) -> bool:
        return isinstance(node, ast.Name) and isinstance(
            self.bindings.get(node.id), Struct | Vector
        )

    def _callee(self, node: ast.Call) -> CFunction:
        """Translate (or look up) the helper called by ``node`` for its argument bindings."""
        f = node.func
        if f.id in self.locals or f.id in self.bindings or f.id not in self.globals:
            self.fail(node, f"{f.id!r} is not a module-level function")
        target = self.globals[f.id]
        py = _kernel_function(target)
        if not inspect.isfunction(py):
            self.fail(node, f"{f.id!r} is not a function")
        params = list(inspect.signature(py).parameters)
        if len(params) != len(node.args):
            self.fail(node, f"{f.id}() takes {len(params)} arguments, {len(node.args)} given")
        bindings: dict[str, Binding] = {}
        for pname, arg in zip(params, node.args, strict=True):
            if self._is_array_arg(arg) or (
                isinstance(arg, ast.Name) and isinstance(self.bindings.get(arg.id), Constant)
            ):
                bindings[pname] = self.bindings[arg.id]
            else:
                bindings[pname] = Scalar(self._type(arg))
        try:
            return self.t.function(target, bindings)
        except RecursionError:
            self.fail(node, "recursive calls are not translatable")

    def _field(self, node: ast.Subscript) -> str:
        idx = self._const_index(node.slice)
        b = self.bindings[node.value.id]
        names = b.fields if isinstance(b, Struct) else b.names
        if not 0 <= idx < len(names):
            self.fail(
                node, f"index {idx} outside the layout of {node.value.id!r} ({len(names)} entries)"
            )
        return names[idx]

    def _load_binding(self, node: ast.Subscript) -> str:
        if not isinstance(node.value, ast.Name) or not isinstance(
            self.bindings.get(node.value.id), Struct | Vector
        ):
            self.fail(node, "only arr[i] of an array parameter is translatable")
        name = node.value.id
        element = self._field(node)
        if isinstance(self.bindings[name], Vector):
            self.used.add(element)
            return element
        self.used.add(name)
        return f"{name}->{element}"

    def _const_index(self, node: ast.expr) -> int:
        if isinstance(node, ast.Constant) and type(node.value) is int:
            return node.value
        if (
            isinstance(node, ast.Name)
            and node.id not in self.locals
            and node.id not in self.bindings
        ):
            value = self._global(node)
            if isinstance(value, int):
                return value
        if isinstance(node, ast.BinOp) and type(node.op) in (ast.Add, ast.Sub, ast.Mult):
            a, b = self._const_index(node.left), self._const_index(node.right)
            return {ast.Add: a + b, ast.Sub: a - b, ast.Mult: a * b}[type(node.op)]
        self.fail(
            node,
            "an array index must be a constant expression of int literals and "
            "module int constants (slices and computed indices are not translatable)",
        )


def _promote(a: str, b: str) -> str:
    if a == b:
        return a
    if BOOL in (a, b):
        return BOOL if a == b else REAL
    return REAL
