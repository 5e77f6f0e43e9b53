"""A similarity study's lines, its measures, its statistic and its registered nested bootstrap
(docs/record/imazu_study.md registers them; every similarity study over a case set uses them).

Per measure (``MEASURES``) and transfer line: Spearman's rho over the situations between the
line's gain (mean AUC of its seeds less the baseline's) and its similarity; (a) the mean rho of
the deep lines, (b) that less the shallow control's rho, and beside them the mean Spearman partial
correlation of the deep lines with the baseline's normalised AUC partialled out. Interval: 95 %
percentile bootstrap, ``REPS`` resamples of numpy ``default_rng(SEED)``, each drawing the
situations with replacement and, within each drawn situation, the baseline's seeds (its AUC,
agreement and CKA together: one run) and each line's seeds with replacement. Verdict
(``estimates.verdict``): **supported** when the interval lies above 0, **contradicted** when
below, else **not decided by the data**.

The situations are ``shipcolav.analysis.cases_similarity.Situation``s; this module needs nothing
of that one (it imports only ``estimates`` and ``similarity``), so the two form no circle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from shipcolav.analysis import similarity
from shipcolav.analysis.estimates import Estimate
from shipcolav.architecture import BASELINE_LEVEL

BASELINE = ("baseline", BASELINE_LEVEL)
TRANSFER_LINES: tuple[tuple[str, str], ...] = (
    ("finetune", "1"), ("finetune", "3"), ("finetune", "4+2fc"),
    ("feature_extraction", "3"), ("feature_extraction", "4"))
"""The registered transfer lines; the first is the shallow control."""
SHALLOW: tuple[str, str] = ("finetune", "1")
DEEP: tuple[tuple[str, str], ...] = tuple(
    (m, lv) for m, lv in TRANSFER_LINES if lv in similarity.DEEP_LEVELS.get(m, ()))
"""The deep lines: those of ``TRANSFER_LINES`` that ``similarity.DEEP_LEVELS`` names."""
LINES: tuple[tuple[str, str], ...] = (BASELINE, *TRANSFER_LINES)
"""Every line a situation trains: the baseline, then the transfer lines."""

MEASURES: tuple[str, ...] = ("cka", "zero_shot", "agreement")
"""The similarity measures: CKA at the line's transferred layer (primary), the base network's
normalised zero-shot return and its action agreement with the baselines (secondary)."""
PRIMARY = "cka"

REPS = 2000
SEED = 0
"""Registered: 2000 resamples of ``numpy.random.default_rng(0)``."""
MIN_SITUATIONS = 3
"""A rho over fewer situations is NaN (undefined)."""

Line = tuple[str, str]


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rho of two ``(n,)`` arrays (ties averaged); NaN when either is constant or
    ``n < MIN_SITUATIONS``. Equals ``similarity_measures.spearman``, in a fraction of its time
    (the bootstrap computes about 50,000)."""
    if x.size < MIN_SITUATIONS or np.all(x == x[0]) or np.all(y == y[0]):
        return math.nan
    return _pearson(ranks(x), ranks(y))


def partial_spearman(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> float:
    """The Spearman partial correlation of ``x`` and ``y`` given ``z`` (all ``(n,)``): the
    Pearson correlation of the residuals of rank(x) and rank(y), each regressed (least squares,
    with an intercept) on rank(z). NaN where undefined (fewer than ``MIN_SITUATIONS`` + 1
    values, or a residual that is zero throughout)."""
    if x.size < MIN_SITUATIONS + 1:
        return math.nan
    rz = ranks(z) - (x.size + 1) / 2.0
    spread = float(rz @ rz)

    def residual(r: np.ndarray) -> np.ndarray:
        r = r - r.mean()
        return r if spread == 0.0 else r - (float(r @ rz) / spread) * rz

    return _pearson(residual(ranks(x)), residual(ranks(y)))


def ranks(a: np.ndarray) -> np.ndarray:
    """The ranks 1..n of ``a`` ``(n,)``, ties given their mean rank (``scipy.stats.rankdata``'s
    "average")."""
    order = np.argsort(a, kind="mergesort")
    ordered = a[order]
    new = np.r_[True, ordered[1:] != ordered[:-1]]
    group = np.cumsum(new)
    starts = np.r_[np.nonzero(new)[0], a.size]
    out = np.empty(a.size)
    out[order] = 0.5 * (starts[group] + starts[group - 1] + 1)
    return out


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    norm = math.sqrt(float(a @ a) * float(b @ b))
    return math.nan if norm < 1e-9 * max(1.0, float(a.size)) else float(a @ b) / norm


@dataclass(frozen=True)
class MeasureResult:
    """One measure's statistics over the situations, each with its bootstrap interval
    (``Estimate.n``: the situations entering a line's correlation, the lines entering a mean)."""

    measure: str
    rho: Mapping[Line, Estimate]
    """Each transfer line's rho."""
    partial: Mapping[Line, Estimate]
    """Each deep line's partial correlation."""
    a: Estimate
    """Hypothesis (a): the mean deep rho."""
    b: Estimate
    """Hypothesis (b): the mean deep rho less the shallow control's."""
    partial_mean: Estimate
    """Beside (a): the mean partial correlation of the deep lines (no verdict)."""
    b90: tuple[float, float] = (math.nan, math.nan)
    """(b)'s 90 % percentile interval from the same resamples: what an equivalence bound is
    read against (``estimates.verdict_with_bound``)."""


@dataclass(frozen=True)
class Result:
    """Every measure's statistics, on ``situations``."""

    situations: tuple[str, ...]
    measures: Mapping[str, MeasureResult]
    reps: int
    seed: int


def _draw(sits: Sequence[Any], rng: np.random.Generator | None, size: int | None = None
          ) -> list[tuple[Any, np.ndarray, dict[Line, np.ndarray]]]:
    """(situation, baseline seed indices, line -> seed indices), all drawn with replacement in
    this order (situations, then per drawn situation its baseline, then its lines), or the
    sample itself when ``rng`` is None; ``size`` situations (default: as many as ``sits``)."""
    if rng is None:
        return [(s, np.arange(s.base_auc.size),
                 {ln: np.arange(a.size) for ln, a in s.line_auc.items()}) for s in sits]
    out = []
    for i in rng.integers(len(sits), size=len(sits) if size is None else size):
        s = sits[i]
        base = rng.integers(s.base_auc.size, size=s.base_auc.size)
        lines = {ln: rng.integers(s.line_auc[ln].size, size=s.line_auc[ln].size)
                 for ln in TRANSFER_LINES if ln in s.line_auc}
        out.append((s, base, lines))
    return out


def _statistics(sample: list[tuple[Any, np.ndarray, dict[Line, np.ndarray]]]
                ) -> dict[str, dict[str, float]]:
    """measure -> {"rho line", "n line", "partial line", "n partial line", "a", "b", "partial"}
    on one sample."""
    # Per drawn situation, once: each line's gain and each measure's similarity per line.
    rows = []
    for s, base, picks in sample:
        base_mean = s.base_auc[base].mean()
        gains = {ln: s.line_auc[ln][pick].mean() - base_mean for ln, pick in picks.items()}
        rows.append((s, base, gains, s.level(base)))
    out: dict[str, dict[str, float]] = {}
    for measure in MEASURES:
        row: dict[str, float] = {}
        for line in TRANSFER_LINES:
            xs, ys, zs = [], [], []
            for s, base, gains, level in rows:
                if line not in gains:
                    continue
                x = s.similarity(measure, line, base)
                if math.isfinite(x):
                    xs.append(x)
                    ys.append(gains[line])
                    zs.append(level)
            x, y, z = np.array(xs), np.array(ys), np.array(zs)
            row[f"rho {line}"] = spearman(x, y)
            row[f"n {line}"] = float(x.size)
            if line in DEEP:
                keep = np.isfinite(z)
                row[f"partial {line}"] = partial_spearman(x[keep], y[keep], z[keep])
                row[f"n partial {line}"] = float(keep.sum())
        row["a"] = _mean([row[f"rho {ln}"] for ln in DEEP])
        row["b"] = row["a"] - row[f"rho {SHALLOW}"]
        row["partial"] = _mean([row[f"partial {ln}"] for ln in DEEP])
        out[measure] = row
    return out


def _mean(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _interval90(draws: Sequence[float]) -> tuple[float, float]:
    d = np.asarray(draws, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return (math.nan, math.nan)
    low, high = np.percentile(d, [5.0, 95.0])
    return (float(low), float(high))


def run(sits: Sequence[Any], reps: int = REPS, seed: int = SEED) -> Result:
    """The statistics on ``sits`` (``cases_similarity.Situation``) and their bootstrap."""
    point = _statistics(_draw(sits, None))
    rng = np.random.default_rng(seed)
    draws = [_statistics(_draw(sits, rng)) for _ in range(reps)] if sits else []

    def estimate(measure: str, key: str, n: int) -> Estimate:
        return Estimate.bootstrap(point[measure][key], [d[measure][key] for d in draws], n)

    measures = {}
    for measure in MEASURES:
        n = {key: int(v) for key, v in point[measure].items() if key.startswith("n ")}
        measures[measure] = MeasureResult(
            measure=measure,
            rho={ln: estimate(measure, f"rho {ln}", n[f"n {ln}"]) for ln in TRANSFER_LINES},
            partial={ln: estimate(measure, f"partial {ln}", n[f"n partial {ln}"]) for ln in DEEP},
            a=estimate(measure, "a", len(DEEP)), b=estimate(measure, "b", len(DEEP) + 1),
            partial_mean=estimate(measure, "partial", len(DEEP)),
            b90=_interval90([d[measure]["b"] for d in draws]))
    return Result(tuple(s.case for s in sits), measures, reps, seed)


@dataclass(frozen=True)
class Spread:
    """The registered bootstrap's sampling spread of (a) and (b) at ``n`` situations drawn like
    the given ones (``spread``): the SD of each over the draws and the widths of its 95 % and
    90 % percentile intervals."""

    n: int
    reps: int
    sd: Mapping[str, float]
    width95: Mapping[str, float]
    width90: Mapping[str, float]


def spread(sits: Sequence[Any], n: int, measure: str = PRIMARY, reps: int = REPS,
           seed: int = SEED) -> Spread:
    """How wide (a)'s and (b)'s intervals are expected to be over ``n`` situations that vary as
    ``sits`` do, seeds within a situation as theirs: the registered nested bootstrap (situations,
    then seeds, with replacement), but drawing ``n`` situations from ``sits`` in each resample.
    With ``n == len(sits)`` it is the bootstrap ``run`` computes; with more, the power of a
    larger study of situations like these (docs/record/population_study.md)."""
    rng = np.random.default_rng(seed)
    draws = [_statistics(_draw(sits, rng, n))[measure] for _ in range(reps)]
    out: dict[str, dict[str, float]] = {"sd": {}, "width95": {}, "width90": {}}
    for key in ("a", "b"):
        d = np.array([row[key] for row in draws], dtype=float)
        d = d[np.isfinite(d)]
        out["sd"][key] = float(d.std(ddof=1))
        out["width95"][key] = float(np.subtract(*np.percentile(d, [97.5, 2.5])))
        out["width90"][key] = float(np.subtract(*np.percentile(d, [95.0, 5.0])))
    return Spread(n, reps, out["sd"], out["width95"], out["width90"])
