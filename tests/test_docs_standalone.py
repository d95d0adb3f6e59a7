"""The repository stands alone: no file cites or needs a file outside it.

Scans every text file of the repository (``git ls-files`` when in a git
checkout: tracked files plus new ones not ignored; otherwise a walk of the
tree without build products) for

- references to the project's former design notes and style guide, which
  lived outside the repository (their content is now in ``docs/``:
  ``docs/theory.md`` and ``docs/scenarios.md``);
- relative paths to the shared folder next to the repository;
- absolute paths of a particular machine (a home or work directory);
- Markdown links whose target resolves outside the repository.

It fails with one ``file:line: text`` per hit.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# built from pieces so that this file does not match itself
_DESIGN = "design" + "/"
_PATTERNS = {
    "former design note": re.compile(re.escape(_DESIGN) + r"(?:asmc|scenarios)\.md"),
    "former style guide": re.compile(r"\bSTYLE" + r"\.md\b"),
    "shared folder outside the repository": re.compile(r"\.\./" + "shared" + r"\b"),
    "files of the shared folder": re.compile(
        r"(?<!\.\./)\b" + "shared" + r"/(?:bench|design|seed)\b"
    ),
    "absolute path of a machine": re.compile(
        r"(?<![\w.~/-])/(?:" + "wo" + r"rk|home|Users|root)/[\w.-]+"
    ),
}
_MD_LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)\s]*)?\)")
_SKIP_DIRS = {
    ".git", ".ci-venv", ".venv", "venv", "build", "dist", "site", "runs", "__pycache__",
    ".pytest_cache", ".ruff_cache", ".hypothesis", "node_modules",
}  # fmt: skip


def repository_files(root: Path = ROOT) -> list[Path]:
    """The repository's files: from git when possible, else a walk of the tree."""
    if (root / ".git").exists() and shutil.which("git"):
        done = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=root,
            capture_output=True,
            check=False,
        )
        if done.returncode == 0:
            names = sorted({n for n in done.stdout.decode().split("\0") if n})
            return [root / n for n in names if (root / n).is_file()]
    files = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = [d for d in dirs if d not in _SKIP_DIRS and not d.endswith(".egg-info")]
        files += [Path(folder) / n for n in names]
    return sorted(files)


def read_text(path: Path) -> str | None:
    """The file as text, or None for a binary file."""
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def outside_references(path: Path, text: str, root: Path = ROOT) -> list[str]:
    """``file:line: what: text`` for every reference to something outside the repository."""
    rel = path.relative_to(root).as_posix()
    hits = []
    for number, line in enumerate(text.splitlines(), start=1):
        for what, pattern in _PATTERNS.items():
            for m in pattern.finditer(line):
                hits.append(f"{rel}:{number}: {what}: {m.group(0)!r}")
        if path.suffix.lower() in (".md", ".markdown"):
            for m in _MD_LINK.finditer(line):
                target = m.group(1)
                if "://" in target or target.startswith(("mailto:", "/")):
                    continue
                resolved = (path.parent / target).resolve()
                if not resolved.is_relative_to(root.resolve()):
                    hits.append(f"{rel}:{number}: link outside the repository: {target!r}")
    return hits


def test_no_file_refers_to_anything_outside_the_repository():
    hits = []
    for path in repository_files():
        text = read_text(path)
        if text is not None:
            hits += outside_references(path, text)
    assert not hits, "references to files outside the repository:\n" + "\n".join(hits)


def test_the_scan_sees_the_repository():
    files = {p.relative_to(ROOT).as_posix() for p in repository_files()}
    assert {"README.md", "pyproject.toml", "docs/theory.md", "mkdocs.yml"} <= files
    assert not any(f.startswith((".git/", "build/")) for f in files)


def test_the_checker_finds_each_kind_of_reference(tmp_path):
    bad = tmp_path / "notes.md"
    lines = [
        "see " + _DESIGN + "asmc.md section 7",
        "defaults of " + _DESIGN + "scenarios.md",
        "as STYLE" + ".md says",
        "the anchor in ../" + "shared" + "/bench",
        "a file at /" + "work/main/src",
        "[up](../../elsewhere.md)",
        "figures of " + "shared" + "/bench/INTEGRATORS.md",
        "fine: docs/theory.md, https://example.org/" + "wo" + "rk/x, [ok](docs/theory.md)",
    ]
    bad.write_text("\n".join(lines))
    hits = outside_references(bad, bad.read_text(), root=tmp_path)
    assert [h.split(":")[1] for h in hits] == ["1", "2", "3", "4", "5", "6", "7"], hits


def test_binary_files_are_skipped(tmp_path):
    blob = tmp_path / "figure.png"
    blob.write_bytes(b"\x89PNG\0\0" + ("/" + "work/").encode())
    assert read_text(blob) is None
