"""The findings of §5 as measured comparisons over the stored runs, and their verdicts.

Each ``Claim`` quotes the sentence of §5 it tests, names the paper section, and holds one or more
``Check``s: a relation (``shipcolav.study.verdict``'s table) between per-seed statistics of
configurations. A claim's verdict combines its checks (``study.combine``): reproduced if every check
is, not reproduced if any check is, else inconclusive. ``CLAIMS`` is the whole list; ``evaluate``
computes every verdict from a loaded ``study.Study``; ``rows`` and ``markdown`` give the table
that ``replication/claims.py`` writes to data/claims.csv and REPORT.md.

**Pending** (a partial grid, ``study.load_study(..., partial=True)``): a check that reads a line
the grid has not finished (``Study.missing``) is not measured at all, never over the seeds that
happen to exist: its verdict is "pending" (runs not yet in data/: the grid has not finished) and
its measurement says how many of the runs it needs are in data/. A claim with any pending check
is pending, whatever its other checks say (``study.combine``); the other checks keep their
measured verdicts, for the reader. A claim whose lines are all complete gets its real verdict.

How sentences became tests (our reading, fixed before any transfer run existed):

- Which statistic: the area under the curve (``auc``, mean reward over all episodes) for
  statements about a whole training line ("converges faster", "training efficiency", "works
  better", "performs best", "the reward decreases"); ``final_mean`` (last 20 % of episodes) where
  the text points at the end of training ("finally", "eventually", "the accumulated reward");
  ``initial_mean`` (first 20 %) for "at the beginning"; ``final_std`` for "a large continuous
  variation".
- "A beats B for all levels" is one test per level, all of which must hold. "Best" / "worst"
  means above / below every other line named. Trends over levels ("higher layer-level transfer
  converges faster", "the reward decreases as the number of transferred convolutions
  increases") are Spearman correlations between level order and the per-seed statistic.
- "Similar", "equivalent" is equivalence within ``study.EQUIVALENCE_MARGIN``; "does not work
  better" is non-superiority (``not_greater``) within the same margin.
- Comparisons across cases use each line's gain over its own case's baseline (rewards of
  different cases differ in scale: another number of decisions, another target ship).

Findings not turned into tests: the paper's explanations ("It infers that the dynamic features
cannot be re-learned", "It may indicate the third layer processes rule-related features"); the
look of Fig. 4's paths ("base case and case 2 look very similar, while case 1 looks different",
see replication/fig4.py); and §5.1's "the feature extraction method leads to very different
results" and §5.2's "an obvious difference" between cases 3 and 4, which state no direction --
their specific differences are the claims of §5.1.2, §5.2.1 and §5.2.2. A sentence read two
ways (5.2.2-a) says so in its ``reading``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shipcolav import study
from shipcolav.study import (
    DIFFERENCE_RELATIONS,
    FEATURE_EXTRACTION_LEVELS,
    FINETUNE_LEVELS,
    RELATION_SYMBOLS,
    STATISTICS,
    TREND_RELATIONS,
    Contrast,
    Trend,
)

SECTIONS = ("5.1", "5.1.1", "5.1.2", "5.2", "5.2.1", "5.2.2")
FT, FE, BL = "finetune", "feature_extraction", "baseline"


@dataclass(frozen=True)
class Line:
    """One configuration of one target case: a line of Figs. 7-8."""

    case: str
    method: str
    level: str

    @property
    def label(self) -> str:
        return f"{study.label(self.method, self.level)} ({case_label(self.case)})"


Term = tuple[tuple[float, Line], ...]
"""A weighted sum of lines' mean statistics: one line, or a gain over the baseline."""


def case_label(case: str) -> str:
    """ "case1" -> "case 1"."""
    return case.replace("case", "case ") if case.startswith("case") else case


def term_label(term: Term) -> str:
    """Readable name of a term: a line, or "case k: A − B"."""
    if len(term) == 1 and term[0][0] == 1.0:
        return term[0][1].label
    if (len(term) == 2 and term[0][0] == 1.0 and term[1][0] == -1.0
            and term[0][1].case == term[1][1].case):
        a, b = term[0][1], term[1][1]
        return (f"{case_label(a.case)}: {study.label(a.method, a.level)} − "
                f"{study.label(b.method, b.level)}")
    return " ".join(f"{w:+g}·{line.label}" for w, line in term)


@dataclass(frozen=True)
class Check:
    """``terms[0] relation terms[1]`` for a difference relation; for a trend, ``terms`` are the
    levels in increasing order (one line each) and ``relation`` says how the statistic goes."""

    statistic: str
    relation: str
    terms: tuple[Term, ...]

    def __post_init__(self) -> None:
        if self.statistic not in STATISTICS:
            raise ValueError(f"unknown statistic {self.statistic!r}")
        if self.relation in DIFFERENCE_RELATIONS:
            if len(self.terms) != 2:
                raise ValueError("a difference relation compares two terms")
        elif self.relation in TREND_RELATIONS:
            if len(self.terms) < 3 or any(len(t) != 1 for t in self.terms):
                raise ValueError("a trend needs at least three single lines")
        else:
            raise ValueError(f"unknown relation {self.relation!r}")

    @property
    def lines(self) -> list[Line]:
        return [line for term in self.terms for _, line in term]

    @property
    def description(self) -> str:
        if self.relation in TREND_RELATIONS:
            first = self.terms[0][0][1]
            levels = ", ".join(study.LEVEL_LABELS[t[0][1].level] for t in self.terms)
            return (f"{study.METHOD_LABELS[first.method]} ({case_label(first.case)}) "
                    f"{self.relation} over {levels}")
        a, b = (term_label(t) for t in self.terms)
        return f"{a} {RELATION_SYMBOLS[self.relation]} {b}"


@dataclass(frozen=True)
class Claim:
    """One finding of §5: its id, section, the sentence tested, how it was read, its tests."""

    id: str
    section: str
    sentence: str
    checks: tuple[Check, ...]
    reading: str = ""
    contradicts: tuple[str, ...] = ()
    """Claims (ids) the paper states that cannot hold together with this one (version 2)."""
    overlaps: tuple[str, ...] = ()
    """Claims (ids) that test the same comparisons, or a part of them (version 2): they are not
    independent results."""

    @property
    def statistics(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.statistic for t in self.checks))


# --- Building blocks ------------------------------------------------------------------------------


def line(case: str, method: str, level: str) -> Term:
    return ((1.0, Line(case, method, level)),)


def gain(case: str, method: str, level: str) -> Term:
    """A line's gain over its own case's baseline."""
    return ((1.0, Line(case, method, level)), (-1.0, Line(case, BL, "0")))


def diff(statistic: str, a: Term, relation: str, b: Term) -> Check:
    return Check(statistic, relation, (a, b))


def each(statistic: str, case: str, method: str, levels: Sequence[str], relation: str,
         b: Term) -> tuple[Check, ...]:
    """``method level relation b`` for every level."""
    return tuple(diff(statistic, line(case, method, lv), relation, b) for lv in levels)


def against(statistic: str, a: Term, relation: str, case: str, method: str,
            levels: Sequence[str]) -> tuple[Check, ...]:
    """``a relation method level`` for every level."""
    return tuple(diff(statistic, a, relation, line(case, method, lv)) for lv in levels)


def levels_trend(statistic: str, case: str, method: str, levels: Sequence[str],
                 relation: str) -> Check:
    return Check(statistic, relation, tuple(line(case, method, lv) for lv in levels))


def _per_case(cases: Sequence[str], make) -> list[Claim]:
    return [make(case) for case in cases]


BASE = ("baseline", "0")
CONV = ("1", "2", "3", "4")


def _claims() -> list[Claim]:
    claims: list[Claim] = []
    add = claims.append

    # §5.1 ----------------------------------------------------------------------------------------
    add(Claim(
        "5.1-a", "5.1",
        "The training results of the finetuning method for two target cases, case 1 and case 2, "
        "are very similar.",
        tuple(diff("auc", gain("case1", FT, lv), "equivalent", gain("case2", FT, lv))
              for lv in FINETUNE_LEVELS),
        "each finetuning level's gain over its case's baseline is the same in cases 1 and 2",
    ))

    # §5.1.1 Finetuning, cases 1 and 2 ------------------------------------------------------------
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-a.{case}", "5.1.1",
            "The finetuning method enhances the training efficiency compared to the baseline.",
            each("auc", case, FT, FINETUNE_LEVELS, "greater", line(case, *BASE)),
            f"{case_label(case)}: every finetuning level above the baseline",
        ))
    for case, levels in (("case1", CONV), ("case2", FINETUNE_LEVELS)):
        add(Claim(
            f"5.1.1-b.{case}", "5.1.1",
            "Higher layer-level transfer converges faster than lower layer-level transfer, "
            "except for a slight performance drop for whole network transfer in case 1.",
            (levels_trend("auc", case, FT, levels, "increasing"),),
            f"{case_label(case)}: AUC rises with the level"
            + (" (4 conv + 2 fc excepted, as the sentence says)" if case == "case1" else ""),
        ))
    add(Claim(
        "5.1.1-c", "5.1.1",
        "... except for a slight performance drop for whole network transfer in case 1.",
        (diff("auc", line("case1", FT, "4+2fc"), "less", line("case1", FT, "4")),),
        "case 1: the whole network below the 4 conv transfer it extends",
    ))
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-d.{case}", "5.1.1",
            "The three convolution layers extract more features shared by the base case and the "
            "target cases than the one and two convolution layers, leading to the fastest "
            "convergence.",
            against("auc", line(case, FT, "3"), "greater", case, FT, ("1", "2", "4", "4+2fc")),
            f"{case_label(case)}: finetuning 3 conv above every other finetuning level",
        ))
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-e.{case}", "5.1.1",
            "Four convolution layers' transfer works not as well as three convolution layers' "
            "transfer due to some base case-specific features.",
            (diff("auc", line(case, FT, "4"), "less", line(case, FT, "3")),),
            f"{case_label(case)}",
        ))
    add(Claim(
        "5.1.1-f", "5.1.1",
        "The whole network transfer, including the fully connected layers (related to "
        "decision-making), leads to lower reward and slower convergence in case 1 than in case 2.",
        (diff("final_mean", gain("case1", FT, "4+2fc"), "less", gain("case2", FT, "4+2fc")),
         diff("auc", gain("case1", FT, "4+2fc"), "less", gain("case2", FT, "4+2fc"))),
        "gain of 4 conv + 2 fc over the baseline smaller in case 1 than in case 2, at the end "
        "(lower reward) and over training (slower convergence)",
    ))

    # §5.1.2 Feature extraction, cases 1 and 2 ---------------------------------------------------
    add(Claim(
        "5.1.2-a", "5.1.2",
        "In case 2, all convolution layer-level transfer works better than the baseline.",
        each("auc", "case2", FE, FEATURE_EXTRACTION_LEVELS, "greater", line("case2", *BASE)),
    ))
    add(Claim(
        "5.1.2-b", "5.1.2",
        "For one and two convolution layers' transfer, the feature extraction method works better "
        "than the finetuning method.",
        tuple(diff("auc", line("case2", FE, lv), "greater", line("case2", FT, lv))
              for lv in ("1", "2")),
        "case 2, at the same level",
    ))
    add(Claim(
        "5.1.2-c", "5.1.2",
        "All layer-level transfers do not have obvious differences; only four convolution layers' "
        "transfer shows slightly lower rewards than other lines.",
        tuple(diff("auc", line("case2", FE, a), "equivalent", line("case2", FE, b))
              for a, b in (("1", "2"), ("1", "3"), ("2", "3"))),
        "case 2: feature extraction 1, 2 and 3 conv pairwise equivalent (4 conv: 5.1.2-d)",
    ))
    add(Claim(
        "5.1.2-d", "5.1.2",
        "Only four convolution layers' transfer shows slightly lower rewards than other lines due "
        "to the specificity caused by higher layer transfer.",
        against("auc", line("case2", FE, "4"), "less", "case2", FE, ("1", "2", "3")),
        "case 2: feature extraction 4 conv below the other feature extraction levels",
    ))
    add(Claim(
        "5.1.2-e", "5.1.2",
        "Four convolution layers' transfer work best in case 1 with the feature extraction method.",
        against("auc", line("case1", FE, "4"), "greater", "case1", FE, ("1", "2", "3"))
        + (diff("auc", line("case1", FE, "4"), "greater", line("case1", *BASE)),),
        "case 1: feature extraction 4 conv above every other line of its panel",
    ))
    add(Claim(
        "5.1.2-f", "5.1.2",
        "The accumulated reward is equivalent to the reward obtained by the finetuning method in "
        "Fig. 7.",
        (diff("final_mean", line("case1", FE, "4"), "equivalent", line("case1", FT, "4")),),
        "case 1: final reward of feature extraction 4 conv equivalent to finetuning 4 conv (the "
        "same layers transferred)",
    ))
    add(Claim(
        "5.1.2-g", "5.1.2",
        "Other layers' transfer level shows higher reward than the baseline at the beginning; "
        "when dealing with different ship dynamic features, all layer levels do benefit the "
        "learning process at the very beginning.",
        each("initial_mean", "case1", FE, FEATURE_EXTRACTION_LEVELS, "greater",
             line("case1", *BASE)),
        "case 1: every feature extraction level above the baseline over the first 20 % of "
        "episodes",
    ))
    add(Claim(
        "5.1.2-h", "5.1.2",
        "A large continuous variation happens instead of reaching the highest reward step by "
        "step.",
        each("final_std", "case1", FE, ("1", "2", "3"), "greater", line("case1", FE, "4")),
        "case 1: feature extraction 1-3 conv fluctuate more within a run, at the end, than 4 conv",
    ))
    add(Claim(
        "5.1.2-i", "5.1.2",
        "When similarity is high for rule-related features, a higher level of layer transfer is "
        "preferable for the feature extraction method.",
        (levels_trend("auc", "case2", FE, CONV, "increasing"),),
        "case 2 (the rule-related change): AUC rises with the feature extraction level",
    ))
    add(Claim(
        "5.1.2-j", "5.1.2",
        "The ship dynamic features cannot eventually be transferred through separate convolution "
        "layers even if the ship dynamic difference is not high.",
        tuple(diff("final_mean", line("case1", FE, lv), "less", line("case1", FT, lv))
              for lv in ("1", "2", "3")),
        "case 1: frozen 1-3 conv end below the same layers finetuned",
    ))

    # §5.2.1 Finetuning, cases 3 and 4 ------------------------------------------------------------
    add(Claim(
        "5.2.1-a", "5.2.1",
        "By applying the finetuning method to case 3, transfer RL enhances the training "
        "efficiency compared with the baseline.",
        each("auc", "case3", FT, ("1", "2", "3"), "greater", line("case3", *BASE)),
        "case 3: finetuning 1-3 conv above the baseline (the same paragraph calls 4 conv and "
        "4 conv + 2 fc baseline-like: 5.2.1-e)",
    ))
    add(Claim(
        "5.2.1-b", "5.2.1",
        "The three-layer transfer performs best for all levels.",
        against("auc", line("case3", FT, "3"), "greater", "case3", FT, ("1", "2", "4", "4+2fc")),
        "case 3",
    ))
    add(Claim(
        "5.2.1-c", "5.2.1",
        "The reward starts to drop with four convolution layers and the whole model transfer.",
        tuple(diff("auc", line("case3", FT, lv), "less", line("case3", FT, "3"))
              for lv in ("4", "4+2fc")),
        "case 3: 4 conv and 4 conv + 2 fc below 3 conv",
    ))
    add(Claim(
        "5.2.1-d", "5.2.1",
        "The higher layer-level finetuning does not work as well as the lower level.",
        tuple(diff("auc", line("case3", FT, hi), "less", line("case3", FT, lo))
              for hi in ("4", "4+2fc") for lo in ("1", "2")),
        "case 3: 4 conv and 4 conv + 2 fc each below 1 conv and 2 conv",
    ))
    add(Claim(
        "5.2.1-e", "5.2.1",
        "The overall trend of converging lines for four convolution layers and the whole model "
        "transfer looks similar to the baseline.",
        each("auc", "case3", FT, ("4", "4+2fc"), "equivalent", line("case3", *BASE)),
        "case 3",
    ))
    add(Claim(
        "5.2.1-f", "5.2.1",
        "Thus, the finetuning method does not work better than the baseline anymore.",
        each("auc", "case4", FT, FINETUNE_LEVELS, "not_greater", line("case4", *BASE)),
        "case 4: no finetuning level above the baseline by more than the margin",
    ))
    add(Claim(
        "5.2.1-g", "5.2.1",
        "As the number of transferred convolutions increases, the reward decreases accordingly.",
        (levels_trend("auc", "case4", FT, CONV, "decreasing"),),
        "case 4: AUC falls with the number of conv layers transferred (1-4)",
    ))
    add(Claim(
        "5.2.1-h", "5.2.1",
        "The fourth layer transfer and whole model transfer work less optimally in case 4.",
        tuple(diff("auc", line("case4", FT, hi), "less", line("case4", FT, lo))
              for hi in ("4", "4+2fc") for lo in ("1", "2")),
        "case 4: 4 conv and 4 conv + 2 fc each below 1 conv and 2 conv",
    ))
    add(Claim(
        "5.2.1-i", "5.2.1",
        "The three convolution layer transfer works best in other cases and works worst in "
        "case 4.",
        against("auc", line("case4", FT, "3"), "less", "case4", FT, ("1", "2", "4", "4+2fc")),
        "case 4: finetuning 3 conv below every other finetuning level (best elsewhere: "
        "5.1.1-d, 5.2.1-b)",
    ))

    # §5.2.2 Feature extraction, cases 3 and 4 ---------------------------------------------------
    for case in ("case3", "case4"):
        add(Claim(
            f"5.2.2-a.{case}", "5.2.2",
            "When applying the feature extraction method in cases 3 and 4, convolution layer "
            "transfer shows significant performance drops compared to other lines.",
            each("auc", case, FE, FEATURE_EXTRACTION_LEVELS, "less", line(case, *BASE)),
            f"{case_label(case)}: every feature extraction level below the baseline (the other "
            "line of its panel). Another reading, 3 conv below the other feature extraction "
            "levels, would contradict 5.2.2-e's 4 conv lowest in case 4; its weaker form is "
            "5.2.2-b",
        ))
    for case in ("case3", "case4"):
        add(Claim(
            f"5.2.2-b.{case}", "5.2.2",
            "Keeping the first three convolution layers frozen through the training process does "
            "not work better than the one and two convolution layers' transfer anymore.",
            against("auc", line(case, FE, "3"), "not_greater", case, FE, ("1", "2")),
            f"{case_label(case)}",
        ))
    add(Claim(
        "5.2.2-c", "5.2.2",
        "For case 4, because the similarity between the base cases is too low, the transferred "
        "features show side effects even with finetuning, and the same thing happened for the "
        "feature extraction method.",
        each("auc", "case4", FT, FINETUNE_LEVELS, "less", line("case4", *BASE)),
        "case 4: every finetuning level below the baseline (the feature extraction half is "
        "5.2.2-a.case4)",
    ))
    add(Claim(
        "5.2.2-d", "5.2.2",
        "Compared to case 1, 1-3 convolution layer's transfer has similar effects with case 4; "
        "the performances are nearly equivalent.",
        tuple(diff("auc", gain("case4", FE, lv), "equivalent", gain("case1", FE, lv))
              for lv in ("1", "2", "3")),
        "feature extraction 1-3 conv: the gain over the baseline equivalent in cases 4 and 1",
    ))
    add(Claim(
        "5.2.2-e", "5.2.2",
        "In comparison, the four convolution layer transfer shows the lowest reward finally.",
        against("final_mean", line("case4", FE, "4"), "less", "case4", FE, ("1", "2", "3"))
        + (diff("final_mean", line("case4", FE, "4"), "less", line("case4", *BASE)),),
        "case 4: feature extraction 4 conv ends below every other line of its panel",
    ))
    add(Claim(
        "5.2.2-f", "5.2.2",
        "[The four convolution layer transfer] has the higher and highest performance in case 1 "
        "and case 2 when similarity is high, further proving the influence of case-pair "
        "similarity on deeper convolution layer transfer.",
        tuple(diff("final_mean", gain("case4", FE, "4"), "less", gain(other, FE, "4"))
              for other in ("case1", "case2")),
        "feature extraction 4 conv: its final gain over the baseline smaller in case 4 than in "
        "cases 1 and 2",
    ))
    return claims


CLAIMS: tuple[Claim, ...] = tuple(_claims())
"""Every claim of §5 this package tests, in the paper's order."""


# --- Version 2 (fixed before any reading's runs existed) -----------------------------------------

CONTRADICTIONS = (
    ("5.1.2-i", "5.1.2-d",
     "case 2, feature extraction: rising with the level vs 4 conv below 1-3 conv"),
    ("5.2.1-g", "5.2.1-i",
     "case 4, finetuning: falling with the level (3 conv above 4 conv) vs 3 conv the worst"),
    ("5.1-a", "5.1.1-f",
     "finetuning gains equal in cases 1 and 2 vs the whole network's gain smaller in case 1"),
    ("5.1.1-b.case2", "5.1.1-e.case2",
     "case 2, finetuning: rising with the level vs 4 conv below 3 conv"),
)
"""Pairs of the paper's own statements of which at most one can hold (version 2)."""

OVERLAPS = (
    ("5.1.1-d.case1", "5.1.1-e.case1", "5.1.1-d's 3 conv > 4 conv is 5.1.1-e"),
    ("5.1.1-d.case2", "5.1.1-e.case2", "5.1.1-d's 3 conv > 4 conv is 5.1.1-e"),
    ("5.2.1-b", "5.2.1-c", "5.2.1-b's 3 conv > 4 conv and > 4 conv + 2 fc are 5.2.1-c"),
    ("5.2.1-f", "5.2.2-c", "the same five comparisons, read as <= and as <"),
)
"""Claims that test the same comparisons, wholly or in part (version 2)."""


def _claims_v2() -> list[Claim]:
    """Version 1's claims re-read as a reviewer would (``CLAIMS_V2``'s docstring)."""
    partners: dict[str, list[str]] = {}
    for a, b, _ in CONTRADICTIONS:
        partners.setdefault(a, []).append(b)
        partners.setdefault(b, []).append(a)
    overlapping: dict[str, list[str]] = {}
    for a, b, _ in OVERLAPS:
        overlapping.setdefault(a, []).append(b)
        overlapping.setdefault(b, []).append(a)
    revised: dict[str, Claim] = {}
    for case in ("case3", "case4"):
        revised[f"5.2.2-a.{case}"] = Claim(
            f"5.2.2-a.{case}", "5.2.2",
            "When applying the feature extraction method in cases 3 and 4, convolution layer "
            "transfer shows significant performance drops compared to other lines [...] Even "
            "though we verified that the three convolution layer transfer extracts the most "
            "shared feature [...]",
            each("auc", case, FE, ("3",), "less", line(case, *BASE))
            + against("auc", line(case, FE, "3"), "less", case, FE, ("1", "2")),
            f"version 2: the paragraph is about 3 conv: in {case_label(case)} feature extraction "
            "3 conv below the baseline and below 1 and 2 conv (4 conv left out: 5.2.2-e puts it "
            "lowest in case 4)",
        )
    revised["5.1.2-g"] = Claim(
        "5.1.2-g", "5.1.2",
        "Other layers' transfer level shows higher reward than the baseline at the beginning; "
        "when dealing with different ship dynamic features, all layer levels do benefit the "
        "learning process at the very beginning.",
        each("early_mean", "case1", FE, ("1", "2", "3"), "greater", line("case1", *BASE)),
        "version 2: 'other layers' are 1-3 conv (the paragraph opened with 4 conv), and 'the "
        "beginning' is where learning has started: episodes 10-30 % (every case-1 run takes its "
        "first gradient step by episode 37 of 400)",
    )
    out = []
    for claim in CLAIMS:
        claim = revised.get(claim.id, claim)
        out.append(dataclasses.replace(claim, contradicts=tuple(partners.get(claim.id, ())),
                                       overlaps=tuple(overlapping.get(claim.id, ()))))
    # §5.2.1: "Compared to case 2 [...] the higher layer transfers fewer shared features in case 3"
    out.append(Claim(
        "5.2.1-j", "5.2.1",
        "Compared to case 2, the similarity is decreasing, the higher layer transfers fewer "
        "shared features in case 3, and more training time is required to finetune the target "
        "network to deal with case-specific features.",
        tuple(diff("auc", gain("case3", FT, lv), "less", gain("case2", FT, lv))
              for lv in ("4", "4+2fc")),
        "version 2: finetuning 4 conv and 4 conv + 2 fc gain less over the baseline in case 3 "
        "than in case 2",
    ))
    # §5.2 and §6: the central finding, which version 1 checked only piecewise.
    central = ("Features extracted by the base network pretrained in the base case are effective "
               "in case 3, while they can be harmful in case 4 due to the large similarity "
               "changes. [§6] Deeper layer transfers [...] are preferable when there is a high "
               "similarity between base and target cases [...] their effectiveness decreases "
               "with reduced similarity.")
    for method, levels in ((FT, ("3", "4", "4+2fc")), (FE, ("3", "4"))):
        out.append(Claim(
            f"5.2-a.{method}", "5.2", central,
            tuple(diff("auc", gain(hi, method, lv), "greater", gain(lo, method, lv))
                  for lv in levels for hi, lo in (("case2", "case3"), ("case3", "case4"))),
            f"version 2: {study.METHOD_LABELS[method]}, deeper levels ("
            + ", ".join(study.LEVEL_LABELS[lv] for lv in levels)
            + "): the gain over the baseline falls as similarity falls, case 2 > case 3 > case 4",
        ))
    for method in (FT, FE):
        drop = {lv: ((1.0, Line("case2", method, lv)), (-1.0, Line("case2", BL, "0")),
                     (-1.0, Line("case4", method, lv)), (1.0, Line("case4", BL, "0")))
                for lv in ("1", "4")}
        out.append(Claim(
            f"5.2-b.{method}", "5.2",
            "The similarity between case pairs notably influences the transferability in deeper "
            "convolution layers, regardless of the type of features processed. [§6]",
            (diff("auc", drop["4"], "greater", drop["1"]),),
            f"version 2: {study.METHOD_LABELS[method]}: the gain lost from case 2 to case 4 is "
            "larger for 4 conv than for 1 conv",
        ))
    return out


CLAIMS_V2: tuple[Claim, ...] = tuple(_claims_v2())
"""Claims, version 2 (fixed before the readings' runs): version 1 re-read as a reviewer would.
It adds the paper's central finding (5.2-a: the gain of transfer falls with similarity, case 2 >
case 3 > case 4, at the deeper levels; 5.2-b: most at the deepest) and §5.2.1's case 2 vs case 3
comparison (5.2.1-j); re-reads 5.2.2-a (about 3 conv) and 5.1.2-g (1-3 conv, where learning has
started); and marks the paper's contradictory pairs (``CONTRADICTIONS``: at most one of each can
hold) and overlapping claims (``OVERLAPS``: not independent results). Version 1 (``CLAIMS``) stays
as it was, for the reference."""


def independent_groups(claims: Sequence[Claim]) -> list[list[str]]:
    """Claim ids grouped by overlap (connected through ``Claim.overlaps``), in table order: the
    number of groups is the number of independent results."""
    ids = [c.id for c in claims]
    parent = {i: i for i in ids}

    def root(i: str) -> str:
        while parent[i] != i:
            i = parent[i]
        return i

    for c in claims:
        for other in c.overlaps:
            if other in parent:
                parent[root(other)] = root(c.id)
    groups: dict[str, list[str]] = {}
    for i in ids:
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


# --- Evaluation -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class CheckResult:
    """One test of a claim, measured: the values of its terms, the test result and verdict.

    A pending test (a line it reads is incomplete) has no values and no result (None), and
    ``runs_present < runs_needed``.
    """

    check: Check
    values: tuple[float, ...]
    """Each term's mean statistic (for a trend: each level's mean); empty when pending."""
    result: Contrast | Trend | None
    verdict: str
    runs_present: int = 0
    """Finished runs in data/ of the lines the test reads."""
    runs_needed: int = 0
    """Runs the test reads: its distinct lines x the grid's seeds."""
    lines_missing: int = 0
    """Distinct lines of the test that are incomplete."""

    @property
    def pending(self) -> bool:
        return self.verdict == study.PENDING

    @property
    def ci(self) -> tuple[float, float]:
        if self.result is None:
            return (math.nan, math.nan)
        return self.result.ci(study.ci_level(self.check.relation))

    @property
    def p_value(self) -> float:
        if self.result is None:
            return math.nan
        return study.p_value(self.result, self.check.relation)


@dataclass(frozen=True)
class ClaimResult:
    claim: Claim
    checks: tuple[CheckResult, ...]
    verdict: str


def _term_weights(terms: Sequence[Term], signs: Sequence[float]) -> dict[Line, float]:
    weights: dict[Line, float] = {}
    for term, sign in zip(terms, signs, strict=True):
        for w, ln in term:
            weights[ln] = weights.get(ln, 0.0) + sign * w
    return {ln: w for ln, w in weights.items() if w != 0.0}


def evaluate_check(check: Check, per_seed) -> CheckResult:
    """Measure one test; ``per_seed(line, statistic)`` gives the per-seed statistic, shape
    ``(n_seeds,)``."""
    stat = check.statistic
    if check.relation in TREND_RELATIONS:
        samples = [per_seed(t[0][1], stat) for t in check.terms]
        result: Contrast | Trend = study.trend(samples)
        values = result.means
    else:
        weights = _term_weights(check.terms, (1.0, -1.0))
        result = study.welch_contrast([per_seed(ln, stat) for ln in weights],
                                      list(weights.values()))
        values = tuple(
            float(sum(w * np.mean(per_seed(ln, stat)) for w, ln in term)) for term in check.terms
        )
    return CheckResult(check, values, result, study.verdict(result, check.relation))


def _key(ln: Line) -> tuple[str, str, str]:
    return (ln.case, ln.method, ln.level)


def evaluate(loaded: study.Study, claims: Sequence[Claim] = CLAIMS) -> list[ClaimResult]:
    """Every claim's tests and verdict, from a loaded study; a test reading a line in
    ``loaded.missing`` is pending (module docstring)."""
    cache: dict[tuple[Line, str], np.ndarray] = {}

    def per_seed(ln: Line, stat: str) -> np.ndarray:
        key = (ln, stat)
        if key not in cache:
            cache[key] = STATISTICS[stat](loaded.rewards(*_key(ln)))
        return cache[key]

    def measure(check: Check) -> CheckResult:
        lines = list(dict.fromkeys(check.lines))
        present = sum(loaded.runs_present(*_key(ln)) for ln in lines)
        needed = len(lines) * len(loaded.grid.seeds)
        incomplete = sum(_key(ln) in loaded.missing for ln in lines)
        if incomplete:
            return CheckResult(check, (), None, study.PENDING, present, needed, incomplete)
        result = evaluate_check(check, per_seed)
        return CheckResult(check, result.values, result.result, result.verdict, present, needed)

    out = []
    for claim in claims:
        checks = tuple(measure(c) for c in claim.checks)
        out.append(ClaimResult(claim, checks, study.combine(c.verdict for c in checks)))
    return out


def required_lines(claims: Sequence[Claim] = CLAIMS) -> list[Line]:
    """Every line the claims read, in first-use order."""
    return list(dict.fromkeys(ln for c in claims for k in c.checks for ln in k.lines))


# --- Tables ---------------------------------------------------------------------------------------

CSV_COLUMNS = (
    "claim_id", "section", "check", "statistic", "comparison", "relation", "value_a", "value_b",
    "estimate", "ci_level", "ci_low", "ci_high", "p_value", "n_seeds", "runs_present",
    "runs_needed", "check_verdict", "claim_verdict", "sentence", "reading",
)
"""data/claims.csv: one row per test. ``estimate`` is a - b (Spearman's rho for a trend);
``value_a``/``value_b`` the two terms' mean statistics (a trend: empty); ``runs_present`` /
``runs_needed`` the finished runs in data/ of the lines the test reads and how many it needs
(equal unless the test is pending; a pending row leaves every measured column empty)."""


def _num(x: float) -> str:
    return "" if x is None or not math.isfinite(x) else repr(float(x))


def rows(results: Sequence[ClaimResult]) -> list[dict[str, str]]:
    """The rows of data/claims.csv (columns ``CSV_COLUMNS``), as text."""
    out = []
    for cr in results:
        for i, tr in enumerate(cr.checks, start=1):
            common = {
                "claim_id": cr.claim.id, "section": cr.claim.section, "check": str(i),
                "statistic": tr.check.statistic, "comparison": tr.check.description,
                "relation": tr.check.relation, "runs_present": str(tr.runs_present),
                "runs_needed": str(tr.runs_needed), "check_verdict": tr.verdict,
                "claim_verdict": cr.verdict, "sentence": cr.claim.sentence,
                "reading": cr.claim.reading,
            }
            if tr.result is None:
                out.append({**dict.fromkeys(CSV_COLUMNS, ""), **common})
                continue
            is_trend = isinstance(tr.result, Trend)
            estimate = tr.result.rho if is_trend else tr.result.estimate
            lo, hi = tr.ci
            out.append({
                **common,
                "value_a": "" if is_trend else _num(tr.values[0]),
                "value_b": "" if is_trend else _num(tr.values[1]),
                "estimate": _num(estimate), "ci_level": repr(study.ci_level(tr.check.relation)),
                "ci_low": _num(lo), "ci_high": _num(hi), "p_value": _num(tr.p_value),
                "n_seeds": str(min(tr.result.n) if not is_trend else tr.result.n),
            })
    return [{column: row[column] for column in CSV_COLUMNS} for row in out]


def _fmt(x: float, signed: bool = False) -> str:
    if not math.isfinite(x):
        return "n/a"
    return f"{x:+.1f}" if signed else f"{x:.1f}"


def measured(tr: CheckResult) -> str:
    """One test's measurement in words, e.g. "812.3 vs 689.1: Δ +123.2 [45.0, 201.4] (95 % CI)";
    pending: "pending: 14 of 30 needed runs in data/ (2 of 3 lines incomplete)"."""
    if tr.result is None:
        n_lines = len(dict.fromkeys(tr.check.lines))
        return (f"pending: {tr.runs_present} of {tr.runs_needed} needed runs in data/ "
                f"({tr.lines_missing} of {n_lines} lines incomplete)")
    lo, hi = tr.ci
    level = f"{study.ci_level(tr.check.relation):.0%} CI"
    if isinstance(tr.result, Trend):
        means = " / ".join(_fmt(v) for v in tr.values)
        rho = "n/a" if not math.isfinite(tr.result.rho) else f"{tr.result.rho:+.2f}"
        ci = "" if not math.isfinite(lo) else f" [{lo:+.2f}, {hi:+.2f}] ({level})"
        return f"level means {means}: Spearman ρ {rho}{ci}"
    ci = "no CI (< 2 seeds)" if not math.isfinite(lo) else f"[{_fmt(lo, True)}, {_fmt(hi, True)}]"
    return (f"{_fmt(tr.values[0])} vs {_fmt(tr.values[1])}: Δ {_fmt(tr.result.estimate, True)} "
            f"{ci} ({level})")


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def markdown_table(results: Sequence[ClaimResult]) -> str:
    """The claims table of REPORT.md: one row per test, the claim on its first test's row."""
    lines = [
        "| claim | section | sentence (quoted) and reading | check | statistic | measured | p "
        "| check verdict | claim verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for cr in results:
        for i, tr in enumerate(cr.checks):
            first = i == 0
            sentence = f"“{cr.claim.sentence}”" + (
                f" — *{cr.claim.reading}*" if cr.claim.reading else "") if first else ""
            cells = [
                f"**{cr.claim.id}**" if first else "", f"§{cr.claim.section}" if first else "",
                sentence, tr.check.description, tr.check.statistic, measured(tr), _p(tr.p_value),
                tr.verdict, f"**{cr.verdict}**" if first else "",
            ]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def summary(results: Sequence[ClaimResult]) -> dict[str, int]:
    """Number of claims per verdict."""
    counts = dict.fromkeys(study.VERDICTS, 0)
    for cr in results:
        counts[cr.verdict] += 1
    return counts


CSV_COLUMNS_V2 = (*CSV_COLUMNS, "contradicts", "overlaps")
"""data/claims_v2.csv: ``CSV_COLUMNS`` and, per row, the claim's contradictory and overlapping
claims (ids separated by spaces)."""


def rows_v2(results: Sequence[ClaimResult]) -> list[dict[str, str]]:
    """The rows of data/claims_v2.csv (columns ``CSV_COLUMNS_V2``)."""
    by_id = {cr.claim.id: cr.claim for cr in results}
    return [{**row, "contradicts": " ".join(by_id[row["claim_id"]].contradicts),
             "overlaps": " ".join(by_id[row["claim_id"]].overlaps)} for row in rows(results)]


def structure_notes(results: Sequence[ClaimResult]) -> str:
    """Version 2's preface: how many independent results the claims are, and each contradictory
    pair with both verdicts (at most one can be reproduced)."""
    verdict = {cr.claim.id: cr.verdict for cr in results}
    groups = independent_groups([cr.claim for cr in results])
    lines = [
        f"- **{len(results)} claims, {len(groups)} independent results**: "
        + "; ".join(f"{a} and {b} overlap ({why})" for a, b, why in OVERLAPS) + ".",
        "- **The paper contradicts itself** in these pairs; at most one of each can hold:",
    ]
    for a, b, why in CONTRADICTIONS:
        lines.append(f"  - {a} ({verdict.get(a, 'n/a')}) vs {b} ({verdict.get(b, 'n/a')}): "
                     f"{why}")
    return "\n".join(lines)
