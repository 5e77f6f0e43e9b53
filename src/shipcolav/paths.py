"""Every path the package reads or writes, in one place.

The repository root is found from this file's location (``src/shipcolav/paths.py`` -> two levels
up from the package); set ``SHIPCOLAV_ROOT`` to point the package at another checkout or results
folder, for example when it is installed non-editable.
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
DATA: Path = REPO_ROOT / "data"
FIGURES: Path = REPO_ROOT / "figures"
RUNS: Path = DATA / "runs"
BASE_CHECKPOINT: Path = DATA / "base" / "model.pt"
CLAIMS: Path = DATA / "claims.csv"
REPORT: Path = REPO_ROOT / "REPORT.md"


def profile_data(profile: str) -> Path:
    """Results root of a grid profile: data/ for the paper profile, data/{profile} otherwise, so
    a quick or smoke run never mixes with the paper's results."""
    return DATA if profile == "paper" else DATA / profile
