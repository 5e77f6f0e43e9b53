"""A statistic with its 95 % interval, and the verdict a registered hypothesis reads off it.

The similarity analyses report every number so: a mean over seeds with its t interval
(``Estimate.of``), a mean over every pair of seeds with their range (``Estimate.range_of``), a
rank correlation with the percentile interval of its resamples (``Estimate.bootstrap``, the one
percentile bootstrap interval of the four-case and the Imazu study). ``verdict`` is the one rule
both studies registered for an interval: **supported** when it lies above 0, **contradicted**
when below, else **not decided by the data**. Numpy and scipy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

SUPPORTED, CONTRADICTED, UNDECIDED = ("supported", "contradicted", "not decided by the data")


def verdict(low: float, high: float) -> str:
    """The registered rule on a 95 % interval: above 0 supported, below 0 contradicted, else
    (or undefined) not decided by the data."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return UNDECIDED
    if low > 0:
        return SUPPORTED
    if high < 0:
        return CONTRADICTED
    return UNDECIDED


NO_DEPENDENCE = "no depth-specific dependence"
SMALLER = "smaller than the bound"


def verdict_with_bound(low: float, high: float, low90: float, high90: float,
                       bound: float) -> str:
    """A registered rule with an equivalence bound (docs/record/population_study.md, (b)): the
    95 % interval's verdict (``verdict``) where it excludes 0, with "(smaller than the bound)"
    when the 90 % interval also lies inside +-``bound``; else ``NO_DEPENDENCE`` when the 90 %
    interval lies inside +-``bound`` (two one-sided 5 % tests); else not decided by the data."""
    inside = math.isfinite(low90) and math.isfinite(high90) and -bound < low90 and high90 < bound
    first = verdict(low, high)
    if first != UNDECIDED:
        return f"{first} ({SMALLER})" if inside else first
    return NO_DEPENDENCE if inside else UNDECIDED


@dataclass(frozen=True)
class Estimate:
    """A statistic and its interval over ``n`` values: ``kind`` "t", the 95 % t interval of a
    mean over independent values (seeds, disjoint pairs; NaN below two values); "range", the
    smallest and largest value, for values over every pair of seeds (not independent: a t
    interval would be too narrow); "bootstrap", the 95 % percentile interval of resamples."""

    value: float
    low: float
    high: float
    n: int
    kind: str = "t"

    @property
    def verdict(self) -> str:
        """``verdict`` on this interval."""
        return verdict(self.low, self.high)

    @classmethod
    def of(cls, values: Sequence[float]) -> Estimate:
        """The mean of the finite ``values`` ``(n,)`` and its 95 % t interval."""
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return cls(math.nan, math.nan, math.nan, 0)
        if v.size < 2:
            return cls(float(v.mean()), math.nan, math.nan, int(v.size))
        half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
        return cls(float(v.mean()), float(v.mean()) - half, float(v.mean()) + half, int(v.size))

    @classmethod
    def range_of(cls, values: Sequence[float]) -> Estimate:
        """The mean of the finite ``values`` ``(n,)`` and their smallest and largest."""
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return cls(math.nan, math.nan, math.nan, 0, "range")
        return cls(float(v.mean()), float(v.min()), float(v.max()), int(v.size), "range")

    @classmethod
    def bootstrap(cls, value: float, draws: Sequence[float], n: int) -> Estimate:
        """``value``, the statistic on the sample, over ``n`` values, with the 95 % percentile
        interval of its resamples ``draws`` ``(reps,)``; a draw where the statistic is undefined
        (NaN) is left out, and with none left the interval is NaN."""
        d = np.asarray(draws, dtype=float)
        d = d[np.isfinite(d)]
        if d.size == 0:
            return cls(value, math.nan, math.nan, n, "bootstrap")
        low, high = np.percentile(d, [2.5, 97.5])
        return cls(value, float(low), float(high), n, "bootstrap")
