"""The statistics the study's claims rest on and the verdict rule (§5), on arrays only.

No file is read or written here and no torch is imported: the inputs are arrays, and every
function's docstring states their shapes (after rliable's ``metrics.py``). Hand-worked examples:
``paper_tests/analysis/test_statistics.py``.

**Statistics**. A learning curve set is an array ``(n_seeds, n_episodes)`` of per-episode
cumulated rewards (Figs. 7-8's y axis); a statistic turns it into one number per seed,
``(n_seeds,)``; comparisons then treat the seeds as independent samples:

- ``auc``: mean reward over all episodes = area under the curve divided by its length. Used for
  "converges faster", "training efficiency", "works better", "performs best".
- ``final_mean``: mean over the last 20 % of episodes (as ``result.json``'s
  ``final_mean_reward``). Used where the paper speaks of the reward reached ("finally").
- ``initial_mean``: mean over the first 20 % of episodes ("at the beginning").
- ``final_std``: standard deviation within a run over its last 20 % of episodes ("a large
  continuous variation").
- ``early_mean``: mean over episodes 10-30 %, just after learning starts (claims version 2).

``welch_contrast`` estimates a linear contrast of group means (a - b, or a gap between gaps),
its standard error and Welch-Satterthwaite degrees of freedom; ``compare(a, b)`` is the two-group
case and equals ``scipy.stats.ttest_ind(a, b, equal_var=False)``. ``trend`` is a Spearman rank
correlation between transfer level and per-seed statistic (``scipy.stats.spearmanr``; exact by
permutation for at most 9 samples).

**Verdict rule** (``verdict``; ALPHA = 0.05, two-sided unless stated):

=============== =========================================== =======================================
relation        "reproduced"                                "not reproduced"
=============== =========================================== =======================================
greater (a > b) a - b > 0 and Welch p < 0.05                a - b < 0 and Welch p < 0.05
less (a < b)    a - b < 0 and Welch p < 0.05                a - b > 0 and Welch p < 0.05
equivalent      90 % CI of a - b inside (-margin, +margin)  90 % CI of a - b entirely beyond
                (two one-sided tests, TOST, each at 0.05)   -margin or +margin
not_greater     one-sided 95 % upper bound of a - b         one-sided 95 % lower bound of a - b
(a <= b)        below +margin                               above +margin
increasing      Spearman rho > 0 and p < 0.05               rho < 0 and p < 0.05
decreasing      rho < 0 and p < 0.05                        rho > 0 and p < 0.05
=============== =========================================== =======================================

Everything else is "inconclusive", including too few seeds to estimate a variance (fewer than
two per group); a line the grid has not finished gives "pending" (``shipcolav.analysis.claims``).
``EQUIVALENCE_MARGIN`` (100 reward units, a tenth of R_goal) was fixed before any transfer run.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from shipcolav.runs.results import FINAL_FRACTION

# --- Per-seed statistics --------------------------------------------------------------------------


def _window(n_episodes: int, fraction: float) -> int:
    """Episodes in the first or last ``fraction`` of a run: ceil(fraction * n), at least one (the
    rule of ``results.summarize``)."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    if n_episodes < 1:
        raise ValueError("a curve needs at least one episode")
    return max(1, math.ceil(fraction * n_episodes))


def _as_curves(curves: np.ndarray) -> np.ndarray:
    curves = np.asarray(curves, dtype=float)
    if curves.ndim != 2:
        raise ValueError(f"curves must have shape (n_seeds, n_episodes), got {curves.shape}")
    return curves


def _first(curves: np.ndarray, fraction: float) -> np.ndarray:
    """The first ``fraction`` of every seed's episodes: ``(n_seeds, n_episodes)`` ->
    ``(n_seeds, k)``, k = ceil(fraction * n_episodes), at least one."""
    curves = _as_curves(curves)
    return curves[:, :_window(curves.shape[1], fraction)]


def _last(curves: np.ndarray, fraction: float) -> np.ndarray:
    """The last ``fraction`` of every seed's episodes: ``(n_seeds, n_episodes)`` ->
    ``(n_seeds, k)``, k = ceil(fraction * n_episodes), at least one."""
    curves = _as_curves(curves)
    return curves[:, -_window(curves.shape[1], fraction):]


def final_mean(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Mean reward of each seed over its last ``fraction`` of episodes (ceil, at least one):
    ``curves`` ``(n_seeds, n_episodes)`` -> ``(n_seeds,)``."""
    return _last(curves, fraction).mean(axis=1)


def initial_mean(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Mean reward of each seed over its first ``fraction`` of episodes (ceil, at least one):
    ``curves`` ``(n_seeds, n_episodes)`` -> ``(n_seeds,)``."""
    return _first(curves, fraction).mean(axis=1)


def auc(curves: np.ndarray) -> np.ndarray:
    """Normalised area under each seed's curve: its mean reward over all episodes,
    ``curves`` ``(n_seeds, n_episodes)`` -> ``(n_seeds,)``."""
    return _as_curves(curves).mean(axis=1)


def final_std(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Standard deviation (ddof 0) of each seed's rewards over its last ``fraction`` of episodes:
    how much a run still fluctuates from episode to episode at the end.

    ``curves`` ``(n_seeds, n_episodes)`` -> ``(n_seeds,)``.
    """
    return _last(curves, fraction).std(axis=1)


EARLY_WINDOW = (0.1, 0.3)
"""``early_mean``'s window, as fractions of the episodes: the start of learning, not of the run.
Measured on the reference: every case-1 run takes its first gradient step (decision 300) by
episode 37 of 400 (9.25 %), so episodes 40-120 are the first fifth of the run after learning
started (claims version 2, 5.1.2-g)."""


def early_mean(curves: np.ndarray, window: tuple[float, float] = EARLY_WINDOW) -> np.ndarray:
    """Mean reward of each seed over episodes ``[window[0] * n, window[1] * n)`` (at least one).

    ``curves`` ``(n_seeds, n_episodes)`` -> ``(n_seeds,)``.
    """
    curves = _as_curves(curves)
    n = curves.shape[1]
    start = min(int(window[0] * n), n - 1)
    stop = max(start + 1, int(window[1] * n))
    return curves[:, start:stop].mean(axis=1)


STATISTICS = {"auc": auc, "final_mean": final_mean, "initial_mean": initial_mean,
              "final_std": final_std, "early_mean": early_mean}
STATISTIC_LABELS = {
    "auc": "mean reward over all episodes (AUC)",
    "final_mean": "mean reward over the last 20 % of episodes",
    "initial_mean": "mean reward over the first 20 % of episodes",
    "final_std": "std of the reward within a run over the last 20 % of episodes",
    "early_mean": "mean reward over episodes 10-30 % (just after learning starts)",
}


# --- Comparisons and the verdict rule -------------------------------------------------------------

ALPHA = 0.05
EQUIVALENCE_MARGIN = 100.0
"""Reward units within which two configurations count as equivalent (our choice, fixed before any
transfer run): a tenth of R_goal = 1000, a twentieth of the goal-collision gap."""

VERDICTS = ("reproduced", "not reproduced", "inconclusive", "pending", "not run")
"""Every verdict a comparison or claim can get; "pending": runs not yet in data/: the grid has not
finished (a line it needs is in ``Study.missing``), so it was not measured; "not run": it reads a
case the study's reading leaves out (``Study.omitted``), so it will never be measured there."""
PENDING = "pending"
NOT_RUN = "not run"
DIFFERENCE_RELATIONS = ("greater", "less", "equivalent", "not_greater")
TREND_RELATIONS = ("increasing", "decreasing")
RELATION_SYMBOLS = {"greater": ">", "less": "<", "equivalent": "≈", "not_greater": "≤",
                    "increasing": "increasing", "decreasing": "decreasing"}


@dataclass(frozen=True)
class Contrast:
    """A linear contrast sum_i w_i mean_i of independent groups, with Welch's standard error.

    ``se`` and ``df`` are NaN when a group has fewer than two samples (no variance estimate).
    """

    estimate: float
    se: float
    df: float
    means: tuple[float, ...]
    n: tuple[int, ...]

    def _t(self, x: float) -> float:
        return (self.estimate - x) / self.se

    def _defined(self) -> bool:
        return math.isfinite(self.se) and math.isfinite(self.df)

    def ci(self, level: float = 0.95) -> tuple[float, float]:
        """Two-sided Welch confidence interval of the contrast (NaN when undefined)."""
        if not self._defined():
            return (math.nan, math.nan)
        half = 0.0 if self.se == 0 else stats.t.ppf(0.5 + level / 2, self.df) * self.se
        return (self.estimate - half, self.estimate + half)

    def p_two_sided(self, x: float = 0.0) -> float:
        """Welch p-value of H0: contrast = x, two-sided."""
        if not self._defined():
            return math.nan
        if self.se == 0:
            return 1.0 if self.estimate == x else 0.0
        return float(2 * stats.t.sf(abs(self._t(x)), self.df))

    def p_greater(self, x: float = 0.0) -> float:
        """One-sided Welch p-value of H0: contrast <= x (small when the contrast exceeds x)."""
        if not self._defined():
            return math.nan
        if self.se == 0:
            return 0.0 if self.estimate > x else 1.0
        return float(stats.t.sf(self._t(x), self.df))

    def p_less(self, x: float = 0.0) -> float:
        """One-sided Welch p-value of H0: contrast >= x (small when the contrast is below x)."""
        if not self._defined():
            return math.nan
        if self.se == 0:
            return 0.0 if self.estimate < x else 1.0
        return float(stats.t.cdf(self._t(x), self.df))


def welch_contrast(samples: Sequence[np.ndarray], weights: Sequence[float]) -> Contrast:
    """Welch's t for the contrast sum_i w_i mean(samples[i]) of independent groups.

    se^2 = sum_i w_i^2 s_i^2 / n_i (s_i^2 with ddof 1); df by Welch-Satterthwaite,
    se^4 / sum_i (w_i^2 s_i^2 / n_i)^2 / (n_i - 1). With two groups and weights (1, -1) this is
    ``scipy.stats.ttest_ind(a, b, equal_var=False)``.

    Args:
        samples: one array of shape ``(n_i,)`` per group (per-seed statistics).
        weights: one weight per group.
    """
    if len(samples) != len(weights) or not samples:
        raise ValueError("one weight per sample group is needed")
    arrays = [np.asarray(s, dtype=float).ravel() for s in samples]
    if any(a.size == 0 for a in arrays):
        raise ValueError("a sample group is empty")
    means = tuple(float(a.mean()) for a in arrays)
    n = tuple(int(a.size) for a in arrays)
    estimate = float(sum(w * m for w, m in zip(weights, means, strict=True)))
    if min(n) < 2:
        return Contrast(estimate, math.nan, math.nan, means, n)
    parts = [w * w * a.var(ddof=1) / a.size for w, a in zip(weights, arrays, strict=True)]
    var = float(sum(parts))
    if var == 0.0:
        return Contrast(estimate, 0.0, float(sum(k - 1 for k in n)), means, n)
    df = var**2 / sum(p * p / (k - 1) for p, k in zip(parts, n, strict=True))
    return Contrast(estimate, math.sqrt(var), float(df), means, n)


def compare(a: np.ndarray, b: np.ndarray) -> Contrast:
    """Difference of means a - b with Welch's t (95 % CI: ``.ci()``, p: ``.p_two_sided()``).

    Args:
        a: per-seed statistics of one configuration, shape ``(n_a,)``.
        b: the same statistic of another, shape ``(n_b,)``.
    """
    return welch_contrast([a, b], [1.0, -1.0])


@dataclass(frozen=True)
class Trend:
    """Spearman rank correlation between group order (level) and the pooled samples."""

    rho: float
    p_value: float
    n: int
    means: tuple[float, ...]

    def ci(self, level: float = 0.95) -> tuple[float, float]:
        """Approximate CI of rho: Fisher z with Fieller et al.'s (1957) variance 1.06 / (n - 3)."""
        if not math.isfinite(self.rho) or self.n < 4 or abs(self.rho) >= 1:
            return (math.nan, math.nan)
        half = stats.norm.ppf(0.5 + level / 2) * math.sqrt(1.06 / (self.n - 3))
        z = math.atanh(self.rho)
        return (math.tanh(z - half), math.tanh(z + half))


EXACT_TREND_MAX_N = 9
"""Up to this many pooled samples a trend's p-value is exact (all n! orderings); above, Spearman's
t approximation (``scipy.stats.spearmanr``), which is too liberal for a handful of samples."""


def _spearman_rho(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman's rho of fixed ``x`` against each row of ``y`` (average ranks for ties)."""
    rx = stats.rankdata(x)
    ry = stats.rankdata(y, axis=-1)
    rx, ry = rx - rx.mean(), ry - ry.mean(axis=-1, keepdims=True)
    return (ry * rx).sum(axis=-1) / np.sqrt((rx**2).sum() * (ry**2).sum(axis=-1))


def trend(samples: Sequence[np.ndarray]) -> Trend:
    """Spearman's rho between the group index (0, 1, 2, ...) and the samples, pooled.

    The p-value is two-sided: exact by permutation for at most ``EXACT_TREND_MAX_N`` samples,
    else ``scipy.stats.spearmanr``'s. Undefined (NaN) when a group has fewer than two samples
    (as for ``welch_contrast``) or every sample is equal.

    Args:
        samples: one array of per-seed statistics, shape ``(n_i,)``, per level, in increasing
            level order.
    """
    arrays = [np.asarray(s, dtype=float).ravel() for s in samples]
    x = np.concatenate([np.full(a.size, float(i)) for i, a in enumerate(arrays)])
    y = np.concatenate(arrays)
    means = tuple(float(a.mean()) for a in arrays)
    if min(a.size for a in arrays) < 2 or np.all(y == y[0]):
        return Trend(math.nan, math.nan, int(y.size), means)
    if y.size <= EXACT_TREND_MAX_N:
        exact = stats.permutation_test(
            (y,), lambda yy, axis=-1: _spearman_rho(x, yy), permutation_type="pairings",
            n_resamples=np.inf, vectorized=True, batch=50_000,
        )
        return Trend(float(exact.statistic), float(exact.pvalue), int(y.size), means)
    result = stats.spearmanr(x, y)
    return Trend(float(result.statistic), float(result.pvalue), int(y.size), means)


def verdict(result: Contrast | Trend, relation: str, margin: float = EQUIVALENCE_MARGIN,
            alpha: float = ALPHA) -> str:
    """The verdict of one comparison under the rule in the module docstring.

    Args:
        result: a ``Contrast`` (a - b) for the difference relations, a ``Trend`` for the trends.
        relation: one of ``DIFFERENCE_RELATIONS`` or ``TREND_RELATIONS``.
        margin: the equivalence margin, reward units (statistic units).
        alpha: the significance level.

    Returns:
        One of ``VERDICTS``.
    """
    if relation in TREND_RELATIONS:
        if not isinstance(result, Trend):
            raise TypeError(f"relation {relation!r} needs a Trend")
        if not (math.isfinite(result.p_value) and result.p_value < alpha):
            return "inconclusive"
        claimed = 1.0 if relation == "increasing" else -1.0
        return "reproduced" if result.rho * claimed > 0 else "not reproduced"
    if relation not in DIFFERENCE_RELATIONS:
        raise ValueError(f"unknown relation {relation!r}")
    if not isinstance(result, Contrast):
        raise TypeError(f"relation {relation!r} needs a Contrast")
    if relation in ("greater", "less"):
        p = result.p_two_sided()
        if not (math.isfinite(p) and p < alpha) or result.estimate == 0:
            return "inconclusive"
        claimed = 1.0 if relation == "greater" else -1.0
        return "reproduced" if result.estimate * claimed > 0 else "not reproduced"
    lower_beyond = result.p_less(-margin)  # small: a - b < -margin
    upper_beyond = result.p_greater(margin)  # small: a - b > +margin
    below_upper = result.p_less(margin)  # small: a - b < +margin
    above_lower = result.p_greater(-margin)  # small: a - b > -margin
    if not math.isfinite(below_upper):
        return "inconclusive"
    if relation == "equivalent":
        if max(below_upper, above_lower) < alpha:  # TOST
            return "reproduced"
        if upper_beyond < alpha or lower_beyond < alpha:
            return "not reproduced"
        return "inconclusive"
    # not_greater: a <= b + margin
    if below_upper < alpha:
        return "reproduced"
    if upper_beyond < alpha:
        return "not reproduced"
    return "inconclusive"


def ci_level(relation: str) -> float:
    """The confidence level that goes with a relation's verdict (0.90 for the margin tests)."""
    return 0.90 if relation in ("equivalent", "not_greater") else 0.95


def p_value(result: Contrast | Trend, relation: str, margin: float = EQUIVALENCE_MARGIN) -> float:
    """The p-value reported for a relation: two-sided Welch (greater, less), TOST's larger p
    (equivalent), one-sided p of a - b < +margin (not_greater), Spearman's (trends)."""
    if isinstance(result, Trend):
        return result.p_value
    if relation == "equivalent":
        return max(result.p_less(margin), result.p_greater(-margin))
    if relation == "not_greater":
        return result.p_less(margin)
    return result.p_two_sided()


def combine(verdicts: Iterable[str]) -> str:
    """A claim of several comparisons: not run if any is (it reads a case its reading leaves
    out), else pending if any is (its runs are not all in data/ yet, whatever the others say),
    else reproduced if all are, not reproduced if any is not, else inconclusive."""
    verdicts = list(verdicts)
    if not verdicts:
        raise ValueError("a claim needs at least one comparison")
    if NOT_RUN in verdicts:
        return NOT_RUN
    if PENDING in verdicts:
        return PENDING
    if all(v == "reproduced" for v in verdicts):
        return "reproduced"
    if any(v == "not reproduced" for v in verdicts):
        return "not reproduced"
    return "inconclusive"
