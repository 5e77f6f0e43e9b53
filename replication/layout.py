"""docs/guide/layout.md's map of the package, generated from the code: every subpackage in the
layers' order (``shipcolav.SUBPACKAGES``, lowest first) with its docstring's first paragraph and
what it may import, then each of its modules with the first paragraph of its docstring. Needs no
results.

Rewrites the block between ``MARKERS`` in docs/guide/layout.md; ``paper_tests/repo/test_layout.py``
checks that the block is what this script writes.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

from shipcolav import SUBPACKAGES, paths
from shipcolav.report import sections

PACKAGE = paths.REPO_ROOT / "src" / "shipcolav"
LAYOUT = paths.REPO_ROOT / "docs" / "guide" / "layout.md"
MARKERS = ("<!-- modules: begin (written by replication/layout.py) -->", "<!-- modules: end -->")
TOP = ("__init__", "__main__", "cli", "paths", "architecture", "options")
"""The modules that stay at the package's top."""


def docstring(path: Path) -> str:
    return ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""


def first_paragraph(text: str) -> str:
    return " ".join(text.split("\n\n")[0].split()).replace("|", "/")


def may_import(subpackage: str) -> tuple[str, ...]:
    """The subpackages that ``subpackage``'s docstring says it may import (besides itself)."""
    text = docstring(PACKAGE / subpackage / "__init__.py")
    found = re.search(r"May import:(.*?)(?:\n\n|$)", text, flags=re.S)
    if found is None:
        raise ValueError(f"shipcolav.{subpackage}'s docstring has no 'May import:' paragraph")
    named = re.findall(r"``(\w+)/``", found.group(1))
    return tuple(n for n in named if n != subpackage)


def section() -> str:
    rows = ["| layer | module | what it is |", "|---|---|---|"]
    for sub in SUBPACKAGES:
        below = ", ".join(f"`{n}`" for n in may_import(sub)) or "nothing outside it"
        what = first_paragraph(docstring(PACKAGE / sub / "__init__.py"))
        rows.append(f"| **`{sub}/`** | | {what} May import: {below}. |")
        for module in sorted((PACKAGE / sub).glob("*.py")):
            if module.stem != "__init__":
                what = first_paragraph(docstring(module))
                rows.append(f"| `{sub}/` | `{module.stem}` | {what} |")
    for name in TOP:
        rows.append(f"| top | `{name}` | {first_paragraph(docstring(PACKAGE / f'{name}.py'))} |")
    return "\n".join(rows)


def main() -> None:
    sections.update_section(LAYOUT, section(), MARKERS)
    print(f"layout: wrote the module map of {LAYOUT.relative_to(paths.REPO_ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
