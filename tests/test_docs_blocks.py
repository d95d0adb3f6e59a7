"""Every Python block of the docs runs on its own when copied.

A reader copies one block, not a page: each fenced ```` ```python ```` block
of ``docs/**/*.md`` and ``README.md`` that the reader sees has its imports in
it and uses no name bound only by an earlier block of the page (markdown-exec's
``session=`` would hide that at build time). The check is static: the names a
block loads that it never binds (imports, assignments, ``def``/``class``,
``for``/``with``/``except`` targets, comprehension targets) and that are not
builtins. A shown block imports no docs-build-only module either (the modules
of ``docs/_scripts``, such as ``docs_helpers``): a reader does not have them.
``pycon``, ``console``, ``bash`` and other fences are not Python blocks.

A block markdown-exec runs without a ``source=`` option is hidden: the page
shows its output only (an inline figure, a table of fields), so it may use
the names of its session and the docs' helpers. Every other Python block is
shown: one with ``source=``, and one that is not executed.
"""

from __future__ import annotations

import ast
import builtins
import re
import symtable
import textwrap
from pathlib import Path

import pytest
from figure_axes import UNIT, axes_without_units

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# the modules only the docs build has (``docs/_scripts`` is on its path, see hooks.py)
BUILD_ONLY_MODULES = frozenset(p.stem for p in (DOCS / "_scripts").glob("*.py"))

_OPEN = re.compile(r"^(?P<indent>[ \t]*)(?P<ticks>`{3,}|~{3,})[ \t]*(?P<info>[^\n]*)$")
_PYTHON = {"python", "py", "python3"}
# names every module has without binding them
_MODULE_NAMES = {"__name__", "__file__", "__doc__", "__builtins__", "__spec__", "__loader__"}
_BUILTINS = set(dir(builtins)) | _MODULE_NAMES
# the options of a fence's info string: exec="on", source=block, session='s'
_OPTION = re.compile(
    r"""(?P<key>[\w-]+)=(?:"(?P<dq>[^"]*)"|'(?P<sq>[^']*)'|(?P<bare>[^\s"'{}]+))"""
)


def markdown_files() -> list[Path]:
    """The hand-written pages of the site (not ``docs/_*``) and the README."""
    pages = [p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0].startswith("_")]
    return [*sorted(pages), ROOT / "README.md"]


def fenced_blocks(markdown: str) -> list[tuple[int, str, str]]:
    """(line of the opening fence, language, code) of every fenced block.

    The code is dedented by the indent of its fence (see :func:`_fences`).
    """
    return [(n, lang, code) for n, lang, _, code in _fences(markdown)]


def _fences(markdown: str) -> list[tuple[int, str, str, str]]:
    """(line of the opening fence, language, info string, code) of every fenced block.

    The code is dedented by the indent of its fence (blocks inside admonitions,
    tabs or list items); a fence closes on a line of the same character, at
    least as long, and nothing else.
    """
    blocks = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        m = _OPEN.match(lines[i])
        if not m:
            i += 1
            continue
        ticks, indent = m.group("ticks"), m.group("indent")
        info = m.group("info").strip()
        lang = re.split(r"[\s{]", info, maxsplit=1)[0].lstrip(".").lower() if info else ""
        body = []
        j = i + 1
        while j < len(lines):
            stripped = lines[j].strip()
            if stripped.startswith(ticks) and set(stripped) == {ticks[0]}:
                break
            body.append(lines[j][len(indent) :] if lines[j].startswith(indent) else lines[j])
            j += 1
        blocks.append((i + 1, lang, info, textwrap.dedent("\n".join(body)) + "\n"))
        i = j + 1
    return blocks


def fence_options(info: str) -> dict[str, str]:
    """The ``key="value"`` options of a fence's info string (markdown-exec's)."""
    return {
        m.group("key"): next(v for v in m.group("dq", "sq", "bare") if v is not None)
        for m in _OPTION.finditer(info)
    }


def _on(value: str) -> bool:
    """A markdown-exec boolean option: anything but empty, no, off, false, 0."""
    return value.lower() not in {"", "no", "off", "false", "0"}


def is_hidden(info: str) -> bool:
    """Whether a reader never sees the block's code: markdown-exec runs it
    (``exec="on"``) and no ``source=`` option shows it."""
    options = fence_options(info)
    return _on(options.get("exec", "")) and not options.get("source")


def python_blocks(path: Path, *, shown_only: bool = True) -> list[tuple[int, str]]:
    """(line, code) of the Python blocks of a Markdown file: the shown ones, or all."""
    return shown_python_blocks(path.read_text(), shown_only=shown_only)


def shown_python_blocks(markdown: str, *, shown_only: bool = True) -> list[tuple[int, str]]:
    """(line, code) of the Python blocks of Markdown text a reader sees (or of all)."""
    return [
        (n, code)
        for n, lang, info, code in _fences(markdown)
        if lang in _PYTHON and not (shown_only and is_hidden(info))
    ]


def build_only_imports(code: str) -> list[str]:
    """The docs-build-only modules (:data:`BUILD_ONLY_MODULES`) the code imports, sorted."""
    found = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module]
        else:
            continue
        found |= {m.split(".")[0] for m in modules} & BUILD_ONLY_MODULES
    return sorted(found)


def undefined_names(code: str) -> list[str]:
    """Names the code loads but never binds (and that are not builtins), sorted."""
    top = symtable.symtable(code, "<block>", "exec")
    bound = {
        s.get_name()
        for s in top.get_symbols()
        if s.is_assigned() or s.is_imported() or s.is_namespace()
    }
    loaded: set[str] = set()

    def walk(table: symtable.SymbolTable) -> None:
        for s in table.get_symbols():
            if not s.is_referenced():
                continue
            if table.get_type() == "module" or s.is_global() or s.is_declared_global():
                loaded.add(s.get_name())
        for child in table.get_children():
            walk(child)

    walk(top)
    return sorted(loaded - bound - _BUILTINS)


def _all_blocks(*, shown_only: bool = True) -> list[tuple[str, int, str]]:
    return [
        (path.relative_to(ROOT).as_posix(), number, code)
        for path in markdown_files()
        for number, code in python_blocks(path, shown_only=shown_only)
    ]


def block_problems(code: str) -> list[str]:
    """Why a shown block does not run on its own when copied (none: it does).

    Raises SyntaxError for code that does not parse.
    """
    problems = []
    if names := undefined_names(code):
        problems.append(f"undefined: {', '.join(names)}")
    if helpers := build_only_imports(code):
        problems.append(
            f"imports docs-build-only {', '.join(helpers)} "
            "(use it in a hidden block of the same session, right after this one)"
        )
    return problems


def test_every_python_block_stands_alone():
    failures, broken = [], []
    for where, number, code in _all_blocks():
        try:
            problems = block_problems(code)
        except SyntaxError as error:
            broken.append(f"{where}:{number}: not valid Python: {error.msg} (line {error.lineno})")
            continue
        failures += [f"{where}:{number}: {problem}" for problem in problems]
    assert not broken, "Python blocks that do not parse:\n" + "\n".join(broken)
    assert not failures, (
        "Python blocks of the docs that do not run on their own when copied "
        "(add the imports and definitions they need to the block):\n" + "\n".join(failures)
    )


def test_the_check_sees_the_blocks_of_the_docs():
    blocks = _all_blocks()
    assert len(blocks) >= 30
    files = {where for where, _, _ in blocks}
    assert {"README.md", "docs/getting-started.md", "docs/theory.md"} <= files
    assert "docs_helpers" in BUILD_ONLY_MODULES
    # the hidden blocks exist (figures, field tables) and are left out
    assert len(_all_blocks(shown_only=False)) > len(blocks)


def test_a_hidden_block_is_skipped_and_a_shown_one_is_checked():
    text = "\n".join(
        [
            '```python exec="on" source="above" session="s"',
            "fig = make_figure()",
            "```",
            '```python exec="on" session="s" html="on"',
            "from docs_helpers import figure_html",
            "print(figure_html(fig, 'alt'))",
            "```",
            "```python exec='1' source=block",
            "shown = True",
            "```",
            "```python",
            "not_executed = True",
            "```",
            '```python exec="off"',
            "off = True",
            "```",
            '```python exec="on" source=""',
            "hidden_too = True",
            "```",
        ]
    )
    shown = shown_python_blocks(text)
    assert [n for n, _ in shown] == [1, 8, 11, 14]
    assert block_problems(shown[0][1]) == ["undefined: make_figure"]
    assert [n for n, _ in shown_python_blocks(text, shown_only=False)] == [1, 4, 8, 11, 14, 17]
    assert is_hidden('python exec="on" session="s" html="on"')
    assert not is_hidden('python exec="on" source="tabbed-left" result="text"')
    assert not is_hidden("python")


@pytest.mark.parametrize(
    ("code", "expected"),
    [
        ("from docs_helpers import figure_html\n", ["docs_helpers"]),
        ("import docs_helpers\n", ["docs_helpers"]),
        ("import numpy as np, reference\n", ["reference"]),
        ("import servogantry as sg\nfrom servogantry.controllers import ASMC\n", []),
        ("import matplotlib.pyplot as plt\n", []),
        ("from .docs_helpers import cli\n", []),
    ],
)
def test_build_only_imports(code, expected):
    assert build_only_imports(code) == expected


def test_a_shown_block_importing_docs_helpers_is_an_error():
    text = (
        '```python exec="on" source="block" html="on"\nfrom docs_helpers import figure_html\n```\n'
    )
    [(_, code)] = shown_python_blocks(text)
    assert undefined_names(code) == []  # the name check alone would pass it
    assert build_only_imports(code) == ["docs_helpers"]
    [problem] = block_problems(code)
    assert problem.startswith("imports docs-build-only docs_helpers")
    hidden = text.replace(' source="block"', "")
    assert shown_python_blocks(hidden) == []  # hidden: may import it


@pytest.mark.parametrize(
    ("code", "expected"),
    [
        ("import numpy as np\nx = np.zeros(3)\nprint(len(x))\n", []),
        ("x = np.zeros(3)\n", ["np"]),
        ("from a import b\nprint(b, c)\n", ["c"]),
        ("def f(y):\n    return y + z\n", ["z"]),
        ("def f(y):\n    return g(y)\n\ndef g(y):\n    return y\n", []),
        ("class A:\n    k = 1\n    def m(self):\n        return k\n", ["k"]),
        ("squares = [i * i for i in range(n)]\n", ["n"]),
        ("for i, j in pairs:\n    print(i, j)\n", ["pairs"]),
        ("with open('f') as fh:\n    fh.read()\n", []),
        ("try:\n    pass\nexcept ValueError as e:\n    print(e)\n", []),
        ("if (n := 3) > 2:\n    print(n)\n", []),
        ("print(__name__)\n", []),
        ("lambda t: t * gain\n", ["gain"]),
    ],
)
def test_undefined_names(code, expected):
    assert undefined_names(code) == expected


def test_fenced_blocks_languages_indent_and_nesting():
    text = "\n".join(
        [
            '```python exec="on" session="s"',
            "x = 1",
            "```",
            '=== "Tab"',
            "",
            "    ```python",
            "    y = x",
            "    ```",
            "````markdown",
            "```python",
            "inside = a_markdown_example",
            "```",
            "````",
            "```pycon",
            ">>> z",
            "```",
            "~~~py",
            "w = 2",
            "~~~",
        ]
    )
    found = [(n, lang, code) for n, lang, code in fenced_blocks(text) if lang in _PYTHON]
    assert found == [(1, "python", "x = 1\n"), (6, "python", "y = x\n"), (17, "py", "w = 2\n")]
    assert [lang for _, lang, _ in fenced_blocks(text)] == [
        "python",
        "python",
        "markdown",
        "pycon",
        "py",
    ]


def _axis_labels(code: str) -> list[str]:
    """The axis labels a block sets (``set_xlabel``/``set_ylabel``, ``set(xlabel=...)``);
    the literal parts of an f-string."""
    labels = []
    for node in ast.walk(ast.parse(code)):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
            continue
        values = []
        if node.func.attr in ("set_xlabel", "set_ylabel", "xlabel", "ylabel") and node.args:
            values.append(node.args[0])
        values += [k.value for k in node.keywords if k.arg in ("xlabel", "ylabel")]
        for value in values:
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                labels.append(value.value)
            elif isinstance(value, ast.JoinedStr):
                labels.append("".join(v.value for v in value.values if isinstance(v, ast.Constant)))
    return labels


def test_figures_of_the_docs_label_every_axis_with_a_unit():
    found, missing = 0, []
    for where, number, code in _all_blocks(shown_only=False):  # hidden figures too
        for label in _axis_labels(code):
            found += 1
            if not UNIT.search(label):
                missing.append(f"{where}:{number}: axis label {label!r} has no [unit]")
    assert found >= 10
    assert not missing, "\n".join(missing)


def test_result_plot_labels_every_axis_with_a_unit():
    """``SimulationResult.plot`` (the figure of Getting started): SI units on every panel,
    the core signals' and the built-in controllers' internal ones."""
    import matplotlib.pyplot as plt
    import numpy as np

    from servogantry.controllers import asmc, pid_lugre
    from servogantry.simulation import CORE_SIGNALS, SimulationResult, Status

    names = tuple(dict.fromkeys((*CORE_SIGNALS, *asmc.SIGNALS, *pid_lugre.SIGNALS)))
    time = np.linspace(0.0, 0.01, 11)
    result = SimulationResult(
        time=time,
        signals=np.outer(time, np.ones(len(names))),
        signal_names=names,
        status=Status.OK,
        params={},
        stats={},
        version="test",
    )
    fig = result.plot(names)
    assert not axes_without_units(fig), axes_without_units(fig)
    assert [ax.get_ylabel() for ax in fig.axes[:2]] == ["reference [m]", "reference_velocity [m/s]"]
    plt.close(fig)


def test_the_axis_check_finds_an_axis_without_a_unit():
    from matplotlib.figure import Figure

    fig = Figure()
    top, bottom, names = fig.subplots(3, 1)
    top.sharex(bottom)
    top.tick_params(labelbottom=False)  # hidden tick labels: named by the panel below
    top.plot([0, 1], [0, 1])
    top.set(ylabel="error [µm]", title="top")
    bottom.plot([0, 1], [0, 1])
    bottom.set(xlabel="time [s]", ylabel="error", title="bottom")
    names.bar(["pid", "asmc"], [1.0, 2.0])  # names on x: no unit
    names.set(ylabel="ratio [-]", title="names")
    assert axes_without_units(fig) == ["bottom: y axis 'error'"]
