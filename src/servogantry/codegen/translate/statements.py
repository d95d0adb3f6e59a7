"""Pass 2 of the kernel translator: declarations and statements.

Where each local is declared (at its first assignment when every use lies
after it in the same block), then the C text of each statement, with the
``#`` comments of its source lines.
"""

from __future__ import annotations

import ast

from servogantry.codegen.translate.source import _c_comment
from servogantry.codegen.translate.subset import _AUGOPS


class _StatementWriter:
    """Pass 2 of ``_FunctionTranslator``: declarations, statements."""

    # --- declarations ---

    def _plan_declarations(self, body: list[ast.stmt]) -> None:
        """Where each local is declared: at its first assignment when every use
        lies later in the same block, else just before the statement of the
        innermost block that encloses all its uses."""
        paths: dict[str, list[tuple[tuple[int, int], ...]]] = {}

        def visit(stmts: list[ast.stmt], prefix: tuple):
            for i, st in enumerate(stmts):
                here = (*prefix, (id(stmts), i))
                names = set()
                if isinstance(st, ast.If):
                    names = {n.id for n in ast.walk(st.test) if isinstance(n, ast.Name)}
                    visit(st.body, here)
                    visit(st.orelse, here)
                else:
                    names = {n.id for n in ast.walk(st) if isinstance(n, ast.Name)}
                for name in names & set(self.locals):
                    paths.setdefault(name, []).append(here)

        visit(body, ())
        self._declare_at: dict[tuple[int, int], list[str]] = {}
        for name, ps in paths.items():
            k = 0  # length of the common prefix of all paths
            while all(len(p) > k and p[k] == ps[0][k] for p in ps):
                k += 1
            if all(len(p) > k and p[k][0] == ps[0][k][0] for p in ps):
                # all uses in one block, in different statements: before the first
                point = (ps[0][k][0], min(p[k][1] for p in ps))
            else:
                # the uses are in different branches of one statement: before it
                point = ps[0][k - 1]
            self._declare_at.setdefault(point, []).append(name)

    # --- pass 2: code ---

    def _block(self, stmts: list[ast.stmt], depth: int) -> str:
        out = []
        ind = "    " * depth
        for i, st in enumerate(stmts):
            out.append(self._leading_comments(st, ind))
            pending = self._declare_at.get((id(stmts), i), [])
            inline = None
            if (
                isinstance(st, ast.Assign)
                and isinstance(st.targets[0], ast.Name)
                and st.targets[0].id in pending
            ):
                inline = st.targets[0].id
            for name in pending:
                if name != inline:
                    local = self.locals[name]
                    out.append(f"{ind}{self.t.ctypes[local.type]} {local.cname};\n")
            out.append(self._stmt(st, depth, declare=inline))
        return "".join(out)

    def _leading_comments(self, st: ast.stmt, ind: str) -> str:
        lines = [
            f"{ind}/* {_c_comment(self.comments[n])} */\n"
            for n in range(self.last_line + 1, st.lineno)
            if n in self.comments
        ]
        self.last_line = max(self.last_line, st.lineno - 1)
        return "".join(lines)

    def _trailing(self, st: ast.stmt) -> str:
        end = st.lineno if isinstance(st, ast.If) else (st.end_lineno or st.lineno)
        texts = [self.comments[n] for n in range(st.lineno, end + 1) if n in self.comments]
        self.last_line = max(self.last_line, end)
        return "".join(f" /* {_c_comment(t)} */" for t in texts)

    def _stmt(self, st: ast.stmt, depth: int, declare: str | None = None) -> str:
        ind = "    " * depth
        if isinstance(st, ast.Assign):
            target = st.targets[0]
            if isinstance(target, ast.Tuple):
                return self._tuple_assign(st, target, ind)
            value = self._expr(st.value)[0]
            if isinstance(target, ast.Name):
                lhs = self._lhs_name(target.id)
                if declare is not None:
                    lhs = f"{self.t.ctypes[self.locals[declare].type]} {lhs}"
            else:
                lhs = self._load_binding(target)
            return f"{ind}{lhs} = {value};{self._trailing(st)}\n"
        if isinstance(st, ast.AugAssign):
            value = self._expr(st.value)[0]
            if isinstance(st.target, ast.Name):
                lhs = self._lhs_name(st.target.id)
                self._read(st.target.id)
            else:
                lhs = self._load_binding(st.target)
            return f"{ind}{lhs} {_AUGOPS[type(st.op)]} {value};{self._trailing(st)}\n"
        if isinstance(st, ast.If):
            return self._if(st, depth)
        if isinstance(st, ast.Return):
            trailing = self._trailing(st)
            if isinstance(st.value, ast.Tuple):
                codes = [self._expr(v)[0] for v in st.value.elts]
                outs = "".join(
                    f"{ind}*{o} = {c};\n" for o, c in zip(self.out_names, codes[1:], strict=True)
                )
                return f"{outs}{ind}return {codes[0]};{trailing}\n"
            return f"{ind}return {self._expr(st.value)[0]};{trailing}\n"
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Call):
            call = self._call_user(st.value, self._callee(st.value), ())
            return f"{ind}(void){call};{self._trailing(st)}\n"
        if isinstance(st, ast.Pass | ast.Expr):
            self._trailing(st)
            return ""
        self.fail(st, f"statement {type(st).__name__} is outside the translatable subset")

    def _if(self, st: ast.If, depth: int, chained: bool = False) -> str:
        ind = "    " * depth
        test = self._expr(st.test)[0]
        code = (" else " if chained else ind) + f"if ({test}) {{{self._trailing(st)}\n"
        code += self._block(st.body, depth + 1) + f"{ind}}}"
        if len(st.orelse) == 1 and isinstance(st.orelse[0], ast.If):
            code += self._if(st.orelse[0], depth, chained=True)
        elif st.orelse:
            code += " else {\n" + self._block(st.orelse, depth + 1) + f"{ind}}}"
        return code if chained else code + "\n"

    def _tuple_assign(self, st: ast.Assign, target: ast.Tuple, ind: str) -> str:
        callee = self._callee(st.value)
        pre = ""
        outs = []
        for elt, typ in zip(target.elts[1:], callee.returns[1:], strict=True):
            if elt.id == "_":
                self.discards += 1
                name = f"discard{self.discards}"
                pre += f"{ind}{self.t.ctypes[typ]} {name};\n"
                outs.append(name)
            else:
                outs.append(self._lhs_name(elt.id))
        call = self._call_user(st.value, callee, tuple(outs))
        first = target.elts[0]
        if first.id == "_":
            return f"{pre}{ind}(void){call};{self._trailing(st)}\n"
        return f"{pre}{ind}{self._lhs_name(first.id)} = {call};{self._trailing(st)}\n"

    def _lhs_name(self, name: str) -> str:
        if name in self.bindings:
            self.used.add(name)
            return name
        return self.locals[name].cname

    def _read(self, name: str) -> None:
        if name in self.locals:
            self.locals[name].reads += 1
