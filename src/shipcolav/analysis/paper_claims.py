"""The paper's claims (§5, §6) as data: which sentence, read how, tested by which comparisons; a
data table, one entry per claim, longer than the other modules and kept whole.

Every ``Claim`` (``shipcolav.analysis.claims``: what a claim, a check and a line are, and how they
are measured and tabulated) quotes the sentence of the paper it tests and holds its ``Check``s, each
a relation of ``shipcolav.analysis.study_statistics``'s verdict rule between per-seed statistics of
lines (one configuration of one case, a line of Figs. 7-8). ``CLAIMS`` is version 1, in the paper's
order; ``CLAIMS_V2`` re-reads it as a reviewer would, with the paper's contradictory
(``CONTRADICTIONS``) and overlapping (``OVERLAPS``) claims marked.

Version 2 revises version 1's entries, so both stay side by side.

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
- "Similar", "equivalent" is equivalence within ``study_statistics.EQUIVALENCE_MARGIN``; "does
  not work better" is non-superiority (``not_greater``) within the same margin.
- Comparisons across cases use each line's gain over its own case's baseline (rewards of
  different cases differ in scale: another number of decisions, another target ship).

Findings not turned into tests: the paper's explanations ("It infers that the dynamic features
cannot be re-learned", "It may indicate the third layer processes rule-related features"); the
look of Fig. 4's paths ("base case and case 2 look very similar, while case 1 looks different",
see replication/fig4.py); and §5.1's "the feature extraction method leads to very different
results" and §5.2's "an obvious difference" between cases 3 and 4, which state no direction --
their specific differences are the claims of §5.1.2, §5.2.1 and §5.2.2. A sentence read two
ways (5.2.2-a) says so in its ``reading``.

The checks are built with the helpers below, named for what they build:

- ``line_of(case, method, level)``: one line, as a term of a comparison;
- ``baseline_of(case)``: the baseline of a case;
- ``gain_over_baseline(case, method, level)``: a line minus its own case's baseline;
- ``gain_lost(case_from, case_to, method, level)``: the gain of case_from minus that of case_to;
- ``difference(statistic, a, relation, b)``: one check, ``a relation b``;
- ``gains_compared(statistic, case_a, relation, case_b, method, level)``: one line's gain over
  the baseline in two cases, compared;
- ``each_level_against(statistic, case, method, levels, relation, b)``: ``method level relation
  b``, one check per level;
- ``against_each_level(statistic, a, relation, case, method, levels)``: ``a relation method
  level``, one check per level;
- ``each_level_against_each(statistic, case, method, levels, relation, others)``: every level
  against every level of ``others``, one check per pair;
- ``methods_compared(statistic, case, method_a, relation, method_b, levels)``: two methods at the
  same level, one check per level;
- ``against_its_panel(statistic, case, method, level, relation, others)``: one line against the
  other levels ``others`` of its method and its case's baseline (every other line of its panel);
- ``trend_over_levels(statistic, case, method, levels, relation)``: a Spearman trend over levels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from shipcolav import architecture
from shipcolav.analysis.claims import Check, Claim, Line, Term
from shipcolav.architecture import BASELINE_LEVEL, METHOD_LEVELS
from shipcolav.sim.cases import case_in_text

SECTIONS = ("5.1", "5.1.1", "5.1.2", "5.2", "5.2.1", "5.2.2")
"""The sections of the paper a claim can come from."""

FINETUNE_LEVELS: tuple[str, ...] = METHOD_LEVELS["finetune"]
FEATURE_EXTRACTION_LEVELS: tuple[str, ...] = METHOD_LEVELS["feature_extraction"]
CONV_LEVELS = ("1", "2", "3", "4")
"""The levels that transfer convolution layers only."""


# --- Building blocks ------------------------------------------------------------------------------


def line_of(case: str, method: str, level: str) -> Term:
    """One line of Figs. 7-8, as a term of a comparison."""
    return ((1.0, Line(case, method, level)),)


def baseline_of(case: str) -> Term:
    """The baseline line of ``case``."""
    return line_of(case, "baseline", BASELINE_LEVEL)


def gain_over_baseline(case: str, method: str, level: str) -> Term:
    """A line's gain over its own case's baseline: line - baseline."""
    return ((1.0, Line(case, method, level)), (-1.0, Line(case, "baseline", BASELINE_LEVEL)))


def gain_lost(case_from: str, case_to: str, method: str, level: str) -> Term:
    """How much of a line's gain over the baseline is lost from ``case_from`` to ``case_to``."""
    return (gain_over_baseline(case_from, method, level)
            + tuple((-w, ln) for w, ln in gain_over_baseline(case_to, method, level)))


def gains_compared(statistic: str, case_a: str, relation: str, case_b: str, method: str,
                   level: str) -> Check:
    """One line's gain over the baseline in ``case_a`` ``relation`` the same line's gain in
    ``case_b`` (rewards of different cases differ in scale; their gains can be compared)."""
    return difference(statistic, gain_over_baseline(case_a, method, level), relation,
                      gain_over_baseline(case_b, method, level))


def difference(statistic: str, a: Term, relation: str, b: Term) -> Check:
    """The check ``a relation b`` of one statistic."""
    return Check(statistic, relation, (a, b))


def each_level_against(statistic: str, case: str, method: str, levels: Sequence[str],
                       relation: str, b: Term) -> tuple[Check, ...]:
    """``method level relation b`` for every level."""
    return tuple(difference(statistic, line_of(case, method, lv), relation, b) for lv in levels)


def against_each_level(statistic: str, a: Term, relation: str, case: str, method: str,
                       levels: Sequence[str]) -> tuple[Check, ...]:
    """``a relation method level`` for every level."""
    return tuple(difference(statistic, a, relation, line_of(case, method, lv)) for lv in levels)


def each_level_against_each(statistic: str, case: str, method: str, levels: Sequence[str],
                            relation: str, others: Sequence[str]) -> tuple[Check, ...]:
    """``method level relation method other`` for every level of ``levels`` and every level of
    ``others``, in that order (one case, one method)."""
    return tuple(difference(statistic, line_of(case, method, lv), relation,
                            line_of(case, method, other)) for lv in levels for other in others)


def methods_compared(statistic: str, case: str, method_a: str, relation: str, method_b: str,
                     levels: Sequence[str]) -> tuple[Check, ...]:
    """``method_a level relation method_b level`` for every level (one case)."""
    return tuple(difference(statistic, line_of(case, method_a, lv), relation,
                            line_of(case, method_b, lv)) for lv in levels)


def against_its_panel(statistic: str, case: str, method: str, level: str, relation: str,
                      others: Sequence[str]) -> tuple[Check, ...]:
    """``method level relation`` every other line of its panel: the levels ``others`` of the
    same method, then the case's baseline."""
    this = line_of(case, method, level)
    return (against_each_level(statistic, this, relation, case, method, others)
            + (difference(statistic, this, relation, baseline_of(case)),))


def trend_over_levels(statistic: str, case: str, method: str, levels: Sequence[str],
                      relation: str) -> Check:
    """The statistic ``relation`` ("increasing", "decreasing") over ``levels`` of one method."""
    return Check(statistic, relation, tuple(line_of(case, method, lv) for lv in levels))


def _version_1() -> list[Claim]:
    """Version 1 (``CLAIMS``): every claim of §5 this package tests, in the paper's order."""
    claims: list[Claim] = []
    add = claims.append

    # §5.1 ----------------------------------------------------------------------------------------
    add(Claim(
        "5.1-a",
        "The training results of the finetuning method for two target cases, case 1 and case 2, "
        "are very similar.",
        tuple(gains_compared("auc", "case1", "equivalent", "case2", "finetune", lv)
              for lv in FINETUNE_LEVELS),
        "each finetuning level's gain over its case's baseline is the same in cases 1 and 2",
    ))

    # §5.1.1 Finetuning, cases 1 and 2 ------------------------------------------------------------
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-a.{case}",
            "The finetuning method enhances the training efficiency compared to the baseline.",
            each_level_against("auc", case, "finetune", FINETUNE_LEVELS, "greater",
                               baseline_of(case)),
            f"{case_in_text(case)}: every finetuning level above the baseline",
        ))
    for case, levels in (("case1", CONV_LEVELS), ("case2", FINETUNE_LEVELS)):
        add(Claim(
            f"5.1.1-b.{case}",
            "Higher layer-level transfer converges faster than lower layer-level transfer, "
            "except for a slight performance drop for whole network transfer in case 1.",
            (trend_over_levels("auc", case, "finetune", levels, "increasing"),),
            f"{case_in_text(case)}: AUC rises with the level"
            + (" (4 conv + 2 fc excepted, as the sentence says)" if case == "case1" else ""),
        ))
    add(Claim(
        "5.1.1-c",
        "... except for a slight performance drop for whole network transfer in case 1.",
        (difference("auc", line_of("case1", "finetune", "4+2fc"), "less",
                    line_of("case1", "finetune", "4")),),
        "case 1: the whole network below the 4 conv transfer it extends",
    ))
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-d.{case}",
            "The three convolution layers extract more features shared by the base case and the "
            "target cases than the one and two convolution layers, leading to the fastest "
            "convergence.",
            against_each_level("auc", line_of(case, "finetune", "3"), "greater", case, "finetune",
                               ("1", "2", "4", "4+2fc")),
            f"{case_in_text(case)}: finetuning 3 conv above every other finetuning level",
        ))
    for case in ("case1", "case2"):
        add(Claim(
            f"5.1.1-e.{case}",
            "Four convolution layers' transfer works not as well as three convolution layers' "
            "transfer due to some base case-specific features.",
            (difference("auc", line_of(case, "finetune", "4"), "less",
                        line_of(case, "finetune", "3")),),
            f"{case_in_text(case)}",
        ))
    add(Claim(
        "5.1.1-f",
        "The whole network transfer, including the fully connected layers (related to "
        "decision-making), leads to lower reward and slower convergence in case 1 than in case 2.",
        (gains_compared("final_mean", "case1", "less", "case2", "finetune", "4+2fc"),
         gains_compared("auc", "case1", "less", "case2", "finetune", "4+2fc")),
        "gain of 4 conv + 2 fc over the baseline smaller in case 1 than in case 2, at the end "
        "(lower reward) and over training (slower convergence)",
    ))

    # §5.1.2 Feature extraction, cases 1 and 2 ---------------------------------------------------
    add(Claim(
        "5.1.2-a",
        "In case 2, all convolution layer-level transfer works better than the baseline.",
        each_level_against("auc", "case2", "feature_extraction", FEATURE_EXTRACTION_LEVELS,
                           "greater", baseline_of("case2")),
    ))
    add(Claim(
        "5.1.2-b",
        "For one and two convolution layers' transfer, the feature extraction method works better "
        "than the finetuning method.",
        methods_compared("auc", "case2", "feature_extraction", "greater", "finetune", ("1", "2")),
        "case 2, at the same level",
    ))
    add(Claim(
        "5.1.2-c",
        "All layer-level transfers do not have obvious differences; only four convolution layers' "
        "transfer shows slightly lower rewards than other lines.",
        tuple(difference("auc", line_of("case2", "feature_extraction", a), "equivalent",
                         line_of("case2", "feature_extraction", b))
              for a, b in (("1", "2"), ("1", "3"), ("2", "3"))),
        "case 2: feature extraction 1, 2 and 3 conv pairwise equivalent (4 conv: 5.1.2-d)",
    ))
    add(Claim(
        "5.1.2-d",
        "Only four convolution layers' transfer shows slightly lower rewards than other lines due "
        "to the specificity caused by higher layer transfer.",
        against_each_level("auc", line_of("case2", "feature_extraction", "4"), "less", "case2",
                           "feature_extraction", ("1", "2", "3")),
        "case 2: feature extraction 4 conv below the other feature extraction levels",
    ))
    add(Claim(
        "5.1.2-e",
        "Four convolution layers' transfer work best in case 1 with the feature extraction method.",
        against_its_panel("auc", "case1", "feature_extraction", "4", "greater", ("1", "2", "3")),
        "case 1: feature extraction 4 conv above every other line of its panel",
    ))
    add(Claim(
        "5.1.2-f",
        "The accumulated reward is equivalent to the reward obtained by the finetuning method in "
        "Fig. 7.",
        (difference("final_mean", line_of("case1", "feature_extraction", "4"), "equivalent",
                    line_of("case1", "finetune", "4")),),
        "case 1: final reward of feature extraction 4 conv equivalent to finetuning 4 conv (the "
        "same layers transferred)",
    ))
    add(Claim(
        "5.1.2-g",
        "Other layers' transfer level shows higher reward than the baseline at the beginning; "
        "when dealing with different ship dynamic features, all layer levels do benefit the "
        "learning process at the very beginning.",
        each_level_against("initial_mean", "case1", "feature_extraction", FEATURE_EXTRACTION_LEVELS,
                           "greater",
             baseline_of("case1")),
        "case 1: every feature extraction level above the baseline over the first 20 % of "
        "episodes",
    ))
    add(Claim(
        "5.1.2-h",
        "A large continuous variation happens instead of reaching the highest reward step by "
        "step.",
        each_level_against("final_std", "case1", "feature_extraction", ("1", "2", "3"), "greater",
                           line_of("case1", "feature_extraction", "4")),
        "case 1: feature extraction 1-3 conv fluctuate more within a run, at the end, than 4 conv",
    ))
    add(Claim(
        "5.1.2-i",
        "When similarity is high for rule-related features, a higher level of layer transfer is "
        "preferable for the feature extraction method.",
        (trend_over_levels("auc", "case2", "feature_extraction", CONV_LEVELS, "increasing"),),
        "case 2 (the rule-related change): AUC rises with the feature extraction level",
    ))
    add(Claim(
        "5.1.2-j",
        "The ship dynamic features cannot eventually be transferred through separate convolution "
        "layers even if the ship dynamic difference is not high.",
        methods_compared("final_mean", "case1", "feature_extraction", "less", "finetune",
                         ("1", "2", "3")),
        "case 1: frozen 1-3 conv end below the same layers finetuned",
    ))

    # §5.2.1 Finetuning, cases 3 and 4 ------------------------------------------------------------
    add(Claim(
        "5.2.1-a",
        "By applying the finetuning method to case 3, transfer RL enhances the training "
        "efficiency compared with the baseline.",
        each_level_against("auc", "case3", "finetune", ("1", "2", "3"), "greater",
                           baseline_of("case3")),
        "case 3: finetuning 1-3 conv above the baseline (the same paragraph calls 4 conv and "
        "4 conv + 2 fc baseline-like: 5.2.1-e)",
    ))
    add(Claim(
        "5.2.1-b",
        "The three-layer transfer performs best for all levels.",
        against_each_level("auc", line_of("case3", "finetune", "3"), "greater", "case3", "finetune",
                           ("1", "2", "4", "4+2fc")),
        "case 3",
    ))
    add(Claim(
        "5.2.1-c",
        "The reward starts to drop with four convolution layers and the whole model transfer.",
        each_level_against_each("auc", "case3", "finetune", ("4", "4+2fc"), "less",
                                ("3",)),
        "case 3: 4 conv and 4 conv + 2 fc below 3 conv",
    ))
    add(Claim(
        "5.2.1-d",
        "The higher layer-level finetuning does not work as well as the lower level.",
        each_level_against_each("auc", "case3", "finetune", ("4", "4+2fc"), "less",
                                ("1", "2")),
        "case 3: 4 conv and 4 conv + 2 fc each below 1 conv and 2 conv",
    ))
    add(Claim(
        "5.2.1-e",
        "The overall trend of converging lines for four convolution layers and the whole model "
        "transfer looks similar to the baseline.",
        each_level_against("auc", "case3", "finetune", ("4", "4+2fc"), "equivalent",
                           baseline_of("case3")),
        "case 3",
    ))
    add(Claim(
        "5.2.1-f",
        "Thus, the finetuning method does not work better than the baseline anymore.",
        each_level_against("auc", "case4", "finetune", FINETUNE_LEVELS, "not_greater",
                           baseline_of("case4")),
        "case 4: no finetuning level above the baseline by more than the margin",
    ))
    add(Claim(
        "5.2.1-g",
        "As the number of transferred convolutions increases, the reward decreases accordingly.",
        (trend_over_levels("auc", "case4", "finetune", CONV_LEVELS, "decreasing"),),
        "case 4: AUC falls with the number of conv layers transferred (1-4)",
    ))
    add(Claim(
        "5.2.1-h",
        "The fourth layer transfer and whole model transfer work less optimally in case 4.",
        each_level_against_each("auc", "case4", "finetune", ("4", "4+2fc"), "less",
                                ("1", "2")),
        "case 4: 4 conv and 4 conv + 2 fc each below 1 conv and 2 conv",
    ))
    add(Claim(
        "5.2.1-i",
        "The three convolution layer transfer works best in other cases and works worst in "
        "case 4.",
        against_each_level("auc", line_of("case4", "finetune", "3"), "less", "case4", "finetune",
                           ("1", "2", "4", "4+2fc")),
        "case 4: finetuning 3 conv below every other finetuning level (best elsewhere: "
        "5.1.1-d, 5.2.1-b)",
    ))

    # §5.2.2 Feature extraction, cases 3 and 4 ---------------------------------------------------
    for case in ("case3", "case4"):
        add(Claim(
            f"5.2.2-a.{case}",
            "When applying the feature extraction method in cases 3 and 4, convolution layer "
            "transfer shows significant performance drops compared to other lines.",
            each_level_against("auc", case, "feature_extraction", FEATURE_EXTRACTION_LEVELS, "less",
                               baseline_of(case)),
            f"{case_in_text(case)}: every feature extraction level below the baseline (the "
            "other line of its panel). Another reading, 3 conv below the other feature extraction "
            "levels, would contradict 5.2.2-e's 4 conv lowest in case 4; its weaker form is "
            "5.2.2-b",
        ))
    for case in ("case3", "case4"):
        add(Claim(
            f"5.2.2-b.{case}",
            "Keeping the first three convolution layers frozen through the training process does "
            "not work better than the one and two convolution layers' transfer anymore.",
            against_each_level("auc", line_of(case, "feature_extraction", "3"), "not_greater", case,
                               "feature_extraction", ("1", "2")),
            f"{case_in_text(case)}",
        ))
    add(Claim(
        "5.2.2-c",
        "For case 4, because the similarity between the base cases is too low, the transferred "
        "features show side effects even with finetuning, and the same thing happened for the "
        "feature extraction method.",
        each_level_against("auc", "case4", "finetune", FINETUNE_LEVELS, "less",
                           baseline_of("case4")),
        "case 4: every finetuning level below the baseline (the feature extraction half is "
        "5.2.2-a.case4)",
    ))
    add(Claim(
        "5.2.2-d",
        "Compared to case 1, 1-3 convolution layer's transfer has similar effects with case 4; "
        "the performances are nearly equivalent.",
        tuple(gains_compared("auc", "case4", "equivalent", "case1", "feature_extraction", lv)
              for lv in ("1", "2", "3")),
        "feature extraction 1-3 conv: the gain over the baseline equivalent in cases 4 and 1",
    ))
    add(Claim(
        "5.2.2-e",
        "In comparison, the four convolution layer transfer shows the lowest reward finally.",
        against_its_panel("final_mean", "case4", "feature_extraction", "4", "less",
                          ("1", "2", "3")),
        "case 4: feature extraction 4 conv ends below every other line of its panel",
    ))
    add(Claim(
        "5.2.2-f",
        "[The four convolution layer transfer] has the higher and highest performance in case 1 "
        "and case 2 when similarity is high, further proving the influence of case-pair "
        "similarity on deeper convolution layer transfer.",
        tuple(gains_compared("final_mean", "case4", "less", other, "feature_extraction", "4")
              for other in ("case1", "case2")),
        "feature extraction 4 conv: its final gain over the baseline smaller in case 4 than in "
        "cases 1 and 2",
    ))
    return claims


CLAIMS: tuple[Claim, ...] = tuple(_version_1())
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


def _version_2() -> list[Claim]:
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
            f"5.2.2-a.{case}",
            "When applying the feature extraction method in cases 3 and 4, convolution layer "
            "transfer shows significant performance drops compared to other lines [...] Even "
            "though we verified that the three convolution layer transfer extracts the most "
            "shared feature [...]",
            each_level_against("auc", case, "feature_extraction", ("3",), "less", baseline_of(case))
            + against_each_level("auc", line_of(case, "feature_extraction", "3"), "less", case,
                                 "feature_extraction", ("1", "2")),
            f"version 2: the paragraph is about 3 conv: in {case_in_text(case)} feature "
            "extraction 3 conv below the baseline and below 1 and 2 conv (4 conv left out: "
            "5.2.2-e puts it lowest in case 4)",
        )
    revised["5.1.2-g"] = Claim(
        "5.1.2-g",
        "Other layers' transfer level shows higher reward than the baseline at the beginning; "
        "when dealing with different ship dynamic features, all layer levels do benefit the "
        "learning process at the very beginning.",
        each_level_against("early_mean", "case1", "feature_extraction", ("1", "2", "3"), "greater",
                           baseline_of("case1")),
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
        "5.2.1-j",
        "Compared to case 2, the similarity is decreasing, the higher layer transfers fewer "
        "shared features in case 3, and more training time is required to finetune the target "
        "network to deal with case-specific features.",
        tuple(gains_compared("auc", "case3", "less", "case2", "finetune", lv)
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
    for method, levels in (("finetune", ("3", "4", "4+2fc")), ("feature_extraction", ("3", "4"))):
        out.append(Claim(
            f"5.2-a.{method}", central,
            tuple(gains_compared("auc", hi, "greater", lo, method, lv)
                  for lv in levels for hi, lo in (("case2", "case3"), ("case3", "case4"))),
            f"version 2: {architecture.METHOD_LABELS[method]}, deeper levels ("
            + ", ".join(architecture.LEVEL_LABELS[lv] for lv in levels)
            + "): the gain over the baseline falls as similarity falls, case 2 > case 3 > case 4",
        ))
    for method in ("finetune", "feature_extraction"):
        drop = {lv: gain_lost("case2", "case4", method, lv) for lv in ("1", "4")}
        out.append(Claim(
            f"5.2-b.{method}",
            "The similarity between case pairs notably influences the transferability in deeper "
            "convolution layers, regardless of the type of features processed. [§6]",
            (difference("auc", drop["4"], "greater", drop["1"]),),
            f"version 2: {architecture.METHOD_LABELS[method]}: the gain lost from case 2 to case 4 "
            "is larger for 4 conv than for 1 conv",
        ))
    return out


CLAIMS_V2: tuple[Claim, ...] = tuple(_version_2())
"""Claims, version 2 (fixed before the readings' runs): version 1 re-read as a reviewer would.
It adds the paper's central finding (5.2-a: the gain of transfer falls with similarity, case 2 >
case 3 > case 4, at the deeper levels; 5.2-b: most at the deepest) and §5.2.1's case 2 vs case 3
comparison (5.2.1-j); re-reads 5.2.2-a (about 3 conv) and 5.1.2-g (1-3 conv, where learning has
started); and marks the paper's contradictory pairs (``CONTRADICTIONS``: at most one of each can
hold) and overlapping claims (``OVERLAPS``: not independent results). Version 1 (``CLAIMS``) stays
as it was, for the reference."""
