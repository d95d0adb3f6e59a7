"""The package's layout: layers that point down, no import circles, small modules.

Every import counts, deferred ones inside functions and ``TYPE_CHECKING`` ones
too: an import hidden in a function that closes a circle is still a circle in
the design. A package's ``__init__`` re-exporting its own modules is not one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import servogantry

PACKAGE = Path(servogantry.__file__).resolve().parent

#: Layers, lowest first; a module may import only from its own package or a
#: lower layer. Plain-Python helpers, then the numba options (``compiled``), are the foundation.
LAYERS = (
    ("about", "errors", "formatting", "lazy"),
    ("compiled",),
    ("models",),
    ("friction", "records"),  # friction: the public name of models.friction
    ("controllers",),
    ("simulation",),
    ("frequency",),
    ("tuning", "identification", "sweeps", "realtime", "codegen"),
    ("comparison", "envs"),
    ("cli",),
)
LAYER_OF = {pkg: i for i, names in enumerate(LAYERS) for pkg in names}

MAX_LINES = 450


def _modules() -> dict[str, Path]:
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        parts = ["servogantry", *path.relative_to(PACKAGE).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Package modules that module ``name`` imports, anywhere in its body."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")[: None if is_package else -1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join([*base, *([node.module] if node.module else [])])
            else:
                prefix = node.module
            for alias in node.names:
                sub = f"{prefix}.{alias.name}"
                # ``from pkg import submodule`` imports the submodule, not pkg's body
                found.add(sub if sub in MODULES else prefix)
    return {m for m in found if m in MODULES and m != name}


def _graph() -> dict[str, set[str]]:
    graph = {}
    for name, path in MODULES.items():
        deps = _imports(name, path)
        if path.name == "__init__.py":  # re-exports of its own modules are no circle
            deps = {d for d in deps if not d.startswith(name + ".")}
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _top(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def test_the_checker_sees_a_circle_and_a_deferred_import():
    # tolerance: none, a graph property
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    deps = _imports("servogantry.comparison.run", MODULES["servogantry.comparison.run"])
    assert "servogantry.tuning" in deps


def test_no_import_circles():
    assert _cycles(_graph()) == []


def test_every_package_has_a_layer():
    tops = {_top(m) for m in MODULES} - {None}
    assert tops <= set(LAYER_OF), sorted(tops - set(LAYER_OF))


def test_layers_point_down():
    upward = []
    for name, deps in _graph().items():
        src = _top(name)
        if src is None:
            continue
        for dep in deps:
            dst = _top(dep)
            if dst is None:
                upward.append(f"{name} -> {dep} (the top-level package)")
            elif dst != src and LAYER_OF[dst] >= LAYER_OF[src]:
                upward.append(f"{name} -> {dep}")
    assert upward == []


def test_no_module_over_the_line():
    long = {
        name: n
        for name, path in MODULES.items()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}
