"""The Imazu study's CPU check (docs/record/imazu_study_cpu.md): what a second CPU changes in a
situation.

The study's runs were made on two CPUs, whose bf16 kernels sum and round differently; the check
retrains the 30 runs of ``CASE`` (the six lines, seeds 1-5, the registered configurations) on the
second CPU into ``data/imazu/cpu_check/`` (runs and ``similarity.json``) and compares them run by
run with the study's: per line the AUC on each CPU and their paired difference beside the
across-seed spread, the gains, the similarity measures, and how many runs end with the same
outcome counts or the same curve. Reported beside the verdicts, not a verdict.

Reads files only (``imazu_similarity``'s loaders), numpy and scipy, so figure scripts may use it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav.analysis import imazu_similarity as imazu
from shipcolav.analysis import load, study_statistics
from shipcolav.analysis.estimates import Estimate
from shipcolav.runs import results

CASE = "imazu-01"
"""Registered: the situation retrained on the second CPU (the study's first)."""
ROOT = imazu.ROOT / "cpu_check"

Line = tuple[str, str]


@dataclass(frozen=True)
class LineCheck:
    """One line of ``CASE`` on both CPUs, per seed (the grid's seeds, in order)."""

    line: Line
    study_auc: np.ndarray
    check_auc: np.ndarray
    same_outcomes: int
    """Seeds whose run ends its episodes with the same outcome counts on both CPUs."""
    same_curve: int
    """Seeds whose reward curve is identical on both CPUs."""

    @property
    def difference(self) -> Estimate:
        """Mean paired AUC difference (the check's CPU less the study's, same seed), 95 % t."""
        return Estimate.of(self.check_auc - self.study_auc)

    @property
    def seed_sd(self) -> float:
        """The across-seed standard deviation (ddof 1) of the study's AUC."""
        return float(np.std(self.study_auc, ddof=1))


@dataclass(frozen=True)
class Check:
    """``compare``'s result."""

    n_runs: int
    n_expected: int
    study_cpus: tuple[str, ...]
    check_cpus: tuple[str, ...]
    lines: tuple[LineCheck, ...]
    """Every line complete in both (the baseline first); empty until the check is complete."""
    similarity: Mapping[str, Mapping[Line, tuple[float, float]]]
    """Measure -> transfer line -> (the study's, the check's) similarity; empty until both
    are measured."""

    @property
    def complete(self) -> bool:
        return self.n_runs == self.n_expected and len(self.lines) == len(imazu.LINES)

    def gains(self) -> dict[Line, tuple[float, float]]:
        """Transfer line -> (the study's, the check's) gain: its mean AUC less the baseline's."""
        by = {c.line: c for c in self.lines}
        base = by[imazu.BASELINE]
        return {line: (float(c.study_auc.mean() - base.study_auc.mean()),
                       float(c.check_auc.mean() - base.check_auc.mean()))
                for line, c in by.items() if line != imazu.BASELINE}


def first_cpu(a: imazu.Analysis) -> str | None:
    """The CPU that made the first situation's runs (``Analysis.cpus``, in situation order)."""
    return next(iter(a.cpus.values()), (None,))[0]


def several_cpus(a: imazu.Analysis) -> bool:
    """Whether some situation's runs were made on another CPU than ``first_cpu``."""
    return bool(set(a.cpus.values()) - {(first_cpu(a),)})


def one_cpu_sensitivity(a: imazu.Analysis) -> Any:
    """Registered (docs/record/imazu_study_cpu.md), no verdict: (a) and (b) by the registered
    bootstrap on the situations made on ``first_cpu`` alone (``cases_bootstrap.Result``); None on
    one CPU."""
    from shipcolav.analysis import cases_bootstrap

    if not several_cpus(a):
        return None
    alone = [s for s in a.situations if a.cpus.get(s.case) == (first_cpu(a),)]
    return cases_bootstrap.run(alone, a.primary.reps, a.primary.seed)


def _by_seed(runs: tuple[results.Run, ...]) -> dict[int, results.Run]:
    return {int(run.config["seed"]): run for run in runs}


def _similarities(study_root: Path, check_root: Path, study: load.Study, check: load.Study
                  ) -> dict[str, dict[Line, tuple[float, float]]]:
    pair = []
    for root, loaded in ((study_root, study), (check_root, check)):
        path = root / imazu.MEASURES_FILE
        measured = imazu.read_situations(path) if path.exists() else {}
        found = [s for s in imazu.situations(measured, loaded) if s.case == CASE]
        if not found:
            return {}
        pair.append(found[0])
    every = np.arange(len(study.grid.seeds))
    return {m: {line: (pair[0].similarity(m, line, every), pair[1].similarity(m, line, every))
                for line in imazu.TRANSFER_LINES} for m in imazu.MEASURES}


def compare(study_root: str | os.PathLike = imazu.ROOT, check_root: str | os.PathLike = ROOT,
            base_config: str | os.PathLike = imazu.BASE_CONFIG, grid: load.Grid = imazu.GRID
            ) -> Check | None:
    """``CASE`` in the study under ``study_root`` against its retraining under ``check_root``;
    None where the check has no run.

    Raises:
        load.StudyDataError: a foreign or inconsistent run in either.
        MeasuresError: a ``similarity.json`` that is there but unreadable.
    """
    study_root, check_root = Path(study_root), Path(check_root)

    def situation(root: Path) -> load.Study:  # CASE alone, as imazu.load_runs loads each
        return load.load_study(root, cases=(CASE,), configurations=imazu.LINES, grid=grid,
                               partial=True, base_config_path=base_config)

    check = situation(check_root)
    if check.n_runs == 0:
        return None
    study = situation(study_root)
    n_runs = check.n_runs
    lines, seeds = [], grid.seeds
    if check.complete and study.complete:
        for line in imazu.LINES:
            mine, theirs = _by_seed(study.runs[(CASE, *line)]), _by_seed(check.runs[(CASE, *line)])
            lines.append(LineCheck(
                line, study_statistics.auc(study.rewards(CASE, *line)),
                study_statistics.auc(check.rewards(CASE, *line)),
                same_outcomes=sum(mine[s].result["outcomes"] == theirs[s].result["outcomes"]
                                  for s in seeds),
                same_curve=sum(all(np.array_equal(mine[s].curve[k], theirs[s].curve[k])
                                   for k in mine[s].curve) for s in seeds)))
    sims = _similarities(study_root, check_root, study, check) if lines else {}
    return Check(n_runs, len(imazu.LINES) * len(grid.seeds), study.cpus().get(CASE, ()),
                 check.cpus().get(CASE, ()), tuple(lines), sims)

