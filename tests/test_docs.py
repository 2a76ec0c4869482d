"""The repository explains itself: the equation map points at code that exists, and nothing refers
to documents outside the repository.

- docs/equations.md: every ``file::Item`` (or ``file::Type::method``) in its table names a file
  that exists and defines that item (a Rust ``fn``/``struct``/``enum``/``const``/``trait``/``type``
  or a Python ``def``/``class``), so the map cannot rot when code moves;
- every relative Markdown link in docs/, README.md and BENCHMARKS.md points at a file that exists;
- ``git grep`` finds none of the patterns of references to files outside the repository.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EQUATIONS = ROOT / "docs" / "equations.md"

#: A reference in the map: a path with an extension, then one or more ``::``-separated names.
REF = re.compile(r"`([\w./-]+\.(?:rs|py))::([\w:]+)`")
#: Patterns of references to documents that are not in the repository. The pieces are joined at
#: run time so that this file does not match its own patterns.
FORBIDDEN = [
    "SPEC" + " §",
    "SPEC" + r"\.md",
    "CANOPEN" + r"\.md",
    "DISTURBANCES" + r"\.md",
    r"\.\./" + "shared",
]


def _table_rows() -> list[tuple[str, list[tuple[str, str]]]]:
    """(paper column, [(file, item path)]) per table row of docs/equations.md."""
    rows = []
    for line in EQUATIONS.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|") or line.startswith("|---") or line.startswith("| paper"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        refs = [(m.group(1), m.group(2)) for m in REF.finditer(line)]
        rows.append((cells[0], refs))
    return rows


def _defines(text: str, name: str) -> bool:
    kw = r"(?:fn|struct|enum|const|static|trait|type|mod|def|class)"
    return re.search(rf"\b{kw}\s+{re.escape(name)}\b", text) is not None


def test_equation_map_has_rows_with_code_and_tests() -> None:
    rows = _table_rows()
    assert len(rows) >= 30, f"docs/equations.md: only {len(rows)} table rows found"
    for paper, refs in rows:
        assert len(refs) >= 2, f"docs/equations.md row {paper!r}: needs a code and a test reference"


def test_equation_map_references_exist() -> None:
    missing = []
    for paper, refs in _table_rows():
        for file, item in refs:
            path = ROOT / file
            if not path.is_file():
                missing.append(f"{paper}: {file} does not exist")
                continue
            text = path.read_text(encoding="utf-8")
            parts = item.split("::")
            if not _defines(text, parts[-1]):
                missing.append(f"{paper}: {file} defines no {parts[-1]!r}")
            # `Type::method`: the type must be in that file too (its definition or an impl).
            for owner in parts[:-1]:
                if re.search(rf"\b{re.escape(owner)}\b", text) is None:
                    missing.append(f"{paper}: {file} does not mention {owner!r}")
    assert not missing, "docs/equations.md is out of date:\n" + "\n".join(missing)


def test_relative_links_in_the_docs_resolve() -> None:
    pages = [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md", ROOT / "BENCHMARKS.md"]
    broken = []
    for page in pages:
        for m in re.finditer(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            target = m.group(1)
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_no_references_to_files_outside_the_repository() -> None:
    if shutil.which("git") is None:
        pytest.skip("git not installed")
    inside = subprocess.run(
        ["git", "rev-parse", "--is-inside-work-tree"], cwd=ROOT, capture_output=True, text=True
    )
    if inside.returncode != 0 or inside.stdout.strip() != "true":
        pytest.skip("not in a git checkout")
    res = subprocess.run(
        ["git", "grep", "-nE", "|".join(FORBIDDEN)], cwd=ROOT, capture_output=True, text=True
    )
    # git grep: 0 = found, 1 = nothing found, anything else = an error.
    assert res.returncode in (0, 1), res.stderr
    assert res.returncode == 1, (
        "references to documents outside the repository (write it into docs/ instead):\n"
        + res.stdout
    )
