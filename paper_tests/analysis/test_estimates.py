"""A statistic with its interval (``shipcolav.analysis.estimates``): the t interval, the range and
the percentile bootstrap interval on values small enough to work by hand, and the registered
verdict, which reads the interval only. Pure numpy; well under a second."""

from __future__ import annotations

import math

import pytest

from shipcolav.analysis.estimates import (
    CONTRADICTED,
    SUPPORTED,
    UNDECIDED,
    Estimate,
    verdict,
)


def test_the_rule_reads_only_the_interval():
    assert verdict(0.01, 0.5) == SUPPORTED
    assert verdict(-0.5, -0.01) == CONTRADICTED
    assert verdict(0.0, 0.5) == UNDECIDED  # touching 0 is not above
    assert verdict(math.nan, 0.5) == UNDECIDED
    assert Estimate(-3.0, 0.01, 0.5, 4).verdict == SUPPORTED  # the value plays no part


def test_the_t_interval_by_hand():
    # mean 2, sd 1, t(0.975, df 2) = 4.302653: half width 4.302653 / sqrt(3) = 2.484138
    e = Estimate.of([1.0, math.nan, 2.0, 3.0])
    assert (e.value, e.n, e.kind) == (2.0, 3, "t")
    assert (e.low, e.high) == pytest.approx((2.0 - 2.484138, 2.0 + 2.484138), abs=1e-6)
    one = Estimate.of([5.0])
    assert one.value == 5.0 and math.isnan(one.low) and math.isnan(one.high) and one.n == 1
    assert Estimate.of([]).n == 0 and math.isnan(Estimate.of([]).value)


def test_the_range_is_the_smallest_and_largest():
    e = Estimate.range_of([0.2, math.nan, 0.6, 0.4])
    assert (e.value, e.low, e.high, e.n, e.kind) == pytest.approx((0.4, 0.2, 0.6, 3, "range"))


def test_the_bootstrap_interval_is_the_percentiles_of_the_defined_draws():
    # draws 0..4 (one undefined, left out): percentile 2.5 lies at 0.025 * 4 = 0.1 of the way
    # from 0 to 1, 97.5 at 3.9; the value is the statistic on the sample, not the draws' mean
    e = Estimate.bootstrap(0.3, [math.nan, 4.0, 0.0, 3.0, 1.0, 2.0], n=4)
    assert (e.value, e.n, e.kind) == (0.3, 4, "bootstrap")
    assert (e.low, e.high) == pytest.approx((0.1, 3.9), abs=1e-12)
    assert e.verdict == SUPPORTED
    undefined = Estimate.bootstrap(0.3, [math.nan, math.nan], n=4)
    assert math.isnan(undefined.low) and math.isnan(undefined.high)
    assert undefined.verdict == UNDECIDED
    assert math.isnan(Estimate.bootstrap(math.nan, [], n=0).high)
