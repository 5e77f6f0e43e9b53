"""The study's stored learning curves, checked, and the statistics its claims rest on (§5).

**The grid** (SPEC "The study"): per target case (``TARGET_CASES``) ten configurations
(``CONFIGURATIONS``): the baseline, finetuning with 1-4 conv and 4 conv + 2 fc transferred,
feature extraction with 1-4 conv transferred and frozen; each run over the same seeds. Which
seeds and how many episodes the grid holds comes from ``data/grid.json`` when the grid runner
wrote one (``read_grid``), else it is inferred from the runs present (seeds 0 ... the largest seed
found, episodes the value most runs were configured with), and the report says which.

**Loading** (``load_study``) refuses, naming every offending run directory at once, rather than
average it in or leave it out: a missing seed, an unfinished or inconsistent run
(``results.load_run``), a run with another number of episodes than the grid, seeds of one
configuration made by different configuration hashes, a run whose hyperparameters differ from the
rest of the grid, and a transfer run whose ``base_config_hash`` is not the hash of the base
network in ``data/base``. Runs of seeds outside the grid are left out and listed
(``Study.ignored``).

**A partial grid** (``load_study(..., partial=True)``): the grid takes hours and is resumed
across sessions, so data/ may hold some lines of Figs. 7-8 and not others. A line, one
(case, method, level), is then either complete over every seed of the grid, and loaded, or left
out and listed in ``Study.missing`` with the runs it lacks: not started, or not finished (no
result.json yet: a run in flight), or unreadable as a finished run. A line is never loaded over
a subset of its seeds. Every other refusal stays an error, for complete and incomplete lines
alike: a finished run with another number of episodes, a foreign configuration hash, other
hyperparameters or another base network is not the grid's run, and no amount of waiting makes it
one.

**Statistics** (after rliable: each docstring states its input's shape). A learning curve set is
an array ``(n_seeds, n_episodes)`` of per-episode cumulated rewards (Figs. 7-8's y axis); a
statistic turns it into one number per seed, ``(n_seeds,)``; comparisons then treat the seeds
as independent samples:

- ``auc``: mean reward over all episodes = area under the curve divided by its length. Used for
  "converges faster", "training efficiency", "works better", "performs best".
- ``final_mean``: mean over the last 20 % of episodes (as ``result.json``'s
  ``final_mean_reward``). Used where the paper speaks of the reward reached ("finally").
- ``initial_mean``: mean over the first 20 % of episodes ("at the beginning").
- ``final_std``: standard deviation within a run over its last 20 % of episodes ("a large
  continuous variation").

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
two per group). A comparison that needs a line the grid has not finished (``Study.missing``) has
no verdict yet: "pending" (runs not yet in data/: the grid has not finished).
``EQUIVALENCE_MARGIN`` (100 reward units, a tenth of R_goal) was fixed before any transfer run
existed. This module imports no torch: figure scripts and the claims report use it.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from shipcolav import identity, paths
from shipcolav.architecture import (
    CONFIGURATIONS,
    LAYERS,
    METHOD_LEVELS,
    METHODS,
    TRANSFER_LEVELS,
)
from shipcolav.cases import TARGET_CASES
from shipcolav.results import (
    CONFIG_FILE,
    FINAL_FRACTION,
    IncompleteRunError,
    Run,
    load_run,
    run_dir,
)

# --- The grid's configurations (names from shipcolav.architecture) -------------------------------
FINETUNE_LEVELS: tuple[str, ...] = METHOD_LEVELS["finetune"]
FEATURE_EXTRACTION_LEVELS: tuple[str, ...] = METHOD_LEVELS["feature_extraction"]

METHOD_LABELS = {"baseline": "baseline", "finetune": "finetuning",
                 "feature_extraction": "feature extraction"}
LEVEL_LABELS = {"0": "baseline", "1": "1 conv", "2": "2 conv", "3": "3 conv", "4": "4 conv",
                "4+2fc": "4 conv + 2 fc"}
"""The legends of Figs. 7-8 (= ``shipcolav.architecture.LEVEL_LABELS``)."""

ROLES = ("random", "copied_trained", "copied_frozen")
"""What a configuration does to one layer (Fig. 3): fresh random initialisation; copied from the
base network and trained on (finetuning); copied and frozen (feature extraction)."""


def layer_roles(method: str, level: str) -> dict[str, str]:
    """The role (one of ``ROLES``) of every layer of ``LAYERS`` in one configuration (Fig. 3).

    Args:
        method: one of ``METHODS``.
        level: "0" for the baseline, else a level of ``METHOD_LEVELS[method]``.
    """
    if method not in METHODS or level not in METHOD_LEVELS[method]:
        raise ValueError(f"no configuration ({method!r}, {level!r}); expected one of "
                         f"{CONFIGURATIONS}")
    copied = () if method == "baseline" else TRANSFER_LEVELS[level]
    role = "copied_frozen" if method == "feature_extraction" else "copied_trained"
    return {layer: (role if layer in copied else "random") for layer in LAYERS}


def label(method: str, level: str) -> str:
    """Human name of a configuration: "baseline", "finetuning 3 conv", ..."""
    return "baseline" if method == "baseline" else f"{METHOD_LABELS[method]} {LEVEL_LABELS[level]}"


# --- Smoothing for plots --------------------------------------------------------------------------

SMOOTHING_WINDOW = 10
"""Episodes in the trailing moving average of Figs. 7-8 (our choice; capped at the curve length).
The paper does not say whether or how its curves were smoothed."""


def smooth(curves: np.ndarray, window: int = SMOOTHING_WINDOW) -> np.ndarray:
    """Trailing moving average along the last axis.

    Args:
        curves: shape ``(..., n_episodes)``.
        window: episodes averaged; point e is the mean of episodes max(0, e - window + 1) ... e,
            so the first points average fewer episodes (no padding, no look-ahead).

    Returns:
        Same shape as ``curves``.
    """
    curves = np.asarray(curves, dtype=float)
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    n = curves.shape[-1]
    cumsum = np.cumsum(curves, axis=-1)
    shifted = np.zeros_like(cumsum)
    w = min(window, n)
    shifted[..., w:] = cumsum[..., :n - w]
    counts = np.minimum(np.arange(1, n + 1), w)
    return (cumsum - shifted) / counts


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


def final_mean(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Mean reward of each seed over its last ``fraction`` of episodes (ceil, at least one).

    Args:
        curves: shape ``(n_seeds, n_episodes)``.

    Returns:
        Shape ``(n_seeds,)``.
    """
    curves = _as_curves(curves)
    return curves[:, -_window(curves.shape[1], fraction):].mean(axis=1)


def initial_mean(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Mean reward of each seed over its first ``fraction`` of episodes (ceil, at least one).

    Args:
        curves: shape ``(n_seeds, n_episodes)``.

    Returns:
        Shape ``(n_seeds,)``.
    """
    curves = _as_curves(curves)
    return curves[:, :_window(curves.shape[1], fraction)].mean(axis=1)


def auc(curves: np.ndarray) -> np.ndarray:
    """Normalised area under each seed's curve: its mean reward over all episodes.

    Args:
        curves: shape ``(n_seeds, n_episodes)``.

    Returns:
        Shape ``(n_seeds,)``.
    """
    return _as_curves(curves).mean(axis=1)


def final_std(curves: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Standard deviation (ddof 0) of each seed's rewards over its last ``fraction`` of episodes:
    how much a run still fluctuates from episode to episode at the end.

    Args:
        curves: shape ``(n_seeds, n_episodes)``.

    Returns:
        Shape ``(n_seeds,)``.
    """
    curves = _as_curves(curves)
    return curves[:, -_window(curves.shape[1], fraction):].std(axis=1)


EARLY_WINDOW = (0.1, 0.3)
"""``early_mean``'s window, as fractions of the episodes: the start of learning, not of the run.
Measured on the reference: every case-1 run takes its first gradient step (decision 300) by
episode 37 of 400 (9.25 %), so episodes 40-120 are the first fifth of the run after learning
started (claims version 2, 5.1.2-g)."""


def early_mean(curves: np.ndarray, window: tuple[float, float] = EARLY_WINDOW) -> np.ndarray:
    """Mean reward of each seed over episodes ``[window[0] * n, window[1] * n)`` (at least one).

    Args:
        curves: shape ``(n_seeds, n_episodes)``.

    Returns:
        Shape ``(n_seeds,)``.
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

VERDICTS = ("reproduced", "not reproduced", "inconclusive", "pending")
"""Every verdict a comparison or claim can get; "pending": runs not yet in data/: the grid has not
finished (a line it needs is in ``Study.missing``), so it was not measured."""
PENDING = "pending"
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
    """A claim of several comparisons: pending if any is (its runs are not all in data/ yet,
    whatever the others say), else reproduced if all are, not reproduced if any is not, else
    inconclusive."""
    verdicts = list(verdicts)
    if not verdicts:
        raise ValueError("a claim needs at least one comparison")
    if PENDING in verdicts:
        return PENDING
    if all(v == "reproduced" for v in verdicts):
        return "reproduced"
    if any(v == "not reproduced" for v in verdicts):
        return "not reproduced"
    return "inconclusive"


# --- The grid and its runs ------------------------------------------------------------------------

GRID_FILE = "grid.json"
"""``data/grid.json``, the summary ``shipcolav.grid.run_grid`` writes: its ``"profile"`` holds the
profile's ``name``, ``seeds`` (a count: seeds 0 ... seeds - 1) and ``episodes``."""

IDENTITY_FIELDS = ("case", "method", "level", "seed", "checkpoint", "base_config_hash",
                   "episodes")
"""config.json fields that may differ between runs of one grid (episodes is checked on its own);
every other field, the hyperparameters, must be the same in every run."""


class StudyDataError(ValueError):
    """The stored runs cannot be used as they are; the message names every offending run."""


@dataclass(frozen=True)
class Grid:
    """What the study expects: profile name (None if unrecorded), seeds, episodes per run."""

    profile: str | None
    seeds: tuple[int, ...]
    episodes: int
    source: str


@dataclass(frozen=True)
class Study:
    """Every curve of a loaded, checked study."""

    grid: Grid
    curves: Mapping[tuple[str, str, str], np.ndarray]
    """(case, method, level) -> rewards, shape (n_seeds, n_episodes), seeds in ``grid.seeds``
    order."""
    runs: Mapping[tuple[str, str, str], tuple[Run, ...]]
    base: Mapping[str, Any]
    """data/base/config.json."""
    ignored: tuple[str, ...] = ()
    """Run directories of seeds outside the grid, left out."""
    missing: Mapping[tuple[str, str, str], tuple[str, ...]] = field(default_factory=dict)
    """Only with ``load_study(partial=True)``: (case, method, level) -> the runs that line lacks,
    each as ``"{case}/{method}/layers={level}/seed={seed} ({why})"``. Such a line is in neither
    ``curves`` nor ``runs``."""

    def rewards(self, case: str, method: str, level: str) -> np.ndarray:
        """Rewards of one configuration, shape ``(n_seeds, n_episodes)``.

        Raises:
            StudyDataError: the line is in ``missing`` (the grid has not finished it).
        """
        key = (case, method, level)
        if key in self.missing:
            raise StudyDataError(f"{case}/{method}/layers={level} is not complete: "
                                 + "; ".join(self.missing[key]))
        return self.curves[key]

    @property
    def lines(self) -> tuple[tuple[str, str, str], ...]:
        """Every line loaded or asked for, complete or not."""
        return tuple(self.curves) + tuple(k for k in self.missing if k not in self.curves)

    @property
    def complete(self) -> bool:
        """Whether every line asked for is complete."""
        return not self.missing

    def runs_present(self, case: str, method: str, level: str) -> int:
        """How many of the grid's seeds of one line are finished runs in data/."""
        key = (case, method, level)
        if key in self.missing:
            return len(self.grid.seeds) - len(self.missing[key])
        return len(self.grid.seeds) if key in self.curves else 0

    @property
    def n_runs(self) -> int:
        """Finished runs of the grid found for every line asked for (incomplete lines
        included)."""
        return sum(self.runs_present(*key) for key in self.lines)

    @property
    def n_runs_expected(self) -> int:
        """Runs the grid has for the lines asked for: lines x seeds."""
        return len(self.lines) * len(self.grid.seeds)


def _seed_dirs(runs_root: Path, case: str, method: str, level: str) -> dict[int, Path]:
    parent = runs_root / case / method / f"layers={level}"
    found = {}
    if parent.is_dir():
        for child in parent.iterdir():
            if child.is_dir() and child.name.startswith("seed="):
                try:
                    found[int(child.name[len("seed="):])] = child
                except ValueError:
                    continue
    return found


def _read_config(path: Path) -> dict[str, Any] | None:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return None


def read_grid(data_root: str | os.PathLike = paths.DATA,
              cases: Sequence[str] = TARGET_CASES) -> Grid:
    """The grid the study expects: from ``data/grid.json`` if present, else inferred.

    Inference: seeds 0 ... the largest seed directory found under any configuration of ``cases``,
    episodes the value most of those runs' config.json give.

    Raises:
        StudyDataError: grid.json unreadable, or no run to infer from.
    """
    data_root = Path(data_root)
    manifest = data_root / GRID_FILE
    if manifest.exists():
        spec = _read_config(manifest)
        try:
            profile = spec["profile"]
            return Grid(profile.get("name"), tuple(range(int(profile["seeds"]))),
                        int(profile["episodes"]), str(manifest))
        except (AttributeError, KeyError, TypeError, ValueError):
            raise StudyDataError(
                f"{manifest} is unreadable or names no profile seeds and episodes"
            ) from None
    runs_root = data_root / "runs"
    seeds: set[int] = set()
    episodes: Counter[int] = Counter()
    for case in cases:
        for method, level in CONFIGURATIONS:
            for seed, directory in _seed_dirs(runs_root, case, method, level).items():
                seeds.add(seed)
                config = _read_config(directory / CONFIG_FILE)
                value = ((config or {}).get("config") or {}).get("episodes")
                if isinstance(value, int):
                    episodes[value] += 1
    if not seeds or not episodes:
        raise StudyDataError(
            f"no runs under {runs_root} for {', '.join(cases)}: run the grid first "
            "(python -m shipcolav grid)"
        )
    # Ties go to the larger episode count, so a short run is the one reported.
    common = max(episodes.items(), key=lambda item: (item[1], item[0]))[0]
    return Grid(None, tuple(range(max(seeds) + 1)), common,
                f"inferred from the runs under {runs_root}")


def _hyperparameters(run: Run) -> dict[str, Any]:
    # A field added after the reference runs counts as absent at its reference value, as in the
    # configuration hash (identity.HASH_OMITTED_AT).
    return {k: v for k, v in run.config.items() if k not in IDENTITY_FIELDS
            and not (k in identity.HASH_OMITTED_AT and v == identity.HASH_OMITTED_AT[k])}


def run_label(case: str, method: str, level: str, seed: int) -> str:
    """A run's name relative to data/runs: ``"{case}/{method}/layers={level}/seed={seed}"``."""
    return f"{case}/{method}/layers={level}/seed={seed}"


def base_config_file(data_root: str | os.PathLike) -> Path:
    """config.json of the base network the transfer runs under ``data_root`` started from: the
    grid's own ``{data_root}/base/`` if it has one, else the checkpoint ``grid.json`` names (a
    quick or smoke profile transfers from the committed data/base/model.pt)."""
    data_root = Path(data_root)
    own = data_root / "base" / CONFIG_FILE
    manifest = data_root / "grid.json"
    if not own.is_file() and manifest.is_file():
        try:
            checkpoint = json.loads(manifest.read_text(encoding="utf-8")).get("base_checkpoint")
        except (json.JSONDecodeError, UnicodeDecodeError):
            checkpoint = None
        if checkpoint:
            return Path(checkpoint).parent / CONFIG_FILE
    return own


def load_study(data_root: str | os.PathLike = paths.DATA,
               cases: Sequence[str] = TARGET_CASES,
               configurations: Sequence[tuple[str, str]] = CONFIGURATIONS,
               grid: Grid | None = None, partial: bool = False,
               base_config_path: str | os.PathLike | None = None) -> Study:
    """Load and check every run of ``configurations`` in ``cases`` (see the module docstring).

    Args:
        data_root: the ``data/`` folder (``runs/``, ``base/``, optionally ``grid.json``).
        cases: target cases to load.
        configurations: (method, level) pairs to load.
        grid: the expected grid; None reads ``read_grid(data_root)``.
        partial: False: a missing or unfinished run is an error. True: a line lacking any seed
            (not started, not finished, unreadable) is left out whole and listed in
            ``Study.missing``; the lines complete over every seed are loaded.
        base_config_path: config.json of the base network the transfers started from (None:
            ``base_config_file(data_root)``).

    Raises:
        StudyDataError: listing every missing, incomplete, short or foreign run (with
            ``partial``: every short or foreign run, of complete and incomplete lines alike).
    """
    data_root = Path(data_root)
    runs_root = data_root / "runs"
    if grid is None:
        grid = read_grid(data_root)
    problems: list[str] = []
    base_config_path = (base_config_file(data_root) if base_config_path is None
                        else Path(base_config_path))
    base = _read_config(base_config_path)
    if base is None or "config_hash" not in base:
        problems.append(f"{base_config_path} is missing or unreadable: no base network to check "
                        "the transfer runs against")
        base = {}
    runs: dict[tuple[str, str, str], tuple[Run, ...]] = {}
    missing: dict[tuple[str, str, str], tuple[str, ...]] = {}
    ignored: list[str] = []
    for case in cases:
        for method, level in configurations:
            if (method, level) not in CONFIGURATIONS:
                raise ValueError(f"unknown configuration ({method!r}, {level!r})")
            present = _seed_dirs(runs_root, case, method, level)
            ignored += [str(present[s]) for s in sorted(set(present) - set(grid.seeds))]
            loaded, lacking = [], []
            for seed in grid.seeds:
                directory = run_dir(data_root, case, method, level, seed)
                name = run_label(case, method, level, seed)
                if not directory.is_dir():
                    lacking.append(f"{name} (not started)")
                    if not partial:
                        problems.append(f"{directory}: missing (seed {seed} of the grid)")
                    continue
                try:
                    run = load_run(directory)
                except IncompleteRunError as exc:
                    why = str(exc).removeprefix(f"{directory}: ").removeprefix(f"{directory}/")
                    lacking.append(f"{name} ({why})")
                    if not partial:
                        problems.append(str(exc))
                    continue
                if len(run.curve["reward"]) != grid.episodes:
                    problems.append(f"{directory}: {len(run.curve['reward'])} episodes, the grid "
                                    f"({grid.source}) expects {grid.episodes}")
                    continue
                loaded.append(run)
            problems += _hash_problems(case, method, level, loaded, grid, base)
            if lacking:
                missing[(case, method, level)] = tuple(lacking)
            runs[(case, method, level)] = tuple(loaded)
    # Every finished run is checked, those of incomplete lines too: a foreign run is an error.
    problems += _hyperparameter_problems([r for group in runs.values() for r in group])
    if problems:
        shown = problems[:60]
        more = f"\n  ... and {len(problems) - len(shown)} more" if problems[60:] else ""
        raise StudyDataError(
            f"{len(problems)} problem(s) with the stored runs; nothing was averaged:\n  "
            + "\n  ".join(shown) + more
        )
    runs = {key: group for key, group in runs.items() if key not in missing}
    curves = {key: np.stack([r.curve["reward"] for r in group]) for key, group in runs.items()}
    return Study(grid, curves, runs, base, tuple(ignored), missing)


def base_runs_present(data_root: str | os.PathLike = paths.DATA, grid: Grid | None = None) -> int:
    """How many of the grid's base-case runs (``runs/base/baseline/layers=0/seed=*``, one per
    seed of the grid) are finished runs in ``data_root``."""
    grid = read_grid(data_root) if grid is None else grid
    count = 0
    for seed in grid.seeds:
        try:
            load_run(run_dir(data_root, "base", "baseline", "0", seed))
        except IncompleteRunError:
            continue
        count += 1
    return count


def _hash_problems(case: str, method: str, level: str, loaded: list[Run], grid: Grid,
                   base: Mapping[str, Any]) -> list[str]:
    problems = []
    hashes = Counter(r.config_hash for r in loaded)
    if len(hashes) > 1:
        common = hashes.most_common(1)[0][0]
        problems += [f"{r.path}: config_hash {r.config_hash}, the other seeds of "
                     f"{case}/{method}/layers={level} have {common}"
                     for r in loaded if r.config_hash != common]
    for r in loaded:
        if method != "baseline" and base.get("config_hash") is not None:
            used = r.config.get("base_config_hash")
            if used != base["config_hash"]:
                problems.append(f"{r.path}: transferred from a base with config_hash {used}, "
                                f"data/base has {base['config_hash']}")
    return problems


def _hyperparameter_problems(runs: list[Run]) -> list[str]:
    if not runs:
        return []
    keys = [json.dumps(_hyperparameters(r), sort_keys=True) for r in runs]
    common_key = Counter(keys).most_common(1)[0][0]
    common = json.loads(common_key)
    problems = []
    for run, key in zip(runs, keys, strict=True):
        if key != common_key:
            mine = _hyperparameters(run)
            fields = sorted(k for k in set(mine) | set(common) if mine.get(k) != common.get(k))
            diffs = ", ".join(f"{k}={mine.get(k)!r} (grid: {common.get(k)!r})" for k in fields)
            problems.append(f"{run.path}: hyperparameters differ from the rest of the grid: "
                            f"{diffs}")
    return problems


GREEDY_FILE = "greedy.json"
"""= ``shipcolav.grid.GREEDY_FILE``: one greedy episode of a run's final network (Fig. 4)."""


@dataclass(frozen=True)
class Greedy:
    """A stored greedy rollout: positions (x north, y east) [m] at the start and after every
    decision."""

    outcome: str | None
    episode_return: float
    own_path: np.ndarray
    """Shape (n_points, 2)."""
    target_paths: tuple[np.ndarray, ...]
    """One array of shape (n_points, 2) per target ship."""


def read_greedy(path: str | os.PathLike) -> Greedy:
    """Read a run's greedy.json (``{"outcome", "return", "own_path", "target_paths"}``).

    Raises:
        StudyDataError: the file is missing or lacks those fields (naming it).
    """
    path = Path(path)
    data = _read_config(path)
    if data is None:
        raise StudyDataError(f"{path} is missing or unreadable (the grid writes it after "
                             "training each run)")
    try:
        own = np.asarray(data["own_path"], dtype=float).reshape(-1, 2)
        targets = tuple(np.asarray(t, dtype=float).reshape(-1, 2) for t in data["target_paths"])
        return Greedy(data.get("outcome"), float(data["return"]), own, targets)
    except (KeyError, TypeError, ValueError):
        raise StudyDataError(f"{path} lacks own_path, target_paths or return") from None


def freeze_commit(base: Mapping[str, Any], data_root: str | os.PathLike | None = None) -> str:
    """The freeze commit (SPEC): ``{data_root}/base/FREEZE.json``'s where one is recorded (the
    paper's results hold one), else the commit the base network's config.json names."""
    freeze = base_config_file(data_root or paths.DATA).parent / "FREEZE.json"
    if freeze.is_file():
        recorded = json.loads(freeze.read_text(encoding="utf-8")).get("freeze_commit")
        if recorded:
            trained = base.get("git_commit")
            return recorded if not trained else f"{recorded} (base trained at {trained[:7]})"
    commit = base.get("git_commit")
    if not commit:
        return "not recorded"
    return f"{commit}{' (with uncommitted changes)' if base.get('git_dirty') else ''}"


def load_reading(name: str, partial: bool = False,
                 reference_root: str | os.PathLike | None = None) -> Study:
    """The study as reading ``name`` sees it (``shipcolav.readings``): the reading's own runs
    under ``data/readings/{name}/`` for the cases it retrains, and the reference's runs for the
    cases it cannot change (reused, not retrained). ``reference`` is ``load_study(data/)``.

    Raises:
        ValueError: an unknown reading (naming the known ones).
        StudyDataError: as ``load_study``, for either part.
    """
    from shipcolav import readings

    reference = Path(reference_root) if reference_root is not None else paths.PAPER_DATA
    definition = readings.get_reading(name)
    if definition is None:
        return load_study(reference, partial=partial)
    root = reference / "readings" / name
    kept_base = reference / "base" / CONFIG_FILE if definition.base == "reference" else None
    own = load_study(root, cases=definition.cases, partial=partial, base_config_path=kept_base,
                     grid=None if (root / GRID_FILE).exists() else read_grid(reference))
    reused = tuple(c for c in TARGET_CASES if c not in definition.cases)
    if not reused:
        return own
    kept = load_study(reference, cases=reused, grid=own.grid, partial=partial)
    return Study(own.grid, {**kept.curves, **own.curves}, {**kept.runs, **own.runs}, own.base,
                 own.ignored + kept.ignored, {**kept.missing, **own.missing})
