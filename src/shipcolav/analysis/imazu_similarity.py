"""The similarity study over Imazu's 22 situations (docs/record/imazu_study.md): one instance of the
study over a case set (``shipcolav.analysis.cases_similarity``), its design and its stored root
bound.

``DESIGN``: Imazu's 22 situations in order, seeds 1-5 of 400 episodes, checked against the
``bf16`` reading's base network; its runs and measures are under ``ROOT`` (``data/imazu/``). The
functions below are ``cases_similarity``'s with that design and root as their defaults; the
task descriptors come from data/imazu.json (``read_descriptors``), as committed before the
registration. Numpy only, so figure scripts may use it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from shipcolav import paths
from shipcolav.analysis import cases_similarity, load
from shipcolav.analysis.cases_bootstrap import (  # noqa: F401  (the Imazu study's names)
    BASELINE,
    DEEP,
    LINES,
    MEASURES,
    PRIMARY,
    SHALLOW,
    TRANSFER_LINES,
)
from shipcolav.analysis.cases_similarity import (  # noqa: F401
    MEASURES_FILE,
    PROBE_SIZE,
    UNDEFINED_BELOW,
    Analysis,
    Descriptors,
    PaperPoint,
    Situation,
    SituationMeasures,
    descriptor_gains,
    missing_runs,
    paper_points,
)
from shipcolav.runs import results
from shipcolav.sim import imazu

SITUATIONS: tuple[str, ...] = tuple(imazu.CASES)
SEEDS: tuple[int, ...] = (1, 2, 3, 4, 5)
EPISODES = 400
N_RUNS = len(SITUATIONS) * len(LINES) * len(SEEDS)
"""660: 22 situations x 6 lines x 5 seeds."""

ROOT = paths.PAPER_DATA / "imazu"
BASE_CONFIG = paths.PAPER_DATA / "readings" / "bf16" / "base" / results.CONFIG_FILE
DESCRIPTORS = paths.PAPER_DATA / "imazu.json"
GRID = load.Grid("imazu (docs/record/imazu_study.md)", SEEDS, EPISODES,
                 "docs/record/imazu_study.md")


def design(base_config: str | os.PathLike = BASE_CONFIG, grid: load.Grid = GRID
           ) -> cases_similarity.Design:
    """The Imazu study's design (``grid``: a test's smaller one)."""
    return cases_similarity.Design(SITUATIONS, grid, Path(base_config))


DESIGN = design()


def read_descriptors(path: str | os.PathLike = DESCRIPTORS) -> dict[str, Descriptors]:
    """Situation -> its descriptors, from data/imazu.json (``replication/imazu.py``)."""
    return {row["case"]: Descriptors.of_row(row)
            for row in json.loads(Path(path).read_text(encoding="utf-8"))}


def read_situations(path: str | os.PathLike = ROOT / MEASURES_FILE
                    ) -> dict[str, SituationMeasures]:
    """``cases_similarity.read_situations`` over Imazu's situations."""
    return cases_similarity.read_situations(path, SITUATIONS)


def load_runs(root: str | os.PathLike = ROOT, base_config: str | os.PathLike = BASE_CONFIG,
              grid: load.Grid = GRID) -> load.Study:
    """``cases_similarity.load_runs`` of the Imazu study under ``root``."""
    return cases_similarity.load_runs(root, design(base_config, grid))


def situations(measures: Mapping[str, SituationMeasures], loaded: load.Study) -> list[Situation]:
    """``cases_similarity.situations`` in Imazu's order."""
    return cases_similarity.situations(measures, loaded, SITUATIONS)


def missing_networks(measures: Mapping[str, SituationMeasures], loaded: load.Study) -> list[str]:
    """``cases_similarity.missing_networks`` over Imazu's situations."""
    return cases_similarity.missing_networks(measures, loaded, SITUATIONS)


def analyse(root: str | os.PathLike = ROOT, base_config: str | os.PathLike = BASE_CONFIG,
            reps: int | None = None, seed: int | None = None, grid: load.Grid = GRID
            ) -> Analysis:
    """``cases_similarity.analyse`` of the Imazu study under ``root`` (the registered bootstrap
    unless ``reps``/``seed``)."""
    from shipcolav.analysis import cases_bootstrap

    return cases_similarity.analyse(
        root, design(base_config, grid), cases_bootstrap.REPS if reps is None else reps,
        cases_bootstrap.SEED if seed is None else seed)
