"""Power of the verdict rule: how many seeds per line would settle the claims ten seeds leave open.

The rules are docs/record/power.md's, fixed before any of these numbers existed. For a claim that is
inconclusive, each check's observed effect and per-line variances are taken as true, and two
numbers of seeds per line are computed (``check_power``):

- (a) **to decide**: the smallest n at which the rule (``study_statistics.verdict``) decides the
  check, reproduced or not reproduced, with probability >= ``POWER``. Differences: the Welch
  contrast's noncentral t (``scipy.stats.nct``) at se(n)^2 = sum_i w_i^2 s_i^2 / n and
  Welch-Satterthwaite df(n) = (n - 1) (sum_i a_i)^2 / sum_i a_i^2, a_i = w_i^2 s_i^2; the
  two-sided test at alpha for ``greater``/``less``, the rule's one-sided tests at the margin for
  ``not_greater`` and ``equivalent``. Trends: the Fisher z of the observed Spearman rho with
  standard error sqrt(1.06 / (N - 3)) (Fieller et al. 1957), N = levels x n, normal power.
- (b) **to show equivalence**: TOST at ``EQUIVALENCE_MARGIN``, power 1 - P(T1 <= t) - P(T2 >= -t)
  (the approximation that treats the two one-sided tests as independent; Phillips 1990 gives
  the exact Owen's-Q form); ``NEVER`` where |effect| >= margin, ``NOT_DEFINED`` for a trend.

A claim takes the largest count of its undecided checks (``claim_power``). ``registered`` picks
the claims 30 seeds would decide (docs/record/thirty_seeds.md); ``thirty_seed_study`` joins seeds
10-29 (``EXTRA_SEEDS_DIR``) to a reading's seeds 0-9, the only function here that reads files.
``allows_both`` and ``with_other_statistic`` are the statistic sensitivity; ``variance_ratio``
the variance between base networks. No torch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from shipcolav.analysis import claims, load
from shipcolav.analysis.claims import Check, Claim, ClaimResult, Line
from shipcolav.analysis.study_statistics import (
    ALPHA,
    EQUIVALENCE_MARGIN,
    STATISTICS,
    TREND_RELATIONS,
    Contrast,
    Trend,
)

POWER = 0.8
SEED_LIMIT = 10**7
"""Seeds per line searched; beyond, a count is ``NEVER``."""
NEVER = "never"
NOT_DEFINED = "n/a"
Seeds = int | str
"""A seed count per line, ``NEVER``, or ``NOT_DEFINED`` (equivalence of a trend)."""
TREND_VARIANCE = 1.06
"""Fieller et al. (1957): var(atanh(rho_Spearman)) ~ 1.06 / (N - 3), as ``Trend.ci``."""
NORMAL_DF = 1e5
"""Beyond these degrees of freedom the noncentral t is taken as normal."""


# --- Power at n seeds per line --------------------------------------------------------------------


def _sf(x: float, df: float, nc: float) -> float:
    """P(T > x), T noncentral t (df, nc); normal beyond ``NORMAL_DF``."""
    if df > NORMAL_DF:
        return float(stats.norm.sf(x - nc))
    return float(stats.nct.sf(x, df, nc))


def tost_power(effect: float, se: float, df: float, margin: float = EQUIVALENCE_MARGIN,
               alpha: float = ALPHA) -> float:
    """Power of TOST (each one-sided Welch test at ``alpha``) to show |contrast| < ``margin``
    when the contrast is ``effect`` with standard error ``se``: 1 - P(T1 <= t) - P(T2 >= -t),
    t = t(1 - alpha, df), noncentralities (effect + margin) / se and (effect - margin) / se,
    floored at 0 (module docstring)."""
    t = float(stats.t.ppf(1 - alpha, df))
    miss_low = 1.0 - _sf(t, df, (effect + margin) / se)
    miss_high = _sf(-t, df, (effect - margin) / se)
    return max(0.0, 1.0 - miss_low - miss_high)


def decide_power(relation: str, effect: float, se: float, df: float,
                 margin: float = EQUIVALENCE_MARGIN, alpha: float = ALPHA) -> float:
    """Probability that the rule decides a difference check (reproduced or not reproduced) at
    standard error ``se`` and ``df`` when the contrast is ``effect`` (docs/record/power.md, (a))."""
    if relation in ("greater", "less"):
        t = float(stats.t.ppf(1 - alpha / 2, df))
        return _sf(t, df, effect / se) + 1.0 - _sf(-t, df, effect / se)
    t = float(stats.t.ppf(1 - alpha, df))
    if relation == "not_greater":
        nc = (effect - margin) / se
        return 1.0 - _sf(-t, df, nc) if effect < margin else _sf(t, df, nc)
    if relation == "equivalent":
        if abs(effect) < margin:
            return tost_power(effect, se, df, margin, alpha)
        return _sf(t, df, (abs(effect) - margin) / se)
    raise ValueError(f"unknown difference relation {relation!r}")


def trend_power(rho: float, levels: int, n: int, alpha: float = ALPHA) -> float:
    """Normal power of the two-sided Spearman test at ``alpha`` with ``levels`` x ``n`` pooled
    samples when the correlation is ``rho``: the Fisher z, se sqrt(1.06 / (N - 3))."""
    pooled = levels * n
    if pooled <= 3:
        return 0.0
    if abs(rho) >= 1:
        return 1.0
    shift = abs(math.atanh(rho)) / math.sqrt(TREND_VARIANCE / (pooled - 3))
    z = float(stats.norm.ppf(1 - alpha / 2))
    return float(stats.norm.cdf(shift - z) + stats.norm.cdf(-shift - z))


def smallest_n(power_at: Callable[[int], float], target: float = POWER,
               limit: int = SEED_LIMIT) -> Seeds:
    """The smallest n >= 2 with ``power_at(n) >= target`` (power rising with n: doubling, then
    bisection); ``NEVER`` when not reached by ``limit``."""
    if power_at(2) >= target:
        return 2
    low, high = 2, 4
    while power_at(high) < target:
        if high >= limit:
            return NEVER
        low, high = high, min(2 * high, limit)
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (low, mid) if power_at(mid) >= target else (mid, high)
    return high


def contrast_seeds(relation: str, effect: float, parts: Sequence[float],
                   margin: float = EQUIVALENCE_MARGIN, alpha: float = ALPHA,
                   target: float = POWER) -> tuple[Seeds, Seeds]:
    """(a) and (b) for a Welch contrast with ``effect`` and ``parts`` a_i = w_i^2 s_i^2 (one per
    line; se(n)^2 = sum a_i / n, df(n) = (n - 1) (sum a_i)^2 / sum a_i^2)."""
    total = float(sum(parts))
    if total == 0.0:  # no variance: the rule decides at any n >= 2 (se 0)
        return 2, (2 if abs(effect) < margin else NEVER)
    df_factor = total**2 / sum(p * p for p in parts)

    def se_df(n: int) -> tuple[float, float]:
        return math.sqrt(total / n), (n - 1) * df_factor

    def decided(n: int) -> float:
        return decide_power(relation, effect, *se_df(n), margin, alpha)

    def equivalent(n: int) -> float:
        return tost_power(effect, *se_df(n), margin, alpha)

    structural_never = (relation in ("greater", "less") and effect == 0.0) or (
        relation in ("equivalent", "not_greater") and abs(effect) == margin
        and (relation == "equivalent" or effect == margin))
    a = NEVER if structural_never else smallest_n(decided, target)
    b = NEVER if abs(effect) >= margin else smallest_n(equivalent, target)
    return a, b


# --- Checks and claims ----------------------------------------------------------------------------


@dataclass(frozen=True)
class CheckPower:
    """One check's seed counts at its observed effect."""

    check: Check
    verdict: str
    """Its verdict at the seeds measured."""
    effect: float
    """a - b (a trend: Spearman rho)."""
    decide: Seeds
    equivalent: Seeds
    leans_against: bool
    """The observed effect lies on the side that makes the check "not reproduced"."""
    against: bool
    """It points significantly against its claim (docs/record/power.md, "Points against")."""


def _weights(check: Check) -> dict[Line, float]:
    """The Welch contrast's weight of each line (terms[0] - terms[1], as ``claims``)."""
    out: dict[Line, float] = {}
    for term, sign in zip(check.terms, (1.0, -1.0), strict=True):
        for w, line in term:
            out[line] = out.get(line, 0.0) + sign * w
    return {line: w for line, w in out.items() if w != 0.0}


def _against(result: Contrast | Trend, relation: str, margin: float, alpha: float
             ) -> tuple[bool, bool]:
    """(leans against, points significantly against) of one measured check."""
    if isinstance(result, Trend):
        wrong = result.rho < 0 if relation == "increasing" else result.rho > 0
        return wrong, bool(wrong and result.p_value / 2 < alpha)
    e = result.estimate
    if relation == "greater":
        return e < 0, bool(e < 0 and result.p_less(0.0) < alpha)
    if relation == "less":
        return e > 0, bool(e > 0 and result.p_greater(0.0) < alpha)
    beyond_high = result.p_greater(margin) < alpha
    if relation == "not_greater":
        return e > margin, bool(beyond_high)
    return abs(e) > margin, bool(beyond_high or result.p_less(-margin) < alpha)


def check_power(check: Check, per_seed: Callable[[Line, str], np.ndarray],
                margin: float = EQUIVALENCE_MARGIN, alpha: float = ALPHA,
                target: float = POWER) -> CheckPower:
    """A check's (a) and (b) and its direction, from ``per_seed(line, statistic)`` (shape
    ``(n_seeds,)``) at the observed effect and variances."""
    measured = claims.evaluate_check(check, per_seed)
    leans, against = _against(measured.result, check.relation, margin, alpha)
    if check.relation in TREND_RELATIONS:
        rho = measured.result.rho
        a = NEVER if not math.isfinite(rho) or rho == 0 else smallest_n(
            lambda n: trend_power(rho, len(check.terms), n, alpha), target)
        return CheckPower(check, measured.verdict, rho, a, NOT_DEFINED, leans, against)
    weights = _weights(check)
    parts = [w * w * float(np.var(per_seed(line, check.statistic), ddof=1))
             for line, w in weights.items()]
    effect = measured.result.estimate
    a, b = contrast_seeds(check.relation, effect, parts, margin, alpha, target)
    return CheckPower(check, measured.verdict, effect, a, b, leans, against)


def largest(counts: Sequence[Seeds]) -> Seeds:
    """What all of ``counts`` need: ``NEVER`` if any is, else ``NOT_DEFINED`` if any is, else
    the largest."""
    if NEVER in counts:
        return NEVER
    if NOT_DEFINED in counts:
        return NOT_DEFINED
    return max(counts)


@dataclass(frozen=True)
class ClaimPower:
    """An inconclusive claim's seed counts: those of its undecided checks (docs/record/power.md)."""

    claim: Claim
    checks: tuple[CheckPower, ...]

    @property
    def undecided(self) -> tuple[CheckPower, ...]:
        return tuple(c for c in self.checks if c.verdict == "inconclusive")

    @property
    def decide(self) -> Seeds:
        return largest([c.decide for c in self.undecided])

    @property
    def equivalent(self) -> Seeds:
        return largest([c.equivalent for c in self.undecided])

    @property
    def against(self) -> bool:
        return any(c.against for c in self.checks)

    @property
    def leans_against(self) -> bool:
        return any(c.leans_against for c in self.undecided)


def claim_power(loaded: load.Study, results: Sequence[ClaimResult]) -> list[ClaimPower]:
    """The seed counts of every inconclusive claim of ``results`` (evaluated on ``loaded``)."""
    cache: dict[tuple[Line, str], np.ndarray] = {}

    def per_seed(line: Line, statistic: str) -> np.ndarray:
        if (line, statistic) not in cache:
            cache[(line, statistic)] = STATISTICS[statistic](
                loaded.rewards(line.case, line.method, line.level))
        return cache[(line, statistic)]

    return [ClaimPower(cr.claim, tuple(check_power(c, per_seed) for c in cr.claim.checks))
            for cr in results if cr.verdict == "inconclusive"]


def within(count: Seeds, seeds: int) -> bool:
    """Whether a seed count is a number no larger than ``seeds``."""
    return isinstance(count, int) and count <= seeds


def registered(powers: Sequence[ClaimPower], seeds: int = 30) -> list[ClaimPower]:
    """The claims ``seeds`` per line would decide: (a) or (b) at most ``seeds``, not marked
    against (docs/record/power.md, "Thirty seeds")."""
    return [p for p in powers if not p.against
            and (within(p.decide, seeds) or within(p.equivalent, seeds))]


# --- Thirty seeds ---------------------------------------------------------------------------------

EXTRA_SEEDS_DIR = "extra_seeds"
"""Under a reading's results root: the runs of seeds beyond its grid's (``runs/`` below it), so
that the reading's own runs/ tree and its grid.json stay as they are."""
EXTRA_SEEDS_FILE = "extra_seeds.json"


def extra_root(reading_root: Path) -> Path:
    """Where the extra seeds of the reading whose results root is ``reading_root`` live."""
    return Path(reading_root) / EXTRA_SEEDS_DIR


def thirty_seed_study(ten: load.Study, reading_root: Path, lines: Sequence[Line],
                      seeds: Sequence[int], base_config: Path) -> load.Study:
    """``lines`` over ``ten``'s seeds and ``seeds`` (read from ``extra_root(reading_root)``),
    as one study: a line lacking any of them is in ``missing``, never loaded over fewer.

    Raises:
        load.StudyDataError: an extra run of another configuration hash than the line's seeds
            in ``ten``, or any refusal of ``load.load_study``.
    """
    every = tuple(ten.grid.seeds) + tuple(seeds)
    grid = load.Grid(ten.grid.profile, every, ten.grid.episodes,
                      f"{ten.grid.source} and seeds {seeds[0]}-{seeds[-1]} of "
                      f"{extra_root(reading_root)}")
    more_grid = dataclasses.replace(grid, seeds=tuple(seeds))
    curves, runs, missing, problems = {}, {}, {}, []
    for line in dict.fromkeys(lines):
        key = (line.case, line.method, line.level)
        extra = load.load_study(extra_root(reading_root), cases=(line.case,),
                                 configurations=((line.method, line.level),), grid=more_grid,
                                 partial=True, base_config_path=base_config)
        if key in extra.missing or key in ten.missing:
            missing[key] = ten.missing.get(key, ()) + extra.missing.get(key, ())
            continue
        hashes = {r.config_hash for r in ten.runs[key] + extra.runs[key]}
        if len(hashes) > 1:
            problems.append(f"{line.label}: configuration hashes {sorted(hashes)} differ between "
                            "seeds 0-9 and the extra seeds")
            continue
        runs[key] = ten.runs[key] + extra.runs[key]
        curves[key] = np.concatenate([ten.curves[key], extra.curves[key]])
    if problems:
        raise load.StudyDataError("; ".join(problems))
    return load.Study(grid, curves, runs, ten.base, (), missing)


# --- The statistic as a sensitivity ---------------------------------------------------------------

PINNING_WORDS = {"auc": ("converg", "training efficiency", "training time"),
                 "final_mean": ("finally", "eventually", "accumulated reward")}
"""Words of a sentence that pin its statistic (docs/record/power.md): the speed of learning (AUC),
the end of training (the last 20 %)."""
OTHER_STATISTIC = {"auc": "final_mean", "final_mean": "auc"}


def pinned_by(claim: Claim) -> str | None:
    """The statistic the claim's sentence pins (its first pinning word's), or None."""
    sentence = claim.sentence.lower()
    for statistic, words in PINNING_WORDS.items():
        if any(word in sentence for word in words):
            return statistic
    return None


def allows_both(claim: Claim) -> bool:
    """Whether the claim's words allow both AUC and the last-20 % mean: every check on one of
    them, and a sentence pinning neither."""
    return (all(c.statistic in OTHER_STATISTIC for c in claim.checks)
            and pinned_by(claim) is None)


def with_other_statistic(claim: Claim) -> Claim:
    """The claim with every check's statistic swapped (auc <-> final_mean), nothing else."""
    return dataclasses.replace(claim, checks=tuple(
        dataclasses.replace(c, statistic=OTHER_STATISTIC[c.statistic]) for c in claim.checks))


# --- Variance between base networks ---------------------------------------------------------------


@dataclass(frozen=True)
class VarianceRatio:
    """Across-seed variances of one statistic, line by line, in two studies (a over b)."""

    ratios: Mapping[tuple[str, str, str], float]
    pooled: float
    """Sum of a's variances over the sum of b's (the ratio of mean variances)."""

    def quantiles(self, q: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0)) -> list[float]:
        return [float(x) for x in np.quantile(list(self.ratios.values()), q)]

    @property
    def geometric_mean(self) -> float:
        return float(np.exp(np.mean(np.log(list(self.ratios.values())))))


def variance_ratio(a: load.Study, b: load.Study, statistic: str = "auc",
                   transfer_only: bool = True) -> VarianceRatio:
    """Per line complete in both, var_a / var_b of the per-seed ``statistic`` (ddof 1), and the
    pooled ratio (docs/record/power.md, "Variance between base networks")."""
    keys = [k for k in a.curves if k in b.curves and (k[1] != "baseline" or not transfer_only)]
    if not keys:
        raise ValueError("no line complete in both studies")
    fn = STATISTICS[statistic]
    va = {k: float(np.var(fn(a.curves[k]), ddof=1)) for k in keys}
    vb = {k: float(np.var(fn(b.curves[k]), ddof=1)) for k in keys}
    return VarianceRatio({k: va[k] / vb[k] for k in keys}, sum(va.values()) / sum(vb.values()))
