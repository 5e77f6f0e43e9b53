"""The statistics and the verdict rule (``shipcolav.analysis.study_statistics``) on arrays small
enough to check by hand: per-seed statistics of a 2-seed x 5-episode matrix, smoothing, Welch
contrasts, the TOST equivalence and non-superiority verdicts (worked with one degree of freedom,
where the t distribution is Cauchy: cdf(t) = 1/2 + atan(t) / pi), Spearman trends and the
combination of a claim's checks. No file is read and no run is loaded."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from shipcolav.analysis.study_statistics import (
    DIFFERENCE_RELATIONS,
    EARLY_WINDOW,
    EQUIVALENCE_MARGIN,
    auc,
    ci_level,
    combine,
    compare,
    early_mean,
    final_mean,
    final_std,
    initial_mean,
    p_value,
    trend,
    verdict,
    welch_contrast,
)
from shipcolav.report.plotting import smooth

CURVES = np.array([[1.0, 2.0, 3.0, 4.0, 5.0],
                   [10.0, 20.0, 30.0, 40.0, 50.0]])  # 2 seeds x 5 episodes


# --- Per-seed statistics --------------------------------------------------------------------------


def test_final_mean_averages_the_last_fifth_of_each_seed():
    assert final_mean(CURVES).tolist() == [5.0, 50.0]  # ceil(0.2 * 5) = 1 episode
    assert final_mean(CURVES, fraction=0.4).tolist() == [4.5, 45.0]  # last 2
    assert final_mean(CURVES, fraction=0.3).tolist() == [4.5, 45.0]  # ceil(1.5) = 2
    assert final_mean(np.arange(10.0).reshape(1, 10)).tolist() == [8.5]  # episodes 8, 9


def test_initial_mean_auc_and_final_std():
    assert initial_mean(CURVES).tolist() == [1.0, 10.0]
    assert auc(CURVES).tolist() == [3.0, 30.0]  # (1+2+3+4+5)/5
    assert final_std(CURVES, fraction=0.4).tolist() == [0.5, 5.0]  # std of (4, 5)


def test_statistics_want_seeds_by_episodes():
    with pytest.raises(ValueError, match="n_seeds, n_episodes"):
        auc(np.arange(5.0))
    with pytest.raises(ValueError, match="fraction"):
        final_mean(CURVES, fraction=0.0)


def test_smoothing_is_a_trailing_mean_without_padding():
    assert smooth(np.array([1.0, 2.0, 3.0, 4.0]), 2).tolist() == [1.0, 1.5, 2.5, 3.5]
    assert smooth(np.array([[3.0, 6.0, 9.0]]), 10).tolist() == [[3.0, 4.5, 6.0]]
    assert smooth(CURVES, 1).tolist() == CURVES.tolist()


# --- Comparisons ----------------------------------------------------------------------------------


def test_compare_is_welch_worked_by_hand():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 7.0])
    result = compare(a, b)
    # means 2 and 16/3; variances 1 and 7/3; se^2 = 1/3 + 7/9 = 10/9
    assert result.estimate == pytest.approx(2.0 - 16.0 / 3.0)
    assert result.se == pytest.approx(math.sqrt(10.0 / 9.0))
    # df = (10/9)^2 / ((1/3)^2 / 2 + (7/9)^2 / 2) = 100/29
    assert result.df == pytest.approx(100.0 / 29.0)
    reference = stats.ttest_ind(a, b, equal_var=False)
    assert result.p_two_sided() == pytest.approx(reference.pvalue)
    low, high = reference.confidence_interval(0.95)
    assert result.ci(0.95) == pytest.approx((low, high))


def test_a_gap_between_gaps_is_a_four_group_contrast():
    groups = [np.array([10.0, 12.0]), np.array([0.0, 2.0]), np.array([5.0, 5.0]),
              np.array([1.0, 3.0])]
    result = welch_contrast(groups, [1.0, -1.0, -1.0, 1.0])
    assert result.estimate == pytest.approx((11 - 1) - (5 - 2))  # 7
    # variances 2, 2, 0, 2 over n = 2: se^2 = 1 + 1 + 0 + 1 = 3; df = 9 / (3 * 1^2 / 1) = 3
    assert result.se == pytest.approx(math.sqrt(3.0))
    assert result.df == pytest.approx(3.0)


def test_one_seed_gives_no_variance_and_an_inconclusive_verdict():
    result = compare(np.array([5.0]), np.array([1.0, 2.0]))
    assert math.isnan(result.p_two_sided()) and math.isnan(result.ci()[0])
    for relation in DIFFERENCE_RELATIONS:
        assert verdict(result, relation) == "inconclusive"


@pytest.mark.parametrize(("a", "b", "relation", "expected"), [
    ([10, 11, 12], [0, 1, 2], "greater", "reproduced"),  # +10, se 0.82, p ~ 1e-4
    ([10, 11, 12], [0, 1, 2], "less", "not reproduced"),
    ([0, 1, 2], [0, 1, 3], "greater", "inconclusive"),  # p ~ 0.8
    ([0, 1, 2], [10, 11, 12], "less", "reproduced"),
    ([0, 10, 20], [5, 10, 15], "equivalent", "reproduced"),  # 90 % CI ~ [-21, 21] in +-100
    ([0, 300, 600], [0, 10, 20], "equivalent", "inconclusive"),  # CI spans the margin
    ([1000, 1001, 1002], [0, 1, 2], "equivalent", "not reproduced"),  # far beyond +100
    ([0, 10, 20], [5, 10, 15], "not_greater", "reproduced"),
    ([500, 501, 502], [0, 1, 2], "not_greater", "not reproduced"),
    ([60, 130, 200], [0, 10, 20], "not_greater", "inconclusive"),  # +120: above the margin,
])  # but not significantly
def test_the_verdict_follows_the_rule_for_each_relation(a, b, relation, expected):
    result = compare(np.array(a, dtype=float), np.array(b, dtype=float))
    assert verdict(result, relation) == expected


def test_trend_is_spearman_of_level_against_the_seeds():
    samples = [np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])]
    result = trend(samples)
    reference = stats.spearmanr([0, 0, 1, 1, 2, 2], [1, 2, 3, 4, 5, 6])
    assert result.rho == pytest.approx(reference.statistic) and result.rho > 0.9
    # Exact for 6 samples: of the 720 orderings, the 2 x 2 x 2 that keep each level's pair
    # together in order of level reach this rho, and as many reach -rho: p = 16 / 720.
    assert result.p_value == pytest.approx(16 / 720)
    assert verdict(result, "increasing") == "reproduced"
    assert verdict(result, "decreasing") == "not reproduced"
    flat_trend = trend([np.array([1.0, 2.0])] * 3)
    assert verdict(flat_trend, "increasing") == "inconclusive"


def test_large_trends_use_spearmans_approximation_and_one_seed_decides_nothing():
    rng = np.random.default_rng(0)
    samples = [level + rng.standard_normal(5) for level in range(4)]  # 20 samples
    reference = stats.spearmanr(np.repeat(np.arange(4), 5), np.concatenate(samples))
    assert trend(samples).p_value == pytest.approx(reference.pvalue)
    one_seed = trend([np.array([float(v)]) for v in range(5)])  # perfectly monotone
    assert math.isnan(one_seed.p_value)
    assert verdict(one_seed, "increasing") == "inconclusive"


def test_a_claim_is_reproduced_only_when_every_check_is_and_not_reproduced_outranks_inconclusive():
    assert combine(["reproduced", "reproduced"]) == "reproduced"
    assert combine(["reproduced", "inconclusive"]) == "inconclusive"
    assert combine(["reproduced", "not reproduced", "inconclusive"]) == "not reproduced"


def test_early_mean_averages_episodes_ten_to_thirty_percent():
    assert EARLY_WINDOW == (0.1, 0.3)
    assert early_mean(np.arange(10.0).reshape(1, 10)).tolist() == [1.5]  # episodes 1 and 2
    assert early_mean(CURVES).tolist() == [1.0, 10.0]  # 5 episodes: episode 0, at least one


def test_statistics_map_seeds_by_episodes_to_one_value_per_seed():
    curves = np.ones((3, 7))
    for statistic in (auc, final_mean, initial_mean, final_std, early_mean):
        assert statistic(curves).shape == (3,)
    assert smooth(curves).shape == (3, 7)


# --- The verdict rule, worked by hand ------------------------------------------------------------

# a = (0, 2), b = (1, 1): a - b = 0; s_a^2 = 2, s_b^2 = 0, so se^2 = 2 / 2 + 0 = 1 and
# df = 1^2 / (1^2 / 1) = 1: the t distribution with one degree of freedom,
# cdf(t) = 1/2 + atan(t) / pi.
A, B = np.array([0.0, 2.0]), np.array([1.0, 1.0])


def cauchy_cdf(t: float) -> float:
    return 0.5 + math.atan(t) / math.pi


def test_a_one_degree_of_freedom_contrast_by_hand():
    result = compare(A, B)
    assert (result.estimate, result.se, result.df) == (0.0, 1.0, 1.0)
    # 90 % CI: +-t_0.95(1) = +-tan(0.45 pi) = +-6.3138
    low, high = result.ci(0.90)
    assert high == pytest.approx(math.tan(0.45 * math.pi)) and low == pytest.approx(-high)
    assert result.p_less(10.0) == pytest.approx(cauchy_cdf(-10.0))  # 0.0317


def test_equivalence_is_two_one_sided_tests_within_the_margin():
    result = compare(A, B)
    # Margin 10: both one-sided p = cdf(-10) = 0.0317 < 0.05 (the 90 % CI, +-6.31, is inside).
    assert p_value(result, "equivalent", margin=10.0) == pytest.approx(cauchy_cdf(-10.0))
    assert verdict(result, "equivalent", margin=10.0) == "reproduced"
    # Margin 5: p = cdf(-5) = 0.0628 > 0.05 (the CI reaches beyond +-5): not shown either way.
    assert p_value(result, "equivalent", margin=5.0) == pytest.approx(cauchy_cdf(-5.0))
    assert verdict(result, "equivalent", margin=5.0) == "inconclusive"
    # a - b = 200 with the same se: p(a - b <= +100) = cdf(-100) = 0.0032: beyond the margin.
    far = compare(A + 200.0, B)
    assert far.p_greater(100.0) == pytest.approx(cauchy_cdf(-100.0))
    assert verdict(far, "equivalent", margin=100.0) == "not reproduced"
    assert ci_level("equivalent") == 0.90


def test_not_greater_is_one_sided_against_the_upper_margin():
    result = compare(A, B)
    assert p_value(result, "not_greater", margin=10.0) == pytest.approx(cauchy_cdf(-10.0))
    assert verdict(result, "not_greater", margin=10.0) == "reproduced"
    assert verdict(result, "not_greater", margin=5.0) == "inconclusive"
    assert verdict(compare(A + 200.0, B), "not_greater", margin=100.0) == "not reproduced"
    assert ci_level("not_greater") == 0.90 and ci_level("greater") == 0.95


def test_greater_and_less_use_the_two_sided_welch_p():
    result = compare(A + 20.0, B)  # a - b = 20, se 1, df 1: p = 2 cdf(-20) = 0.0318
    assert p_value(result, "greater") == pytest.approx(2 * cauchy_cdf(-20.0))
    assert verdict(result, "greater") == "reproduced"
    assert verdict(result, "less") == "not reproduced"
    assert verdict(compare(A + 5.0, B), "greater") == "inconclusive"  # p = 2 cdf(-5) = 0.126


def test_no_spread_decides_by_the_sign_alone():
    result = compare(np.array([5.0, 5.0]), np.array([3.0, 3.0]))
    assert (result.estimate, result.se, result.df) == (2.0, 0.0, 2.0)
    assert result.p_two_sided() == 0.0 and result.ci() == (2.0, 2.0)
    assert verdict(result, "greater") == "reproduced"
    assert verdict(result, "equivalent", margin=EQUIVALENCE_MARGIN) == "reproduced"


def test_spearman_rho_of_three_levels_by_hand():
    # Level ranks (1.5, 1.5, 3.5, 3.5, 5.5, 5.5) and sample ranks 1 ... 6, centred:
    # (-2, -2, 0, 0, 2, 2) . (-2.5, -1.5, -0.5, 0.5, 1.5, 2.5) = 16; rho = 16 / sqrt(16 * 17.5).
    rising = [np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])]
    assert trend(rising).rho == pytest.approx(16 / math.sqrt(280))
    falling = trend(rising[::-1])
    assert falling.rho == pytest.approx(-16 / math.sqrt(280))
    assert falling.means == (5.5, 3.5, 1.5) and falling.n == 6
    assert verdict(falling, "decreasing") == "reproduced"
    assert verdict(falling, "increasing") == "not reproduced"
