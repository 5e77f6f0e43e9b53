"""What a claim of §5 is, and how it is measured over the stored runs.

Each ``Claim`` quotes the sentence of §5 it tests, names the paper section (its id's first part:
5.1.1-b is of §5.1.1), and holds one or more ``Check``s: a relation
(``shipcolav.analysis.study_statistics.verdict``'s table) between per-seed statistics of
configurations. A claim's verdict combines its checks (``study_statistics.combine``): reproduced if
every check is, not reproduced if any check is, else inconclusive. The claims themselves, versions 1
and 2, and how the paper's sentences became tests, are data in ``shipcolav.analysis.paper_claims``;
``evaluate`` computes every verdict from a loaded ``load.Study``; the tables of its verdicts
(data/claims.csv, REPORT.md) are ``shipcolav.report.claim_tables``'s.

**Pending** (a partial grid, ``load.load_study(..., partial=True)``): a check that reads a line
the grid has not finished (``Study.missing``) is not measured at all, never over the seeds that
happen to exist: its verdict is "pending" (runs not yet in data/: the grid has not finished) and
its measurement says how many of the runs it needs are in data/. A claim with any pending check
is pending, whatever its other checks say (``study_statistics.combine``); the other checks keep
their measured verdicts, for the reader. A claim whose lines are all complete gets its real verdict.

**Not run** (a reading that leaves cases out, ``Study.omitted``): a check that reads such a case
will never be measured under that reading, so it is "not run", not pending, and so is its claim.

**Within the margin** (not registered; ``margin_status``): "inconclusive" holds two answers, a
difference shown to lie within the equivalence margin and one still undecided. An inconclusive
claim is *within the margin* when every one of its inconclusive checks is a difference whose
90 % CI lies inside ±``EQUIVALENCE_MARGIN`` (TOST, ``shown_equivalent``), else *undecided*; a
trend has no margin, so a claim with an inconclusive trend check is undecided. The registered
verdict is unchanged: this only says which of the two an inconclusive verdict is.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shipcolav import architecture
from shipcolav.analysis import load, study_statistics
from shipcolav.analysis.study_statistics import (
    DIFFERENCE_RELATIONS,
    RELATION_SYMBOLS,
    STATISTICS,
    TREND_RELATIONS,
    Contrast,
    Trend,
)
from shipcolav.sim.cases import case_in_text


@dataclass(frozen=True)
class Line:
    """One configuration of one target case: a line of Figs. 7-8."""

    case: str
    method: str
    level: str

    @property
    def label(self) -> str:
        return f"{architecture.label(self.method, self.level)} ({case_in_text(self.case)})"


Term = tuple[tuple[float, Line], ...]
"""A weighted sum of lines' mean statistics: one line, or a gain over the baseline."""


def term_label(term: Term) -> str:
    """Readable name of a term: a line, or "case k: A − B"."""
    if len(term) == 1 and term[0][0] == 1.0:
        return term[0][1].label
    if (len(term) == 2 and term[0][0] == 1.0 and term[1][0] == -1.0
            and term[0][1].case == term[1][1].case):
        a, b = term[0][1], term[1][1]
        return (f"{case_in_text(a.case)}: {architecture.label(a.method, a.level)} − "
                f"{architecture.label(b.method, b.level)}")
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
            levels = ", ".join(architecture.LEVEL_LABELS[t[0][1].level] for t in self.terms)
            return (f"{architecture.METHOD_LABELS[first.method]} ({case_in_text(first.case)}) "
                    f"{self.relation} over {levels}")
        a, b = (term_label(t) for t in self.terms)
        return f"{a} {RELATION_SYMBOLS[self.relation]} {b}"


CLAIM_ID = re.compile(r"(\d+(?:\.\d+)*)-\S+")
"""A claim's id: its paper section, a dash and a name within the section ("5.1.1-b.case2")."""


@dataclass(frozen=True)
class Claim:
    """One finding of §5: its id (``CLAIM_ID``), the sentence tested, how it was read, its tests."""

    id: str
    sentence: str
    checks: tuple[Check, ...]
    reading: str = ""
    contradicts: tuple[str, ...] = ()
    """Claims (ids) the paper states that cannot hold together with this one (version 2)."""
    overlaps: tuple[str, ...] = ()
    """Claims (ids) that test the same comparisons, or a part of them (version 2): they are not
    independent results."""

    def __post_init__(self) -> None:
        if not CLAIM_ID.fullmatch(self.id):
            raise ValueError(f"claim id {self.id!r} is not a section, a dash and a name "
                             "(as '5.1.1-b')")

    @property
    def section(self) -> str:
        """The paper section the claim is from: its id up to the dash."""
        return self.id.partition("-")[0]

    @property
    def statistics(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.statistic for t in self.checks))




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
    omitted: tuple[str, ...] = ()
    """The cases it reads that its reading leaves out (then its verdict is "not run")."""

    @property
    def pending(self) -> bool:
        return self.verdict == study_statistics.PENDING

    @property
    def ci(self) -> tuple[float, float]:
        if self.result is None:
            return (math.nan, math.nan)
        return self.result.ci(study_statistics.ci_level(self.check.relation))

    @property
    def p_value(self) -> float:
        if self.result is None:
            return math.nan
        return study_statistics.p_value(self.result, self.check.relation)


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
        result: Contrast | Trend = study_statistics.trend(samples)
        values = result.means
    else:
        weights = _term_weights(check.terms, (1.0, -1.0))
        result = study_statistics.welch_contrast([per_seed(ln, stat) for ln in weights],
                                      list(weights.values()))
        values = tuple(
            float(sum(w * np.mean(per_seed(ln, stat)) for w, ln in term)) for term in check.terms
        )
    return CheckResult(check, values, result, study_statistics.verdict(result, check.relation))


def _key(ln: Line) -> tuple[str, str, str]:
    return (ln.case, ln.method, ln.level)


def evaluate(loaded: load.Study, claims: Sequence[Claim]) -> list[ClaimResult]:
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
        incomplete = sum(_key(ln) not in loaded.curves for ln in lines)
        omitted = tuple(sorted({ln.case for ln in lines} & set(loaded.omitted)))
        if omitted:
            return CheckResult(check, (), None, study_statistics.NOT_RUN, present, needed,
                               incomplete, omitted)
        if incomplete:
            return CheckResult(check, (), None, study_statistics.PENDING, present, needed,
                               incomplete)
        result = evaluate_check(check, per_seed)
        return CheckResult(check, result.values, result.result, result.verdict, present, needed)

    out = []
    for claim in claims:
        checks = tuple(measure(c) for c in claim.checks)
        out.append(ClaimResult(claim, checks, study_statistics.combine(c.verdict for c in checks)))
    return out


WITHIN_MARGIN = "within the margin"
UNDECIDED = "undecided"
MARGIN_LABEL = "within the margin (not registered)"
"""How the tables head the column of ``margin_status``: it is no part of the registered rule."""


def shown_equivalent(tr: CheckResult, margin: float = study_statistics.EQUIVALENCE_MARGIN
                     ) -> bool:
    """Whether a measured difference check lies within ±``margin`` by TOST (its 90 % CI inside
    the margin); a trend, or a check not measured, never does."""
    return (isinstance(tr.result, Contrast)
            and study_statistics.verdict(tr.result, "equivalent", margin) == "reproduced")


def margin_status(cr: ClaimResult) -> str | None:
    """An inconclusive claim's answer (module docstring): ``WITHIN_MARGIN`` when every one of its
    inconclusive checks is ``shown_equivalent``, else ``UNDECIDED``; None for any other verdict."""
    if cr.verdict != "inconclusive":
        return None
    open_checks = [tr for tr in cr.checks if tr.verdict == "inconclusive"]
    return WITHIN_MARGIN if all(shown_equivalent(tr) for tr in open_checks) else UNDECIDED


def required_lines(claims: Sequence[Claim]) -> list[Line]:
    """Every line the claims read, in first-use order."""
    return list(dict.fromkeys(ln for c in claims for k in c.checks for ln in k.lines))
