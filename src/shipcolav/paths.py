"""Every path the package reads or writes, in one place.

The repository root is found from this file's location (``src/shipcolav/paths.py`` -> two levels
up from the package); set ``SHIPCOLAV_ROOT`` to point the package at another checkout, for
example when it is installed non-editable.

``SHIPCOLAV_DATA`` and ``SHIPCOLAV_FIGURES`` point the figure scripts and the claims report at
another results root and figure folder: ``run_all.sh --profile quick`` sets them to
``data/quick`` and ``figures/quick`` so that a quick run never overwrites the paper's results.
The base network every transfer starts from stays the committed ``data/base/model.pt``.
"""

from __future__ import annotations

import os
from pathlib import Path


def _repo_root() -> Path:
    override = os.environ.get("SHIPCOLAV_ROOT")
    if override:
        return Path(override).expanduser().resolve()
    return Path(__file__).resolve().parents[2]


REPO_ROOT: Path = _repo_root()
PAPER_DATA: Path = REPO_ROOT / "data"
DATA: Path = Path(os.environ.get("SHIPCOLAV_DATA") or PAPER_DATA).expanduser().resolve()
FIGURES: Path = Path(
    os.environ.get("SHIPCOLAV_FIGURES") or REPO_ROOT / "figures"
).expanduser().resolve()
RUNS: Path = DATA / "runs"
BASE_CHECKPOINT: Path = PAPER_DATA / "base" / "model.pt"
CLAIMS: Path = DATA / "claims.csv"
REPORT: Path = REPO_ROOT / "REPORT.md" if DATA == PAPER_DATA.resolve() else DATA / "REPORT.md"


def report_page(name: str, report: Path | None = None) -> Path:
    """The appendix page ``name`` of ``report`` (default ``REPORT``): REPORT.md's detail sections
    are pages in ``docs/report/`` beside it, each written by the script that owns it."""
    return (REPORT if report is None else report).parent / "docs" / "report" / f"{name}.md"


def profile_data(profile: str) -> Path:
    """Results root of a grid profile: data/ for the paper profile, data/{profile} otherwise, so
    a quick or smoke run never mixes with the paper's results."""
    return PAPER_DATA if profile == "paper" else PAPER_DATA / profile


READINGS: Path = PAPER_DATA / "readings"


def reading_data(reading: str, profile: str = "paper") -> Path:
    """Results root of a reading's grid: data/readings/{reading} for the paper profile,
    data/readings/{reading}/{profile} otherwise."""
    root = READINGS / reading
    return root if profile == "paper" else root / profile
