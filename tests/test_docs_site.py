"""The docs site is built in CI, offline, and runs every example and Python block.

Checks on the sources only (the build itself is the CI step
``mkdocs build --strict``):

- every Python code block of a docs page is executed by markdown-exec at
  build time (``exec="on"``), so none can go stale unnoticed; the build's hook
  refuses the same blocks;
- every example script is run by ``tests/test_examples.py`` and, through the
  same list, by the generated Examples page;
- ``mkdocs.yml`` needs no network (no remote fonts, inventories or plugins
  that fetch), builds into a folder git ignores, and lists every page;
- CI installs the docs extra and runs the strict build; the README says how
  to build and serve the site;
- wide tables and code stay in the content column: the theme's stylesheet
  has the rules (the site adds no stylesheet of its own).
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


hooks = _load("servogantry_docs_hooks", DOCS / "_scripts" / "hooks.py")
reference = _load("servogantry_docs_reference", DOCS / "_scripts" / "reference.py")


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0].startswith("_"))


def _config() -> dict:
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text())


def _nav_paths(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return [p for v in node.values() for p in _nav_paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in _nav_paths(v)]
    return []


def _plugins(config: dict) -> dict[str, dict]:
    out = {}
    for item in config["plugins"]:
        if isinstance(item, str):
            out[item] = {}
        else:
            out.update(item)
    return out


def test_every_python_block_of_the_docs_is_executed():
    lazy = []
    for page in _pages():
        for number, lang, attrs in hooks.python_fences(page.read_text()):
            if not hooks._executed(attrs):
                lazy.append(f"{page.relative_to(ROOT)}:{number}: ```{lang}{attrs}")
    assert not lazy, 'Python blocks without exec="on" (they would not run in CI):\n' + "\n".join(
        lazy
    )


def test_the_docs_have_executed_python_blocks():
    executed = [
        (page.name, number)
        for page in _pages()
        for number, _, attrs in hooks.python_fences(page.read_text())
        if hooks._executed(attrs)
    ]
    pages = {name for name, _ in executed}
    assert {"getting-started.md", "controllers.md", "theory.md", "realtime.md"} <= pages
    assert len(executed) >= 30


def test_fence_parser_sees_openings_only():
    text = "\n".join(
        [
            '```python exec="on"',
            "```python",  # inside the first block: not an opening
            "```",
            "",
            "    ```py",
            "    x = 1",
            "    ```",
            "~~~bash",
            "```python",
            "~~~",
            "```text",
            "```",
        ]
    )
    assert [(n, lang) for n, lang, _ in hooks.python_fences(text)] == [(1, "python"), (5, "py")]


def test_every_example_runs_in_the_tests_and_the_docs():
    examples = reference.example_scripts()
    assert len(examples) >= 3
    runner = (ROOT / "tests" / "test_examples.py").read_text()
    assert 'glob("[0-9][0-9]_*.py")' in runner  # the same list as reference.example_scripts()
    assert sorted((ROOT / "examples").glob("[0-9][0-9]_*.py")) == examples


def test_the_build_needs_no_network():
    config = _config()
    assert config["theme"]["name"] == "material"
    assert config["theme"]["font"] is False  # no Google Fonts
    plugins = _plugins(config)
    assert set(plugins) <= {"search", "gen-files", "markdown-exec", "mkdocstrings"}
    python = plugins["mkdocstrings"]["handlers"]["python"]
    assert "inventories" not in python and "import" not in python  # no remote inventories
    assert "validation" in config
    assert all(config["validation"][k] == "warn" for k in ("anchors", "unrecognized_links"))


def test_the_site_is_built_into_an_ignored_folder():
    site = _config()["site_dir"]
    assert not Path(site).is_absolute() and not site.startswith("docs")
    if (ROOT / ".git").exists() and shutil.which("git"):
        done = subprocess.run(
            ["git", "check-ignore", "-q", f"{site}/index.html"], cwd=ROOT, check=False
        )
        assert done.returncode == 0, f"git does not ignore {site}/"


def test_every_page_is_in_the_nav():
    nav = set(_nav_paths(_config()["nav"]))
    missing = [p.relative_to(DOCS).as_posix() for p in _pages()]
    missing = [p for p in missing if p not in nav]
    assert not missing, f"pages not in the nav of mkdocs.yml: {missing}"


def test_ci_builds_the_docs_strictly():
    ci = (ROOT / ".ci" / "run").read_text()
    assert '".[test,docs]"' in ci
    assert "mkdocs build --strict" in ci
    pyproject = (ROOT / "pyproject.toml").read_text()
    for package in ("mkdocs", "mkdocs-material", "mkdocstrings-python", "markdown-exec"):
        assert f'"{package}' in pyproject, package
    readme = (ROOT / "README.md").read_text()
    assert 'pip install -e ".[docs]"' in readme and "mkdocs serve" in readme


def test_wide_tables_and_code_stay_in_the_content_column():
    """The theme's own stylesheet keeps wide content in the column, so the site adds none:
    a wide table scrolls in its own box (the wrapper the theme's script puts around it, or
    the table itself without the script), a long code line scrolls in its block, long
    inline code and links wrap, a figure shrinks to the column. Measured on the built site
    at 320 to 1600 px wide: nothing of a page reaches past the column outside such a box.
    A theme upgrade that drops one of these rules fails here."""
    material = pytest.importorskip("material")
    sheets = Path(material.__file__).parent / "templates" / "assets" / "stylesheets"
    css = "".join(p.read_text() for p in sheets.glob("main.*.min.css"))
    css = re.sub(r"\s*([{};:,>])\s*", r"\1", css)  # minified or not
    rules = {
        "table wrapper scrolls": r"\.md-typeset__scrollwrap\{[^}]*overflow-x:auto",
        "table scrolls": (
            r"\.md-typeset table:not\(\[class\]\)\{[^}]*max-width:100%;[^}]*overflow:auto"
        ),
        "code block scrolls": r"\.md-typeset pre>code\{[^}]*overflow:auto",
        "inline code wraps": r"\.md-typeset code\{[^}]*word-break:break-word",
        "text wraps": r"\.md-typeset\{[^}]*overflow-wrap:break-word",
        "figures shrink": r"\.md-typeset img,[^{]*\{[^}]*max-width:100%",
    }
    missing = [what for what, rule in rules.items() if not re.search(rule, css)]
    assert css and not missing, f"the theme's stylesheet no longer has: {missing}"
    # the rules apply to tables without a class: no page writes its own table or <pre>
    raw = [p.name for p in _pages() if re.search(r"<(table|pre)\b", p.read_text())]
    assert not raw, f"raw HTML tables or <pre> (not covered by the theme's rules): {raw}"
