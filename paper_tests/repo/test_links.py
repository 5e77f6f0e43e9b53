"""Every relative link of README, REPORT, CHANGELOG and docs/ resolves: the file exists, and a
``#anchor`` names one of its headings (GitHub's slugs), so no link goes stale when sections move.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from shipcolav import paths

REPO = paths.REPO_ROOT
PAGES = sorted([REPO / "README.md", REPO / "REPORT.md", REPO / "CHANGELOG.md",
                *(REPO / "docs").rglob("*.md")])
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
"""A Markdown link's target; images too (``![alt](target)``)."""


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but hyphens and underscores dropped,
    spaces to hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a Markdown page's headings (a repeated heading gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    found = set()
    in_code = False
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("#"):
            continue
        base = slug(line.lstrip("#"))
        n = seen.get(base, 0)
        seen[base] = n + 1
        found.add(base if n == 0 else f"{base}-{n}")
    return found


def _targets(page: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]  # not http:, mailto:


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for target in _targets(page):
        path, _, anchor = target.partition("#")
        file = page if not path else (page.parent / path)
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            broken.append(f"{target}: no heading with that anchor")
    assert not broken, f"{page.relative_to(REPO)}: " + "; ".join(broken)


def test_the_slug_is_github_s() -> None:
    assert slug(" The machines") == "the-machines"
    assert slug("Which check your CPU gets") == "which-check-your-cpu-gets"
    assert slug("`verify --lines`: by distribution (2)") == "verify---lines-by-distribution-2"


NAMED_TESTS = re.compile(r"\b((?:paper_tests/)?(?:[a-z_]+/)*(test_\w+\.py))((?:::\w+)?)")
"""A test file named in a text (``paper_tests/sim/test_env.py``, ``sim/test_env.py``, a bare file
name), with the test after ``::`` where one is named."""

NAMING_TEXTS = ("README.md", "REPORT.md", "docs", "src", "replication", "benchmarks", "run_all.sh",
                ".ci/run", "paper_tests")
"""Where a reader finds a test named (CHANGELOG is history: it names files as they were)."""

SELF_CHECKED = ("paper_tests/repo/test_mutants.py",)
"""Files that check the tests they name themselves (the mutants' names wrap across lines)."""


def test_every_test_file_a_text_names_exists() -> None:
    """A path under paper_tests/ must be that file; a bare file name must be some file of
    paper_tests/ (a path below paper_tests/ may leave ``paper_tests/`` out); a ``::test`` after
    either must be defined in it. Moving or merging a test
    file cannot leave a doc, a docstring or a script naming the old place."""
    files = {p.name: p for p in (REPO / "paper_tests").rglob("test_*.py")}
    stale = []
    for entry in NAMING_TEXTS:
        top = REPO / entry
        for path in [top] if top.is_file() else sorted(top.rglob("*")):
            if (path.suffix not in (".md", ".py", ".sh", "") or not path.is_file()
                    or path.relative_to(REPO).as_posix() in SELF_CHECKED):
                continue
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                for named, name, test in NAMED_TESTS.findall(line):
                    target = (REPO / named if named.startswith("paper_tests/") else
                              REPO / "paper_tests" / named if "/" in named else files.get(name))
                    where = f"{path.relative_to(REPO)}:{number}: {named}{test}"
                    if target is None or not target.is_file():
                        stale.append(where)
                    elif test and f"def {test[2:]}(" not in target.read_text(encoding="utf-8"):
                        stale.append(where)
    assert not stale, "test files or tests named that do not exist:\n" + "\n".join(stale)


NAMED_PAGES = re.compile(r"(?<![\w./])(docs/[\w/-]+\.md)")
"""A page of docs/ named by its path in a text (``docs/guide/using.md``)."""


def test_every_doc_page_a_text_names_exists() -> None:
    """A page named by its path in the docs, a docstring, a message or a script exists, so moving a
    page between docs/guide/ and docs/record/ cannot leave a text naming its old place."""
    stale = []
    for entry in NAMING_TEXTS:
        top = REPO / entry
        for path in [top] if top.is_file() else sorted(top.rglob("*")):
            if path.suffix not in (".md", ".py", ".sh", "") or not path.is_file():
                continue
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                stale += [f"{path.relative_to(REPO)}:{number}: {page}"
                          for page in NAMED_PAGES.findall(line) if not (REPO / page).is_file()]
    assert not stale, "doc pages named that do not exist:\n" + "\n".join(stale)
