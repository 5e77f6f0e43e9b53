"""A similarity study over a list of cases judged by the rule docs/record/imazu_study.md registers:
the measures per situation, the gains, hypotheses (a) and (b) with their verdicts, the partial
correlation beside them, the secondary measures and the sensitivity analyses.

A study is a ``Design``: its cases (by name, in order), the seeds and episodes each run has
(``load.Grid``) and the base network's config.json every transfer is checked against. The Imazu
study is one (``imazu_similarity.DESIGN``); ``python -m shipcolav study similarity`` makes one of
any case files (``shipcolav.study.similarity_study``).

Inputs, all files: the runs under ``ROOT/runs/`` (``load.load_study`` per situation, a line
lacking a seed left out whole and listed, never filled in) and the measures
``ROOT/similarity.json`` that ``shipcolav.study.cases_measures`` writes from the networks
(``read_situations``: per situation the base network's zero-shot episode, the random and scripted
returns, per baseline seed the action agreement and the linear CKA per layer, and the task
descriptors).

``analyse`` computes everything; ``shipcolav.analysis.cases_bootstrap`` holds the lines, the
statistic and its nested bootstrap (situations, then seeds). Numpy only, so figure scripts may use
it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav.analysis import cases_bootstrap, load, robustness, similarity
from shipcolav.analysis.cases_bootstrap import BASELINE, LINES, TRANSFER_LINES
from shipcolav.analysis.similarity_measures import (
    MEASURE_LAYERS,
    MeasuresError,
    normalised,
    read_measures_json,
)
from shipcolav.runs import results

UNDEFINED_BELOW = 100.0
"""Registered: where scripted - random is below 100 (a tenth of R_goal) the normalisation is
undefined, and the situation is left out of the analyses of a normalised quantity."""

PROBE_SIZE = 400
"""Registered: the distinct frames of a situation's probe set (``probing.probe_frames``)."""

MEASURES_FILE = "similarity.json"


@dataclass(frozen=True)
class Design:
    """A similarity study: its cases by name (the analysis's order), the seeds and episodes of
    its runs, and the base network's config.json its transfers are checked against."""

    cases: tuple[str, ...]
    grid: load.Grid
    base_config: Path

    @property
    def n_runs(self) -> int:
        """The runs registered: cases x lines x seeds."""
        return len(self.cases) * len(LINES) * len(self.grid.seeds)


# --- Task descriptors ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Descriptors:
    """A situation's task descriptors, from its scripted checks (``case_checks.case_row``'s row:
    data/imazu.json's for Imazu's, a generated case file's ``[generator.checks]``)."""

    ships: int
    head_on: int
    give_way: int
    stand_on: int
    overtaking: int
    breaks_rule: bool
    """No manoeuvre of ``case_checks.ESCAPES`` reaches the waypoint following the rules."""
    escape: bool
    """Some scripted manoeuvre reaches the waypoint (the sensitivity analyses' situations)."""
    unavoidable: bool | None
    """The exhaustive search: True proven unavoidable, False a sequence found, None undecided."""

    @classmethod
    def of_row(cls, row: Mapping[str, Any], ships: int | None = None) -> Descriptors:
        """From a check row; ``ships``: the number of target ships where the row has no
        ``courses`` (a generated file's checks)."""
        judged = list(row["judged"])
        return cls(ships=len(row["courses"]) if ships is None else ships,
                   head_on=judged.count("head-on"),
                   give_way=judged.count("crossing give-way"),
                   stand_on=judged.count("crossing stand-on"),
                   overtaking=judged.count("overtaking"),
                   breaks_rule=row["escape_follows_rules"] is not True,
                   escape=row["escape"] is not None, unavoidable=row["every_sequence_fails"])


# --- The measures (ROOT/similarity.json) ----------------------------------------------------


@dataclass(frozen=True)
class SituationMeasures:
    """What ``shipcolav.study.cases_measures`` stored for one situation."""

    case: str
    zero_shot_return: float
    zero_shot_outcome: str
    random_return: float
    scripted_return: float
    scripted_policy: str
    agreement: Mapping[int, float]
    """Baseline seed -> fraction of the probe frames on which its greedy action is the base
    network's."""
    cka: Mapping[str, Mapping[int, float]]
    """Layer of ``MEASURE_LAYERS`` -> baseline seed -> CKA(base network, that baseline)."""
    descriptors: Descriptors
    n_frames: int
    """Distinct probe frames (400, or fewer where the situation has no more)."""

    @property
    def normalisable(self) -> bool:
        """Whether scripted - random reaches ``UNDEFINED_BELOW``."""
        return self.scripted_return - self.random_return >= UNDEFINED_BELOW

    @property
    def zero_shot(self) -> float:
        """The normalised zero-shot return; NaN where the normalisation is undefined."""
        if not self.normalisable:
            return math.nan
        return float(normalised(self.zero_shot_return, self.random_return, self.scripted_return))

    @property
    def seeds(self) -> tuple[int, ...]:
        """The baseline seeds whose network was measured."""
        return tuple(sorted(self.agreement))


def read_situations(path: str | os.PathLike, cases: Sequence[str]
                    ) -> dict[str, SituationMeasures]:
    """Situation -> its measures, from ``similarity.json`` (a situation not yet measured is
    absent); a situation not among ``cases`` is refused.

    Raises:
        MeasuresError: the file is missing, unreadable or lacks a field (named).
    """
    path = Path(path)
    data = read_measures_json(path, "`python -m shipcolav study similarity`")
    out = {}
    try:
        for case, s in data["situations"].items():
            if case not in cases:
                raise MeasuresError(f"{path}: unknown situation {case!r}")
            baselines = {int(seed): b for seed, b in s["baselines"].items()}
            out[case] = SituationMeasures(
                case=case, zero_shot_return=float(s["zero_shot"]["return"]),
                zero_shot_outcome=str(s["zero_shot"]["outcome"]),
                random_return=float(s["random"]["mean"]),
                scripted_return=float(s["scripted"][s["scripted_best"]]["return"]),
                scripted_policy=str(s["scripted_best"]),
                agreement={seed: float(b["agreement"]) for seed, b in baselines.items()},
                cka={layer: {seed: float(b["cka"][layer]) for seed, b in baselines.items()}
                     for layer in MEASURE_LAYERS},
                descriptors=Descriptors(**s["descriptors"]),
                n_frames=int(s["probe"]["n_frames"]))
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, MeasuresError):
            raise
        raise MeasuresError(f"{path} lacks {exc} (rewrite it with `python -m shipcolav study "
                            "similarity`)") from None
    return out


# --- The runs (ROOT/runs) ----------------------------------------------------------------------


def load_runs(root: str | os.PathLike, design: Design) -> load.Study:
    """Every line of every situation of ``design`` under ``root/runs``, each situation loaded and
    checked on its own (``load.load_study``, partial: a line lacking a seed is in ``missing``,
    not in ``curves``), merged into one study. Situations differ in their runs' case
    description, so they are checked apart."""
    grid = design.grid
    curves: dict[tuple[str, str, str], np.ndarray] = {}
    runs: dict[tuple[str, str, str], tuple[results.Run, ...]] = {}
    missing: dict[tuple[str, str, str], tuple[str, ...]] = {}
    base: Mapping[str, Any] = {}
    for case in design.cases:
        one = load.load_study(root, cases=(case,), configurations=LINES, grid=grid,
                              partial=True, base_config_path=design.base_config)
        curves.update(one.curves)
        runs.update(one.runs)
        missing.update(one.missing)
        base = one.base
    return load.Study(grid, curves, runs, base, (), missing)


def missing_runs(loaded: load.Study) -> list[str]:
    """Every run of the study not (yet) finished, with why."""
    return [run for key in loaded.lines for run in loaded.missing.get(key, ())]


def missing_networks(measures: Mapping[str, SituationMeasures], loaded: load.Study,
                     cases: Sequence[str]) -> list[str]:
    """The finished baseline runs whose network is not in the measures."""
    out = []
    for case in cases:
        if (case, *BASELINE) not in loaded.curves:
            continue
        have = measures[case].seeds if case in measures else ()
        out += [f"{results.run_label(case, *BASELINE, s)} (network not measured)"
                for s in loaded.grid.seeds if s not in have]
    return out


# --- Everything -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Situation:
    """One situation as the analysis sees it: per-seed arrays over the grid's seeds (NaN: not
    measured)."""

    case: str
    measures: SituationMeasures
    base_auc: np.ndarray
    """The baseline's AUC per seed, shape ``(n_seeds,)``."""
    base_similarity: Mapping[str, np.ndarray]
    """"agreement" and each layer of ``MEASURE_LAYERS`` -> per baseline seed, ``(n_seeds,)``."""
    line_auc: Mapping[tuple[str, str], np.ndarray]
    """Each complete transfer line -> its AUC per seed, shape ``(n_seeds,)``."""

    def similarity(self, measure: str, line: tuple[str, str], pick: np.ndarray) -> float:
        """The situation's similarity for ``line`` by ``measure``, over the baseline seeds
        ``pick`` (indices into the grid's seeds; the zero-shot return does not depend on them)."""
        if measure == "zero_shot":
            return self.measures.zero_shot
        key = "agreement" if measure == "agreement" else similarity.TRANSFERRED_LAYER[line[1]]
        drawn = self.base_similarity[key][pick]
        drawn = drawn[np.isfinite(drawn)]
        return float(drawn.mean()) if drawn.size else math.nan

    def level(self, pick: np.ndarray) -> float:
        """The baseline's normalised AUC over the seeds ``pick`` (``similarity.baseline_level``);
        NaN where the normalisation is undefined."""
        m = self.measures
        if not m.normalisable:
            return math.nan
        return float(normalised(self.base_auc[pick], m.random_return, m.scripted_return).mean())


def situations(measures: Mapping[str, SituationMeasures], loaded: load.Study,
               cases: Sequence[str]) -> list[Situation]:
    """The situations with both a complete baseline and measures, in the order of ``cases``."""
    from shipcolav.analysis import study_statistics

    out = []
    for case in cases:
        if case not in measures or (case, *BASELINE) not in loaded.curves:
            continue
        m = measures[case]
        seeds = loaded.grid.seeds
        base_sim = {"agreement": np.array([m.agreement.get(s, math.nan) for s in seeds])}
        for layer in MEASURE_LAYERS:
            base_sim[layer] = np.array([m.cka[layer].get(s, math.nan) for s in seeds])
        lines = {line: study_statistics.auc(loaded.rewards(case, *line))
                 for line in TRANSFER_LINES if (case, *line) in loaded.curves}
        out.append(Situation(case, m, study_statistics.auc(loaded.rewards(case, *BASELINE)),
                             base_sim, lines))
    return out


@dataclass(frozen=True)
class Analysis:
    """``analyse``'s result."""

    n_runs: int
    n_expected: int
    """Runs registered: situations x lines x the grid's seeds (Imazu's: 660)."""
    situations: tuple[Situation, ...]
    gains: Mapping[tuple[str, str, str], robustness.Gain]
    """(case, method, level) -> the line's gain (``robustness.gains``, Welch 95 % CI)."""
    primary: cases_bootstrap.Result
    """The statistics over every situation, for each measure."""
    sensitivity: cases_bootstrap.Result
    """The same on the situations with a scripted escape (no verdict)."""
    undefined: tuple[str, ...]
    """Situations whose normalisation is undefined: left out of the normalised analyses."""
    missing: tuple[str, ...]
    """Runs not finished and networks not measured."""
    by_descriptor: Mapping[str, Mapping[tuple[str, str], float]]
    """Descriptor value ("1 ship", ..., "rule break: yes") -> line -> mean gain."""
    cpus: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Situation -> the CPUs its runs record (``load.Study.cpus``; ``imazu_cpu_check``)."""

    @property
    def complete(self) -> bool:
        """Whether every registered run finished and every baseline network was measured: the
        registered rule reads (a) and (b) over every situation, so before that their
        intervals are interim and give no verdict."""
        return self.n_runs == self.n_expected and not self.missing


def analyse(root: str | os.PathLike, design: Design, reps: int = cases_bootstrap.REPS,
            seed: int = cases_bootstrap.SEED) -> Analysis:
    """Everything docs/record/imazu_study.md registers, from the runs and measures under ``root``.

    Raises:
        load.StudyDataError: a foreign or inconsistent run.
        MeasuresError: ``similarity.json`` unreadable (or missing while any baseline finished).
    """
    loaded = load_runs(root, design)
    any_baseline = any((c, *BASELINE) in loaded.curves for c in design.cases)
    measures = (read_situations(Path(root) / MEASURES_FILE, design.cases)
                if any_baseline or (Path(root) / MEASURES_FILE).exists() else {})
    sits = situations(measures, loaded, design.cases)
    gains = {(g.case, g.method, g.level): g for g in robustness.gains(loaded)}
    escaped = [s for s in sits if s.measures.descriptors.escape]
    return Analysis(
        n_runs=loaded.n_runs, n_expected=design.n_runs,
        situations=tuple(sits), gains=gains,
        primary=cases_bootstrap.run(sits, reps, seed),
        sensitivity=cases_bootstrap.run(escaped, reps, seed),
        undefined=tuple(s.case for s in sits if not s.measures.normalisable),
        missing=tuple(missing_runs(loaded) + missing_networks(measures, loaded, design.cases)),
        by_descriptor=descriptor_gains(sits, gains), cpus=loaded.cpus())


def descriptor_gains(sits: Sequence[Situation],
                     gains: Mapping[tuple[str, str, str], robustness.Gain]
                     ) -> dict[str, dict[tuple[str, str], float]]:
    """The registered sensitivity per descriptor: per number of ships and per rule break, each
    line's mean gain over the situations that have it (NaN where none)."""
    groups: dict[str, list[str]] = {}
    for s in sits:
        d = s.measures.descriptors
        groups.setdefault(f"{d.ships} ship{'s' if d.ships > 1 else ''}", []).append(s.case)
        groups.setdefault(f"rule break: {'yes' if d.breaks_rule else 'no'}", []).append(s.case)
    out = {}
    for name in sorted(groups):
        out[name] = {}
        for line in TRANSFER_LINES:
            v = [gains[(c, *line)].estimate for c in groups[name] if (c, *line) in gains]
            out[name][line] = float(np.mean(v)) if v else math.nan
    return out


# --- The paper's four cases, points apart ---------------------------------------------------------


@dataclass(frozen=True)
class PaperPoint:
    """One of the paper's target cases for one line and measure: shown, in no statistic."""

    case: str
    line: tuple[str, str]
    measure: str
    similarity: float
    gain: float


def paper_points(m: Any, loaded: load.Study) -> list[PaperPoint]:
    """The paper's four cases as further points: their gains from ``loaded`` (the ``bf16``
    reading's runs, ``load.load_reading``), their similarity from the four-case study's measures
    ``m`` (``similarity_measures.read_measures``: the reference's base network)."""
    from shipcolav.analysis import similarity_measures as sm
    from shipcolav.sim.cases import TARGET_CASES

    gains = {(g.case, g.method, g.level): g.estimate for g in robustness.gains(loaded)}
    out = []
    for case in TARGET_CASES:
        behaviour = sm.behaviour(m, case)
        for line in TRANSFER_LINES:
            if (case, *line) not in gains:
                continue
            cka = sm.layer_cka(m, case, similarity.TRANSFERRED_LAYER[line[1]])
            values = {"cka": cka.base.value, "zero_shot": behaviour.zero_shot_normalised,
                      "agreement": behaviour.agreement_base.value}
            out += [PaperPoint(case, line, k, float(v), gains[(case, *line)])
                    for k, v in values.items()]
    return out
