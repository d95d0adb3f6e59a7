"""The generated reference pages of the docs cover the whole public surface.

The API pages and the scenario-file reference are generated when the site is
built (``docs/_scripts/reference.py``, run by ``mkdocs build``). These tests
call the same generator, without mkdocs, and check that

- every package of the public API has a page, and every name of every
  ``__all__`` an entry, each object documented exactly once and linked from
  the other packages that re-export it;
- every key of every parameter model a scenario file can contain has a row
  (with a type and a default) in the section of its model.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


reference = _load("servogantry_docs_reference", ROOT / "docs" / "_scripts" / "reference.py")

#: The public import paths the documentation must cover.
REQUIRED_PACKAGES = {
    "servogantry",
    "servogantry.controllers",
    "servogantry.simulation",
    "servogantry.models",
    "servogantry.models.friction",
    "servogantry.identification",
    "servogantry.sweeps",
    "servogantry.realtime",
    "servogantry.codegen",
    "servogantry.tuning",
    "servogantry.comparison",
    "servogantry.records",
    "servogantry.envs",
}


@pytest.fixture(scope="module")
def entries():
    return reference.api_entries()


@pytest.fixture(scope="module")
def pages():
    return reference.api_pages()


def _nav_paths(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return [p for v in node.values() for p in _nav_paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in _nav_paths(v)]
    return []


def test_every_public_package_has_an_api_page(pages):
    assert set(reference.PUBLIC_PACKAGES) >= REQUIRED_PACKAGES
    for package in reference.PUBLIC_PACKAGES:
        assert reference.api_page_path(package) in pages
        assert package in reference.PACKAGE_SUMMARIES


def test_every_name_of_every_all_has_an_entry(entries):
    for package in reference.PUBLIC_PACKAGES:
        module = importlib.import_module(package)
        names = [e.name for e in entries if e.package == package]
        expected = list(getattr(module, "__all__", None) or reference.public_names(package))
        assert names == expected, package
        for name in names:
            assert hasattr(module, name), f"{package}.{name} is in __all__ but not importable"


def test_each_object_is_documented_once_at_a_package_that_exports_it(entries, pages):
    text = "\n".join(pages.values())
    for e in entries:
        home = importlib.import_module(e.home)
        assert getattr(home, e.name) is getattr(importlib.import_module(e.package), e.name)
        directive = f"\n::: {e.identifier}\n"
        assert text.count(directive) == 1, (e.path, text.count(directive))
        page = pages[reference.api_page_path(e.package)]
        assert f"[`{e.name}`][{e.identifier}]" in page, e.path


def test_objects_live_where_they_are_defined(entries):
    homes = {e.path: e.home for e in entries}
    assert homes["servogantry.Axis"] == "servogantry.models"
    assert homes["servogantry.LuGre"] == "servogantry.models.friction"
    assert homes["servogantry.simulate"] == "servogantry.simulation"
    assert homes["servogantry.controllers.ASMC"] == "servogantry.controllers"
    assert homes["servogantry.__version__"] == "servogantry"


def test_generated_pages_are_in_the_nav(pages):
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    nav = set(_nav_paths(config["nav"]))
    missing = {p for p in pages if p not in nav}
    assert not missing, f"generated pages missing from the nav of mkdocs.yml: {sorted(missing)}"
    assert {"reference/scenario-file.md", "examples.md", "theory.md"} <= nav


# --- the scenario file ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scenario_reference():
    return reference.scenario_file_reference()


def _sections(text: str) -> dict[str, str]:
    """Section anchor -> its text up to the next heading."""
    out: dict[str, str] = {}
    anchor = None
    for line in text.splitlines():
        m = re.match(r"^#+ .*\{#([\w-]+)\}\s*$", line)
        if m:
            anchor = m.group(1)
            out[anchor] = ""
        elif line.startswith("#"):
            anchor = None
        elif anchor is not None:
            out[anchor] += line + "\n"
    return out


def _cells(line: str) -> list[str]:
    """A Markdown table row's cells: split at pipes outside code spans, not escaped."""
    cells, current, code, previous = [], "", False, ""
    for ch in line.strip()[1:-1]:
        if ch == "`":
            code = not code
        if ch == "|" and not code and previous != "\\":
            cells.append(current.strip())
            current = ""
        else:
            current += ch
        previous = ch
    return [*cells, current.strip()]


def _rows(section: str) -> dict[str, list[str]]:
    rows = {}
    for line in section.splitlines():
        m = re.match(r"^\| `([^`]+)` \|", line)
        if m:
            rows[m.group(1)] = _cells(line)
    return rows


def test_every_scenario_key_has_a_row_in_its_section(scenario_reference):
    sections = _sections(scenario_reference)
    for anchor, fields in reference.scenario_reference_keys().items():
        assert anchor in sections, f"no section {{#{anchor}}} in the scenario reference"
        rows = _rows(sections[anchor])
        missing = [f for f in fields if f not in rows]
        assert not missing, f"section {anchor}: no row for {missing}"


def test_rows_give_type_and_default(scenario_reference):
    for anchor, section in _sections(scenario_reference).items():
        for key, cells in _rows(section).items():
            assert len(cells) == 6, (anchor, key, cells)
            assert cells[1], f"{anchor}.{key}: no type"
            assert cells[4], f"{anchor}.{key}: no default"


def test_units_and_ranges_come_from_the_models(scenario_reference):
    sections = _sections(scenario_reference)
    axis = _rows(sections["axis"])
    assert axis["M"][2] == "`kg`" and axis["M"][3] == "> 0" and axis["M"][4] == "`1.0`"
    lugre = _rows(sections["friction-lugre"])
    assert lugre["beta1"][2] == "`N s/m`" and lugre["beta1"][3] == ">= 0"
    asmc = _rows(sections["gains-asmc"])
    assert "`first-order`" in asmc["surface"][1] and "`integral`" in asmc["surface"][1]
    assert asmc["alpha"][3] == "> 0, < 1"
    top = _rows(sections["top-level"])
    assert "`M: 0.5`" in top["axis_y"][4]


def test_every_trajectory_kind_and_friction_model_is_documented(scenario_reference):
    from servogantry.models import FRICTION_MODELS
    from servogantry.simulation.paths import TRAJECTORIES_2D
    from servogantry.simulation.trajectories import TRAJECTORIES

    for kind in {**TRAJECTORIES, **TRAJECTORIES_2D}:
        assert f"`kind: {kind}` {{#trajectory-{kind}}}" in scenario_reference
    for model in FRICTION_MODELS:
        assert f"`model: {model}` {{#friction-{model}}}" in scenario_reference
    assert {"multi-sine", "chirp", "hold", "csv", "circle", "path"} <= {
        *TRAJECTORIES,
        *TRAJECTORIES_2D,
    }


def test_docstring_parameters_parser():
    class Doc:
        """Summary.

        Parameters
        ----------
        a, b : float
            Two [m].
        c
            One,
            on two lines [s].

        Returns
        -------
        d : float
        """

    found = reference.docstring_parameters(Doc)
    assert found == {"a": "(a, b) Two [m].", "b": "(a, b) Two [m].", "c": "One, on two lines [s]."}
    assert reference._unit(None, found["c"]) == "s"
    assert reference._unit("[low, high] of x [V]") == "V"
    assert reference._cell("`|s|` and |s|") == "`|s|` and \\|s\\|"
