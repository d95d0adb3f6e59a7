"""How kernel parameters are passed in C; translated functions.

A binding says how one parameter of a kernel becomes C: a by-value scalar
(:class:`Scalar`), a struct pointer (:class:`Struct`), separate scalars
(:class:`Vector`) or a fixed C expression (:class:`Constant`). A
:class:`CFunction` is a function translated for one set of bindings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from servogantry.codegen.translate.subset import BOOL, INT, REAL


@dataclass(frozen=True)
class Scalar:
    """A by-value scalar parameter of C type ``type`` (REAL, INT or BOOL)."""

    type: str = REAL


@dataclass(frozen=True)
class Struct:
    """A packed float64 array seen as a C struct: ``arr[i]`` -> ``ptr->fields[i]``."""

    ctype: str
    fields: tuple[str, ...]


@dataclass(frozen=True)
class Vector:
    """A small array passed as separate scalars: ``arr[i]`` -> the scalar ``names[i]``."""

    names: tuple[str, ...]


@dataclass(frozen=True)
class Constant:
    """A parameter replaced by a C expression (no C parameter)."""

    code: str
    type: str = REAL


Binding = Scalar | Struct | Vector | Constant


@dataclass
class CFunction:
    """A translated function: its C name, signature and body."""

    c_name: str
    py_name: str
    params: list[tuple[str, Binding]]
    returns: tuple[str, ...]
    used: set[str]
    written: set[str]
    code: str = ""

    def c_params(self, ctypes: Mapping[str, str]) -> list[tuple[str, Binding, str]]:
        """``(name, binding, C declaration)`` of the C parameters, in order."""
        out = []
        for name, b in self.params:
            if isinstance(b, Scalar) and name in self.used:
                out.append((name, b, f"{ctypes[b.type]} {name}"))
            elif isinstance(b, Struct) and name in self.used:
                const = "" if name in self.written else "const "
                out.append((name, b, f"{const}{b.ctype} *{name}"))
            elif isinstance(b, Vector):
                for element in b.names:
                    if element in self.used:
                        out.append((element, Scalar(REAL), f"{ctypes[REAL]} {element}"))
        return out

    def call(self, args: Mapping[str, str], outs: tuple[str, ...] = ()) -> str:
        """C call expression; ``args`` maps each used C parameter to its argument code."""
        parts = [args[name] for name, _, _ in self.c_params({REAL: "", INT: "", BOOL: ""})]
        parts += [f"&{o}" for o in outs]
        return f"{self.c_name}({', '.join(parts)})"


@dataclass
class _Local:
    type: str
    cname: str
    reads: int = 0
