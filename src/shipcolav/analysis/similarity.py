"""Case-pair similarity against what transfers: does it predict the gains, as §5.2 says?

The paper explains every result of §5 by "case-pair similarity" (cases 1 and 2 similar to the
base case, case 3 less, case 4 least, §5.1-5.2) and by which layers carry "general" or "specific"
features, but never measures either. ``shipcolav.analysis.similarity_measures`` holds the measures
(the base network against each case's from-scratch baselines, behavioural and per layer, read from
``data/similarity/measures.json``); ``similarity_gain`` here sets them against the transfer gains
of the stored runs (``shipcolav.analysis.robustness.gains``) and tests §5.2's "deeper layers
transfer well when similarity is high and badly when it is low" (``DEEP_LEVELS``; rule in its
docstring). ``baseline_level`` is the room a transfer can gain in. Numpy only, so figure scripts may
use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from shipcolav import architecture
from shipcolav.analysis import load, robustness, study_statistics
from shipcolav.analysis.estimates import Estimate
from shipcolav.analysis.similarity_measures import (
    MEASURE_LAYERS,
    Measures,
    compared_seeds,
    layer_cka,
    normalised,
    spearman,
)
from shipcolav.sim.cases import TARGET_CASES

TRANSFERRED_LAYER: dict[str, str] = {"1": "conv1", "2": "conv2", "3": "conv3", "4": "conv4",
                                     "4+2fc": "head"}
"""The deepest layer a transfer level copies: the representation it hands to the layers trained
in the target case, so the similarity that should matter for it."""

DEEP_LEVELS: dict[str, tuple[str, ...]] = {"finetune": ("3", "4", "4+2fc"),
                                           "feature_extraction": ("3", "4")}
SHALLOW_LEVELS: dict[str, tuple[str, ...]] = {"finetune": ("1", "2"),
                                              "feature_extraction": ("1", "2")}
"""§5's "deeper layers" are the 3rd and 4th conv layers and the whole network (§5.1.1, §5.2.1-2:
"the third layer is relatively close to the output, which can be considered a relatively
high-level layer"); the 1st and 2nd carry the "general features"."""

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
"""Our choice: resamples and seed of every bootstrap interval here (fixed, so the report is
reproducible to the digit)."""


def baseline_level(m: Measures | None, loaded: load.Study, case: str,
                   reference: tuple[float, float] | None = None) -> float:
    """The case's baselines' mean normalised AUC (``normalised``): how far learning from scratch
    gets in the case within the runs, the room a transfer can gain in. ``reference``: the
    (random, scripted) returns that normalise it, in place of ``m``'s (a study with measures of
    its own, ``shipcolav.analysis.imazu_similarity``)."""
    if reference is None:
        reference = (m.cases[case].random_return, m.cases[case].scripted_return)
    auc = study_statistics.auc(loaded.rewards(case, "baseline", "0"))
    return float(normalised(auc, *reference).mean())


# --- Similarity against gain --------------------------------------------------------------------


@dataclass(frozen=True)
class GainPoint:
    """One transfer line: its gain over the baseline and the similarity of its transferred layer."""

    gain: robustness.Gain
    similarity: float
    """Mean CKA(base, baseline seed) over ``compared_seeds``, at ``TRANSFERRED_LAYER[level]``."""


@dataclass(frozen=True)
class SimilarityGain:
    """``similarity_gain``'s result: the points, rho per level, the deep-level summary."""

    points: tuple[GainPoint, ...]
    rho: Mapping[tuple[str, str], Estimate]
    """Spearman's rho over the cases between similarity and gain, per transfer line (method,
    level) in ``architecture.CONFIGURATIONS`` order, with its bootstrap interval
    (``Estimate.n``: cases)."""
    deep: Estimate
    """Mean of rho over ``DEEP_LEVELS`` of both methods, with its bootstrap interval
    (``Estimate.n``: lines averaged)."""
    shallow: Estimate
    """The same over ``SHALLOW_LEVELS``."""
    deep_minus_shallow: Estimate
    missing: tuple[str, ...]
    """Lines with no gain (runs not in data/) and seeds with no network, left out."""

    @property
    def verdict(self) -> str:
        """The verdict on §5.2 (``similarity_gain``): ``deep``'s."""
        return self.deep.verdict


def similarity_gain(m: Measures, loaded: load.Study, reps: int = BOOTSTRAP_REPS,
                    seed: int = BOOTSTRAP_SEED) -> SimilarityGain:
    """Gain against similarity over the four cases, per transfer line, and the verdict on §5.2.

    For each transfer line (case, method, level): gain = mean AUC of its seeds less that of the
    case's baseline seeds (``robustness.gains``, Welch 95 % CI); similarity = mean over the case's
    compared baseline seeds (``compared_seeds``) of CKA(base, baseline) at the level's deepest
    transferred layer. Per (method, level), Spearman's rho over the cases between the two. The
    §5.2 statement "deeper layers transfer well when similarity is high and badly when it is low"
    predicts rho > 0 at the deep levels (``DEEP_LEVELS``). Its test: the mean rho over the deep
    lines of both methods, with a bootstrap interval (``reps`` resamples of the seeds: each line's
    transfer seeds, and each case's baseline seeds, jointly for the baseline's AUC and its
    network's CKA, since they are one run; a drawn seed without a compared network adds to the AUC
    only). **supported** when the 95 % interval lies above 0, **contradicted** when below, else
    **not decided by the data** (``estimates.verdict``). The interval covers seed noise, not the
    choice of the four cases: with four cases one rho takes only the values -1, -0.8, ..., 1.

    Lines whose runs are not complete in ``loaded`` are left out and listed.
    """
    gains = {(g.case, g.method, g.level): g for g in robustness.gains(loaded)}
    missing = [f"{case}/{method}/layers={level} (runs not in data/)"
               for case in TARGET_CASES for method, level in architecture.CONFIGURATIONS
               if method != "baseline" and (case, method, level) not in gains]
    missing += [f"{run} (network not measured)" for run in m.missing_runs()]
    lines = [(method, level) for method, level in architecture.CONFIGURATIONS
             if method != "baseline"]
    rng = np.random.default_rng(seed)

    # Per-seed arrays over the grid's baseline seeds, so the bootstrap resamples seeds: a case's
    # baseline AUC over all of them (as the gains), its CKA over those compared (NaN elsewhere).
    base_auc: dict[str, np.ndarray] = {}
    cka: dict[str, dict[str, np.ndarray]] = {}
    for case in TARGET_CASES:
        compared = compared_seeds(m, case)
        if (case, "baseline", "0") not in loaded.curves or not compared:
            continue  # no baseline runs, or no baseline network compared: the case is left out
        base_auc[case] = study_statistics.auc(loaded.rewards(case, "baseline", "0"))
        cka[case] = {}
        for layer in MEASURE_LAYERS:
            per_seed = layer_cka(m, case, layer).per_seed
            cka[case][layer] = np.array([per_seed[s] if s in compared else math.nan
                                         for s in loaded.grid.seeds])
    line_auc = {(case, method, level): study_statistics.auc(loaded.rewards(case, method, level))
                for case, method, level in gains}

    points = []
    for case, method, level in gains:
        if case not in cka:
            continue
        mean_cka = float(np.nanmean(cka[case][TRANSFERRED_LAYER[level]]))
        points.append(GainPoint(gains[(case, method, level)], mean_cka))

    def rhos(draw: bool) -> dict[tuple[str, str], float]:
        base_pick = {c: (rng.integers(len(a), size=len(a)) if draw else np.arange(len(a)))
                     for c, a in base_auc.items()}
        out = {}
        for method, level in lines:
            xs, ys = [], []
            for case in TARGET_CASES:
                if (case, method, level) not in gains or case not in cka:
                    continue
                t = line_auc[(case, method, level)]
                t = t[rng.integers(len(t), size=len(t))] if draw else t
                pick = base_pick[case]
                drawn = cka[case][TRANSFERRED_LAYER[level]][pick]
                xs.append(drawn[np.isfinite(drawn)].mean() if np.isfinite(drawn).any()
                          else math.nan)
                ys.append(t.mean() - base_auc[case][pick].mean())
            x, y = np.array(xs), np.array(ys)
            out[(method, level)] = (spearman(x, y)
                                    if len(xs) >= 3 and np.isfinite(x).all() else math.nan)
        return out

    def summary(values: Mapping[tuple[str, str], float], which: Mapping[str, tuple[str, ...]]
                ) -> float:
        v = [values[(method, level)] for method, levels in which.items() for level in levels]
        v = [x for x in v if math.isfinite(x)]
        return float(np.mean(v)) if v else math.nan

    point = rhos(draw=False)
    draws = [rhos(draw=True) for _ in range(reps)]

    rho: dict[tuple[str, str], Estimate] = {}
    for method, level in lines:
        n = sum((case, method, level) in gains and case in cka for case in TARGET_CASES)
        rho[(method, level)] = Estimate.bootstrap(point[(method, level)],
                                                  [d[(method, level)] for d in draws], n)

    def band(fn: Any, n: int) -> Estimate:
        return Estimate.bootstrap(fn(point), [fn(d) for d in draws], n)

    def deep(d: Mapping[tuple[str, str], float]) -> float:
        return summary(d, DEEP_LEVELS)

    def shallow(d: Mapping[tuple[str, str], float]) -> float:
        return summary(d, SHALLOW_LEVELS)

    n_deep = sum(len(v) for v in DEEP_LEVELS.values())
    n_shallow = sum(len(v) for v in SHALLOW_LEVELS.values())
    return SimilarityGain(
        points=tuple(points), rho=rho, deep=band(deep, n_deep),
        shallow=band(shallow, n_shallow),
        deep_minus_shallow=band(lambda d: deep(d) - shallow(d), n_deep + n_shallow),
        missing=tuple(missing),
    )
