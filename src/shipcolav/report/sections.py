"""Generated sections of the repository's documents: a block between two marker lines of
REPORT.md, its appendices (docs/report/), README.md or docs/, rewritten atomically by the script
that owns it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from shipcolav import paths
from shipcolav.runs import atomic

LINK = re.compile(r"(\]\()([^)\s#]+)")
"""A Markdown link's target up to its anchor; images too."""


def relink(section: str, links_from: Path, page: Path) -> str:
    """``section``'s relative links, written relative to the folder ``links_from``, rewritten
    relative to ``page``'s folder (a section moved from REPORT.md into an appendix keeps every
    link working); absolute ones (``http:``, ``mailto:``) and bare anchors are kept."""
    def fix(match: re.Match[str]) -> str:
        target = match.group(2)
        if re.match(r"[a-z]+:", target):
            return match.group(0)
        moved = os.path.relpath(links_from / target, page.parent)
        return match.group(1) + Path(moved).as_posix()

    return LINK.sub(fix, section)


def update_section(path: Path, section: str, markers: tuple[str, str],
                   links_from: Path | None = None, title: str = "Report") -> None:
    """Put ``section`` between ``markers`` (begin, end) in ``path``, or append it when they are
    absent, atomically: how every generated section of REPORT.md, its appendices, README.md and
    docs/ is written (``replication/claims.py``, ``similarity.py``, ``summary.py``).

    Args:
        links_from: the folder ``section``'s relative links are written from (the repository
            root for the sections that were REPORT.md's), rewritten for ``path`` (``relink``);
            None keeps them as they are.
        title: the heading of a page that does not exist yet.
    """
    if links_from is not None:
        section = relink(section, links_from, path)
    begin, end = markers
    block = f"{begin}\n{section}\n{end}"
    text = path.read_text(encoding="utf-8") if path.exists() else f"# {title}\n"
    if begin in text and end in text:
        before, rest = text.split(begin, 1)
        after = rest.split(end, 1)[1]
        text = before + block + after
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic.atomic_write_text(path, text)


APPENDICES: dict[str, tuple[str, str]] = {
    "claims_v1": ("Claims, version 1: the findings of §5 checked against the stored runs",
                  "replication/claims.py"),
    "claims_v2_checks": ("Claims, version 2: every check", "replication/claims.py"),
    "robustness": ("Robustness: which verdicts survive the paper's unknowns",
                   "replication/claims.py"),
    "power": ("Power: the seeds that would settle the open claims", "replication/power.py"),
    "sensitivity": ("Statistic sensitivity: AUC or the last 20 %", "replication/power.py"),
    "similarity_pairs": ("Similarity of the four cases to the base case",
                         "replication/similarity.py"),
    "rliable": ("Summary statistics of the field (rliable)", "replication/summary.py"),
    "template": ("Template: the settled phase", "replication/template_settled.py"),
    "imazu_study": ("The Imazu similarity study, in full", "replication/imazu_study.py"),
}
"""REPORT.md's appendices (``paths.report_page(name)``): each page's title and the script that
writes it, in the order REPORT.md lists them."""


def block(path: Path, markers: tuple[str, str]) -> str:
    """The text between ``markers`` in ``path``, without the newlines at its two ends.

    Raises:
        ValueError: ``path`` lacks the markers (naming both).
    """
    text = path.read_text(encoding="utf-8")
    begin, end = markers
    if begin not in text or end not in text:
        raise ValueError(f"{path} has no section between {begin} and {end}")
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def on_page(name: str, section: str, report: Path | None = None) -> str:
    """``section`` as ``update_page`` writes it on page ``name`` of ``report``: its links made
    relative to the page (what a test compares the stored page with)."""
    report = paths.REPORT if report is None else report
    return relink(section, report.parent, paths.report_page(name, report))


def update_page(name: str, section: str, markers: tuple[str, str],
                report: Path | None = None) -> Path:
    """Put ``section`` (written with links from REPORT.md's folder, as REPORT.md's sections
    were) between ``markers`` on appendix page ``name`` (``APPENDICES``) of ``report`` (default
    ``paths.REPORT``), made with its title and a line back to the report when it does not exist
    yet; returns the page's path."""
    report = paths.REPORT if report is None else report
    page = paths.report_page(name, report)
    if not page.exists():
        title, script = APPENDICES[name]
        page.parent.mkdir(parents=True, exist_ok=True)
        back = os.path.relpath(report, page.parent)
        atomic.atomic_write_text(page, f"# {title}\n\nAn appendix of [REPORT.md]({back}), "
                                       f"written by `{script}` from the stored data.\n")
    update_section(page, section, markers, links_from=report.parent)
    return page
