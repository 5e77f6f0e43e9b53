"""Reading effects told apart from seed noise: the null of flips, the test of a changed statistic.

The rule is ``docs/record/robustness_rule.md``, registered before any of its numbers existed; this
module follows it. A reading R is compared with its comparison reading C (``Reading.compare_with``)
on the version-2 claims R measures (``measured``, the rule of ``robustness.classify``). Runs that
are byte-identical in R and C are **shared** (``Pair.shared``) and cancel exactly.

- ``null_flips``: how many claims two replicates of one reading flip, resampling each line's
  seeds from the pool of R's and C's runs (shared runs drawn once for both), the verdicts
  recomputed by ``claims.evaluate_check``; ``null_summary`` sets the observed flips beside it.
- ``changes``: per measured claim, whether R **changes** it (verdict differs and R reverses it,
  or one of its checks' statistics differs significantly between R and C: Welch on the difference
  of the contrasts, ``difference_test``, or a bootstrap of the difference of Spearman's rhos,
  ``trend_test``; Benjamini-Hochberg at q = 0.05 within the reading) or it **moved within noise**.
- ``classes``: one class per claim over every reading: robust, changed by <readings>, untested.
- ``gain_changes``: the lines whose AUC gain over the baseline differs significantly (the forest
  plot's filled markers).

Pure functions over loaded studies (``load.load_reading``) and their evaluated claims;
``replication/claims.py`` writes REPORT.md's robustness section and data/robustness.csv,
``replication/forest.py`` the forest plot.
"""

from __future__ import annotations

import hashlib
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from statsmodels.stats.multitest import multipletests

from shipcolav import readings
from shipcolav.analysis import claims, load, robustness, study_statistics

RULE = "docs/record/robustness_rule.md"
RULE_KEY = RULE.replace("docs/record/", "docs/")
"""The rule as ``inputs_sha256`` names it: its page's path when it was registered, before the
record pages moved into docs/record/. A move changes no rule, so the stored nulls' digests stay
as they were made."""
NULL_REPLICATES = 2000
"""B, the replicates of the null of flips per reading (the rule)."""
TREND_RESAMPLES = 2000
"""Bootstrap resamples of the difference of two trends' rhos (the rule)."""
NULL_SEED, TREND_SEED = 24, 25
"""Each reading's random numbers: ``default_rng([seed, zlib.crc32(name)])`` (the rule)."""
Q = 0.05
"""Benjamini-Hochberg's false discovery rate, per reading."""
STATISTICS = tuple(study_statistics.STATISTICS)
"""The columns of a line's per-seed statistics (``Pair.r``, ``Pair.c``)."""
ROBUST, UNTESTED, CHANGED, WITHIN_NOISE, SAME = (
    "robust", "untested", "changed", "moved within noise", "same")

Key = tuple[str, str, str]


@dataclass(frozen=True)
class Pair:
    """Reading ``reading`` beside its comparison ``against``: per line (case, method, level) in
    both, each reading's per-seed statistics, shape ``(n_seeds, len(STATISTICS))``, and which
    seeds are shared (the same run in both), shape ``(n_seeds,)``; the claims R measures, with
    their real verdicts."""

    reading: str
    against: str
    r: Mapping[Key, np.ndarray]
    c: Mapping[Key, np.ndarray]
    shared: Mapping[Key, np.ndarray]
    claims: tuple[claims.Claim, ...]
    verdicts_r: Mapping[str, str]
    verdicts_c: Mapping[str, str]

    @property
    def observed_flips(self) -> int:
        return sum(self.verdicts_r[c.id] != self.verdicts_c[c.id] for c in self.claims)


def _key(line: claims.Line) -> Key:
    return (line.case, line.method, line.level)


def per_seed_statistics(curves: np.ndarray) -> np.ndarray:
    """Every statistic of ``STATISTICS`` of each seed: ``(n_seeds, n_episodes)`` ->
    ``(n_seeds, len(STATISTICS))``."""
    return np.column_stack([study_statistics.STATISTICS[s](curves) for s in STATISTICS])


def measured(name: str, results: Mapping[str, Sequence[claims.ClaimResult]]
             ) -> list[claims.ClaimResult]:
    """The claims reading ``name`` measures: it trains a case they read, and neither its nor its
    comparison's verdict is pending or not run (``robustness.classify``'s rule)."""
    against = readings.READINGS[name].compare_with
    if against not in results:
        return []
    theirs = {cr.claim.id: cr.verdict for cr in results[against]}
    return [cr for cr in results[name]
            if robustness.runs_cases(name, robustness.claim_cases(cr.claim))
            and cr.verdict not in robustness.UNMEASURED
            and theirs[cr.claim.id] not in robustness.UNMEASURED]


def pair(name: str, by_reading: Mapping[str, load.Study],
         results: Mapping[str, Sequence[claims.ClaimResult]]) -> Pair:
    """Reading ``name`` beside its comparison, from the loaded studies and evaluated claims."""
    against = readings.READINGS[name].compare_with
    mine, theirs = by_reading[name], by_reading[against]
    lines = [k for k in mine.curves if k in theirs.curves]
    shared = {}
    for k in lines:
        a, b = mine.curves[k], theirs.curves[k]
        shared[k] = np.array([a.shape == b.shape and np.array_equal(a[s], b[s])
                              for s in range(a.shape[0])])
    chosen = measured(name, results)
    against_verdicts = {cr.claim.id: cr.verdict for cr in results.get(against, ())}
    return Pair(name, against, {k: per_seed_statistics(mine.curves[k]) for k in lines},
                {k: per_seed_statistics(theirs.curves[k]) for k in lines}, shared,
                tuple(cr.claim for cr in chosen), {cr.claim.id: cr.verdict for cr in chosen},
                {cr.claim.id: against_verdicts[cr.claim.id] for cr in chosen})


def verdicts(chosen: Sequence[claims.Claim], table: Mapping[Key, np.ndarray]) -> dict[str, str]:
    """Every claim's verdict from per-seed statistics ``table`` (line -> ``(n, len(STATISTICS))``),
    by ``claims.evaluate_check`` and ``study_statistics.combine``, as ``claims.evaluate``."""

    def per_seed(line: claims.Line, statistic: str) -> np.ndarray:
        return table[_key(line)][:, STATISTICS.index(statistic)]

    return {c.id: study_statistics.combine(claims.evaluate_check(k, per_seed).verdict
                                           for k in c.checks) for c in chosen}


def _rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def _lines(chosen: Sequence[claims.Claim]) -> list[Key]:
    return sorted({_key(ln) for ln in claims.required_lines(chosen)})


def null_flips(p: Pair, replicates: int = NULL_REPLICATES) -> np.ndarray:
    """The flips of ``replicates`` pairs of replicates of one reading, shape ``(replicates,)``:
    each line's shared runs drawn once for both, its other runs drawn for each replicate from the
    pool of R's and C's (with replacement, n per line in all)."""
    rng = _rng(NULL_SEED, p.reading)
    lines = _lines(p.claims)
    flips = np.zeros(replicates, dtype=int)
    for b in range(replicates):
        first, second = {}, {}
        for k in lines:
            mask = p.shared[k]
            both = p.r[k][mask]
            pool = np.vstack([p.r[k][~mask], p.c[k][~mask]])
            kept = both[rng.integers(0, len(both), len(both))]
            m = int((~mask).sum())
            first[k] = np.vstack([kept, pool[rng.integers(0, len(pool), m)]])
            second[k] = np.vstack([kept, pool[rng.integers(0, len(pool), m)]])
        va, vb = verdicts(p.claims, first), verdicts(p.claims, second)
        flips[b] = sum(va[i] != vb[i] for i in va)
    return flips


@dataclass(frozen=True)
class Null:
    """A reading's observed flips beside the null's mean, 95 % interval and P(null >= observed)
    (with the +1 correction), over ``measured`` claims and ``replicates`` replicates."""

    reading: str
    measured: int
    observed: int
    mean: float
    low: float
    high: float
    p: float
    replicates: int


def null_summary(p: Pair, flips: np.ndarray) -> Null:
    flips = np.asarray(flips)
    low, high = np.percentile(flips, [2.5, 97.5])
    exceed = int((flips >= p.observed_flips).sum())
    return Null(p.reading, len(p.claims), p.observed_flips, float(flips.mean()), float(low),
                float(high), (1 + exceed) / (flips.size + 1), int(flips.size))


def inputs_sha256(p: Pair, replicates: int = NULL_REPLICATES) -> str:
    """A digest of everything ``null_flips`` reads: when it is unchanged, so is the null."""
    h = hashlib.sha256(f"{RULE_KEY} {NULL_SEED} {replicates} {p.reading} {p.against}".encode())
    for c in p.claims:
        h.update(c.id.encode())
    for k in _lines(p.claims):
        h.update(repr(k).encode())
        for a in (p.r[k], p.c[k], p.shared[k]):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


# --- Is a statistic changed? ----------------------------------------------------------------------


def difference_test(p: Pair, weights: Mapping[Key, float], statistic: str) -> tuple[float, float]:
    """(D, p): the difference of the contrast sum_L w_L mean(L) between R and C, shared seeds
    cancelled, and its two-sided Welch p (the rule; an undefined test has p = 1)."""
    j = STATISTICS.index(statistic)
    d, parts, dfs = 0.0, [], []
    for k, w in weights.items():
        mask = p.shared[k]
        n, m = mask.size, int((~mask).sum())
        if m == 0:
            continue  # a fully shared line: the same runs
        xr, xc = p.r[k][~mask, j], p.c[k][~mask, j]
        d += w * (m / n) * (xr.mean() - xc.mean())
        if m < 2:
            return d, 1.0
        for x in (xr, xc):
            parts.append(w * w * (m / n) ** 2 * x.var(ddof=1) / m)
            dfs.append(m - 1)
    var = float(sum(parts))
    if var == 0.0:
        return d, 1.0 if d == 0.0 else 0.0
    df = var**2 / sum(q * q / f for q, f in zip(parts, dfs, strict=True))
    return d, float(2 * stats.t.sf(abs(d) / math.sqrt(var), df))


def _rho_rows(groups: Sequence[np.ndarray]) -> np.ndarray:
    """Spearman's rho of level index against each row of the pooled samples (average ranks):
    ``study_statistics.trend``'s statistic, for ``(n_rows, n_i)`` groups."""
    x = np.concatenate([np.full(g.shape[1], float(i)) for i, g in enumerate(groups)])
    y = np.concatenate(groups, axis=1)
    rx = stats.rankdata(x) - (x.size + 1) / 2
    ry = stats.rankdata(y, axis=1)
    ry = ry - ry.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (ry * rx).sum(axis=1) / np.sqrt((rx**2).sum() * (ry**2).sum(axis=1))


def trend_test(p: Pair, check: claims.Check, rng: np.random.Generator,
               resamples: int = TREND_RESAMPLES) -> tuple[float, float]:
    """(rho_R - rho_C, p): the difference of a trend's Spearman rhos and its two-sided bootstrap
    percentile p (shared seeds drawn jointly, the others within each reading; the rule)."""
    j = STATISTICS.index(check.statistic)
    keys = [_key(t[0][1]) for t in check.terms]
    delta = (study_statistics.trend([p.r[k][:, j] for k in keys]).rho
             - study_statistics.trend([p.c[k][:, j] for k in keys]).rho)
    if not math.isfinite(delta):
        return delta, 1.0
    mine, theirs = [], []
    for k in keys:
        mask = p.shared[k]
        both, xr, xc = p.r[k][mask, j], p.r[k][~mask, j], p.c[k][~mask, j]
        kept = both[rng.integers(0, both.size, (resamples, both.size))]
        mine.append(np.hstack([kept, xr[rng.integers(0, xr.size, (resamples, xr.size))]]))
        theirs.append(np.hstack([kept, xc[rng.integers(0, xc.size, (resamples, xc.size))]]))
    deltas = _rho_rows(mine) - _rho_rows(theirs)
    deltas = deltas[np.isfinite(deltas)]
    tail = min(int((deltas <= 0).sum()), int((deltas >= 0).sum()))
    return delta, min(1.0, 2 * (1 + tail) / (deltas.size + 1))


def check_p(p: Pair, check: claims.Check, rng: np.random.Generator) -> float:
    """The p of H0 "the check's statistic is the same under R and C"."""
    if check.relation in study_statistics.TREND_RELATIONS:
        return trend_test(p, check, rng)[1]
    weights = {_key(ln): w for ln, w in claims._term_weights(check.terms, (1.0, -1.0)).items()}
    return difference_test(p, weights, check.statistic)[1]


def _bh(pvalues: Sequence[float]) -> list[bool]:
    if not pvalues:
        return []
    return [bool(x) for x in multipletests(list(pvalues), alpha=Q, method="fdr_bh")[0]]


@dataclass(frozen=True)
class ClaimChange:
    """One measured claim under R beside C: both verdicts, its checks' p-values, which checks
    are significant after Benjamini-Hochberg (1-based), and its status: ``CHANGED``,
    ``WITHIN_NOISE`` or ``SAME``."""

    claim_id: str
    verdict: str
    against: str
    p_values: tuple[float, ...]
    significant: tuple[int, ...]
    status: str

    @property
    def reversed(self) -> bool:
        return {self.verdict, self.against} == robustness.DECIDED


def changes(p: Pair) -> list[ClaimChange]:
    """Every claim R measures, tested (the rule's "Changed, or moved within noise")."""
    rng = _rng(TREND_SEED, p.reading)
    pvalues = [[check_p(p, k, rng) for k in c.checks] for c in p.claims]
    flat = _bh([x for row in pvalues for x in row])
    out, i = [], 0
    for c, row in zip(p.claims, pvalues, strict=True):
        significant = tuple(n + 1 for n in range(len(row)) if flat[i + n])
        i += len(row)
        mine, theirs = p.verdicts_r[c.id], p.verdicts_c[c.id]
        status = SAME
        if mine != theirs:
            decisive = {mine, theirs} == robustness.DECIDED or significant
            status = CHANGED if decisive else WITHIN_NOISE
        out.append(ClaimChange(c.id, mine, theirs, tuple(row), significant, status))
    return out


@dataclass(frozen=True)
class Klass:
    """One claim's class over every reading: robust, changed, or untested; the readings that
    change it and those that move it within noise."""

    claim_id: str
    klass: str
    changed_by: tuple[str, ...]
    moved_by: tuple[str, ...]

    @property
    def label(self) -> str:
        return f"changed by {', '.join(self.changed_by)}" if self.changed_by else self.klass


def classes(claim_ids: Sequence[str], by_reading: Mapping[str, Sequence[ClaimChange]]
            ) -> list[Klass]:
    """One ``Klass`` per claim id, in order (``by_reading``: reading -> ``changes``' result)."""
    out = []
    for cid in claim_ids:
        seen = {name: ch for name, rows in by_reading.items() for ch in rows
                if ch.claim_id == cid}
        changed = tuple(n for n, ch in seen.items() if ch.status == CHANGED)
        moved = tuple(n for n, ch in seen.items() if ch.status == WITHIN_NOISE)
        klass = CHANGED if changed else (ROBUST if seen else UNTESTED)
        out.append(Klass(cid, klass, changed, moved))
    return out


def gain_changes(p: Pair) -> dict[Key, bool]:
    """Every transfer line of a case R trains: whether its AUC gain over its case's baseline
    differs significantly from C's (the difference test, Benjamini-Hochberg over R's lines)."""
    lines = [k for k in sorted(p.r) if k[1] != "baseline" and (k[0], "baseline", "0") in p.r
             and robustness.runs_cases(p.reading, {k[0]})]
    pvalues = [difference_test(p, {k: 1.0, (k[0], "baseline", "0"): -1.0}, "auc")[1]
               for k in lines]
    return dict(zip(lines, _bh(pvalues), strict=True))


@dataclass(frozen=True)
class Analysis:
    """The rule over every reading with runs: each reading beside its comparison, its claims
    tested, its null of flips (None until computed: minutes), and one class per claim."""

    pairs: dict[str, Pair]
    changes: dict[str, list[ClaimChange]]
    nulls: dict[str, Null] | None
    classes: dict[str, Klass]


def analyse(by_reading: Mapping[str, load.Study],
            results: Mapping[str, Sequence[claims.ClaimResult]]) -> Analysis:
    """Every reading other than the reference beside its comparison, tested and classed (the
    nulls are left to the caller: ``null_flips``)."""
    pairs = {name: pair(name, by_reading, results) for name in results
             if name != readings.REFERENCE}
    found = {name: changes(p) for name, p in pairs.items()}
    ids = [cr.claim.id for cr in results[readings.REFERENCE]]
    return Analysis(pairs, found, None, {k.claim_id: k for k in classes(ids, found)})
