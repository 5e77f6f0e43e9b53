"""The study's statistics on matrices small enough to check by hand, the verdict rule, the
loader's refusals (missing seed, short run, foreign configuration) on tiny fake run folders, and
a partial grid (``partial=True``: incomplete lines left out whole, foreign runs still refused)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from _fake_study import flat, write_base, write_grid, write_run, write_study
from shipcolav import study
from shipcolav.study import StudyDataError

CURVES = np.array([[1.0, 2.0, 3.0, 4.0, 5.0],
                   [10.0, 20.0, 30.0, 40.0, 50.0]])  # 2 seeds x 5 episodes


# --- Per-seed statistics --------------------------------------------------------------------------


def test_final_mean_averages_the_last_fifth_of_each_seed():
    assert study.final_mean(CURVES).tolist() == [5.0, 50.0]  # ceil(0.2 * 5) = 1 episode
    assert study.final_mean(CURVES, fraction=0.4).tolist() == [4.5, 45.0]  # last 2
    assert study.final_mean(CURVES, fraction=0.3).tolist() == [4.5, 45.0]  # ceil(1.5) = 2
    assert study.final_mean(np.arange(10.0).reshape(1, 10)).tolist() == [8.5]  # episodes 8, 9


def test_initial_mean_auc_and_final_std():
    assert study.initial_mean(CURVES).tolist() == [1.0, 10.0]
    assert study.auc(CURVES).tolist() == [3.0, 30.0]  # (1+2+3+4+5)/5
    assert study.final_std(CURVES, fraction=0.4).tolist() == [0.5, 5.0]  # std of (4, 5)


def test_statistics_want_seeds_by_episodes():
    with pytest.raises(ValueError, match="n_seeds, n_episodes"):
        study.auc(np.arange(5.0))
    with pytest.raises(ValueError, match="fraction"):
        study.final_mean(CURVES, fraction=0.0)


def test_smoothing_is_a_trailing_mean_without_padding():
    assert study.smooth(np.array([1.0, 2.0, 3.0, 4.0]), 2).tolist() == [1.0, 1.5, 2.5, 3.5]
    assert study.smooth(np.array([[3.0, 6.0, 9.0]]), 10).tolist() == [[3.0, 4.5, 6.0]]
    assert study.smooth(CURVES, 1).tolist() == CURVES.tolist()


# --- Comparisons ----------------------------------------------------------------------------------


def test_compare_is_welch_worked_by_hand():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 7.0])
    result = study.compare(a, b)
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
    result = study.welch_contrast(groups, [1.0, -1.0, -1.0, 1.0])
    assert result.estimate == pytest.approx((11 - 1) - (5 - 2))  # 7
    # variances 2, 2, 0, 2 over n = 2: se^2 = 1 + 1 + 0 + 1 = 3; df = 9 / (3 * 1^2 / 1) = 3
    assert result.se == pytest.approx(math.sqrt(3.0))
    assert result.df == pytest.approx(3.0)


def test_one_seed_gives_no_variance_and_an_inconclusive_verdict():
    result = study.compare(np.array([5.0]), np.array([1.0, 2.0]))
    assert math.isnan(result.p_two_sided()) and math.isnan(result.ci()[0])
    for relation in study.DIFFERENCE_RELATIONS:
        assert study.verdict(result, relation) == "inconclusive"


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
def test_verdict_rule(a, b, relation, expected):
    result = study.compare(np.array(a, dtype=float), np.array(b, dtype=float))
    assert study.verdict(result, relation) == expected


def test_trend_is_spearman_of_level_against_the_seeds():
    samples = [np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])]
    result = study.trend(samples)
    reference = stats.spearmanr([0, 0, 1, 1, 2, 2], [1, 2, 3, 4, 5, 6])
    assert result.rho == pytest.approx(reference.statistic) and result.rho > 0.9
    # Exact for 6 samples: of the 720 orderings, the 2 x 2 x 2 that keep each level's pair
    # together in order of level reach this rho, and as many reach -rho: p = 16 / 720.
    assert result.p_value == pytest.approx(16 / 720)
    assert study.verdict(result, "increasing") == "reproduced"
    assert study.verdict(result, "decreasing") == "not reproduced"
    flat_trend = study.trend([np.array([1.0, 2.0])] * 3)
    assert study.verdict(flat_trend, "increasing") == "inconclusive"


def test_large_trends_use_spearmans_approximation_and_one_seed_decides_nothing():
    rng = np.random.default_rng(0)
    samples = [level + rng.standard_normal(5) for level in range(4)]  # 20 samples
    reference = stats.spearmanr(np.repeat(np.arange(4), 5), np.concatenate(samples))
    assert study.trend(samples).p_value == pytest.approx(reference.pvalue)
    one_seed = study.trend([np.array([float(v)]) for v in range(5)])  # perfectly monotone
    assert math.isnan(one_seed.p_value)
    assert study.verdict(one_seed, "increasing") == "inconclusive"


def test_combining_checks():
    assert study.combine(["reproduced", "reproduced"]) == "reproduced"
    assert study.combine(["reproduced", "inconclusive"]) == "inconclusive"
    assert study.combine(["reproduced", "not reproduced", "inconclusive"]) == "not reproduced"


# --- The grid's configurations mirror the training code -------------------------------------------


def test_configurations_mirror_the_network_the_transfer_and_the_grid():
    from shipcolav import grid, network, plotting, run_config

    assert study.LAYERS == network.LAYERS
    assert study.TRANSFER_LEVELS == network.TRANSFER_LEVELS
    assert study.METHODS == run_config.METHODS
    assert study.CONFIGURATIONS == grid.CONFIGURATIONS
    assert study.TARGET_CASES == grid.TARGET_CASES
    assert study.GREEDY_FILE == grid.GREEDY_FILE
    assert study.LEVEL_LABELS == plotting.LEVEL_LABELS
    for method, level in study.CONFIGURATIONS:
        checkpoint = None if method == "baseline" else "base.pt"
        assert run_config.check_method_level(method, level, checkpoint) == level


def test_layer_roles_are_what_build_network_copies_and_freezes(tmp_path):
    """Fig. 3 is drawn from ``layer_roles``: it must say what the training code does."""
    import torch

    from shipcolav import network, transfer
    from shipcolav.checkpoint import write_checkpoint

    base = transfer.build_network("baseline", None, None, None, seed=1)
    path = tmp_path / "model.pt"
    write_checkpoint(path, base.state_dict(), {"case": "base"}, "h")
    for method, level in study.CONFIGURATIONS:
        net = transfer.build_network(method, level, None if method == "baseline" else path,
                                     None, seed=2)
        for layer, role in study.layer_roles(method, level).items():
            pairs = list(zip(network.layer_module(net, layer).parameters(),
                             network.layer_module(base, layer).parameters(), strict=True))
            copied = all(torch.equal(p, q) for p, q in pairs)
            assert copied == (role != "random"), (method, level, layer)
            frozen = [not p.requires_grad for p, _ in pairs]
            assert all(f == (role == "copied_frozen") for f in frozen), (method, level, layer)


# --- Loading: refuse, naming the run --------------------------------------------------------------


def small_study(tmp_path, **kwargs):
    return write_study(tmp_path, flat(1.0), seeds=(0, 1), episodes=4, cases=("case1",), **kwargs)


def test_a_complete_study_loads_as_seeds_by_episodes(tmp_path):
    small_study(tmp_path, profile="quick")
    loaded = study.load_study(tmp_path, cases=("case1",))
    assert loaded.grid.profile == "quick" and loaded.grid.seeds == (0, 1)
    assert len(loaded.curves) == len(study.CONFIGURATIONS)
    assert loaded.rewards("case1", "finetune", "3").shape == (2, 4)
    assert loaded.base["config_hash"] == "base00000000"
    assert study.freeze_commit(loaded.base, tmp_path) == "abc123"


def test_without_grid_json_the_grid_is_inferred(tmp_path):
    small_study(tmp_path)
    grid = study.read_grid(tmp_path, cases=("case1",))
    assert grid.profile is None and grid.seeds == (0, 1) and grid.episodes == 4
    assert "inferred" in grid.source


def test_a_missing_seed_is_refused_by_name(tmp_path):
    small_study(tmp_path)
    victim = tmp_path / "runs/case1/finetune/layers=2/seed=1"
    for f in victim.iterdir():
        f.unlink()
    victim.rmdir()
    with pytest.raises(StudyDataError, match=r"layers=2/seed=1: missing"):
        study.load_study(tmp_path, cases=("case1",))


def test_a_seed_missing_everywhere_is_refused_when_grid_json_names_it(tmp_path):
    small_study(tmp_path)
    write_grid(tmp_path, "quick", seeds=3, episodes=4)
    with pytest.raises(StudyDataError, match=r"baseline/layers=0/seed=2: missing") as info:
        study.load_study(tmp_path, cases=("case1",))
    assert "10 problem(s)" in str(info.value)  # one per configuration


def test_an_unfinished_run_is_refused(tmp_path):
    small_study(tmp_path)
    (tmp_path / "runs/case1/feature_extraction/layers=4/seed=0/result.json").unlink()
    with pytest.raises(StudyDataError, match=r"layers=4/seed=0: no result.json"):
        study.load_study(tmp_path, cases=("case1",))


def test_a_short_run_is_refused(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "finetune", "3", 1, [1.0, 1.0, 1.0])
    with pytest.raises(StudyDataError, match=r"finetune/layers=3/seed=1: 3 episodes, the grid"):
        study.load_study(tmp_path, cases=("case1",))


def test_a_run_of_another_configuration_is_refused(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "finetune", "3", 1, [1.0] * 4, config_hash="foreign00000")
    with pytest.raises(StudyDataError, match=r"seed=1: config_hash foreign00000"):
        study.load_study(tmp_path, cases=("case1",))


def test_other_hyperparameters_are_refused_by_field(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "baseline", "0", 0, [1.0] * 4,
              hyperparameters={"learning_rate": 1e-3, "batch_size": 32, "gamma": 0.99})
    with pytest.raises(StudyDataError, match=r"learning_rate=0.001 \(grid: 0.0001\)"):
        study.load_study(tmp_path, cases=("case1",))


def test_a_transfer_from_another_base_is_refused(tmp_path):
    small_study(tmp_path)
    write_base(tmp_path, config_hash="newbase00000")
    with pytest.raises(StudyDataError, match=r"from a base with config_hash base00000000"):
        study.load_study(tmp_path, cases=("case1",))


def test_seeds_outside_the_grid_are_left_out_and_listed(tmp_path):
    small_study(tmp_path, profile="quick")
    extra = write_run(tmp_path, "case1", "baseline", "0", 5, [99.0] * 4)
    loaded = study.load_study(tmp_path, cases=("case1",))
    assert loaded.rewards("case1", "baseline", "0").shape == (2, 4)
    assert str(extra) in loaded.ignored


# --- A partial grid: whole lines or nothing -------------------------------------------------------


def remove_run(root, case, method, level, seed):
    """Delete one run directory (a seed the grid has not started)."""
    from shipcolav.results import run_dir

    victim = run_dir(root, case, method, level, seed)
    for f in victim.iterdir():
        f.unlink()
    victim.rmdir()


def in_flight(root, case, method, level, seed):
    """Turn one run into a run still training: every file but result.json (written last)."""
    from shipcolav.results import RESULT_FILE, run_dir

    (run_dir(root, case, method, level, seed) / RESULT_FILE).unlink()


def test_a_partial_grid_leaves_out_incomplete_lines_whole(tmp_path):
    small_study(tmp_path, profile="quick")
    remove_run(tmp_path, "case1", "finetune", "2", 1)
    in_flight(tmp_path, "case1", "feature_extraction", "4", 0)
    loaded = study.load_study(tmp_path, cases=("case1",), partial=True)
    assert not loaded.complete
    assert loaded.missing == {
        ("case1", "finetune", "2"): ("case1/finetune/layers=2/seed=1 (not started)",),
        ("case1", "feature_extraction", "4"): (
            "case1/feature_extraction/layers=4/seed=0 (no result.json, the run did not finish)",),
    }
    # Never a subset of seeds: the finished seed of each incomplete line is not loaded.
    assert set(loaded.curves) == set(loaded.runs) == {
        ("case1", m, lv) for m, lv in study.CONFIGURATIONS} - set(loaded.missing)
    assert all(c.shape == (2, 4) for c in loaded.curves.values())
    with pytest.raises(StudyDataError, match=r"finetune/layers=2 is not complete: .*seed=1"):
        loaded.rewards("case1", "finetune", "2")
    assert loaded.runs_present("case1", "finetune", "2") == 1
    assert loaded.runs_present("case1", "finetune", "3") == 2
    assert (loaded.n_runs, loaded.n_runs_expected) == (18, 20)
    assert len(loaded.lines) == 10
    # Without partial the same data is refused, naming both runs.
    with pytest.raises(StudyDataError, match=r"2 problem\(s\)") as info:
        study.load_study(tmp_path, cases=("case1",))
    assert "layers=2/seed=1: missing" in str(info.value)
    assert "layers=4/seed=0: no result.json" in str(info.value)


def test_a_partial_grid_with_no_run_of_a_case_lists_every_line(tmp_path):
    small_study(tmp_path, profile="quick")
    loaded = study.load_study(tmp_path, cases=("case1", "case2"), partial=True)
    assert {key[0] for key in loaded.missing} == {"case2"} and len(loaded.missing) == 10
    assert all(len(v) == 2 for v in loaded.missing.values())
    assert (loaded.n_runs, loaded.n_runs_expected) == (20, 40)


@pytest.mark.parametrize("foreign", ["short", "config_hash", "hyperparameters", "base"])
def test_a_partial_grid_still_refuses_a_foreign_run_in_an_incomplete_line(tmp_path, foreign):
    small_study(tmp_path, profile="quick")
    remove_run(tmp_path, "case1", "finetune", "3", 0)  # the line is incomplete either way
    if foreign == "short":
        write_run(tmp_path, "case1", "finetune", "3", 1, [1.0] * 3)
        match = r"finetune/layers=3/seed=1: 3 episodes"
    elif foreign == "config_hash":
        write_run(tmp_path, "case1", "finetune", "3", 0, [1.0] * 4, config_hash="foreign00000")
        match = r"seed=\d: config_hash"
    elif foreign == "hyperparameters":
        write_run(tmp_path, "case1", "finetune", "3", 1, [1.0] * 4,
                  hyperparameters={"learning_rate": 1e-3, "batch_size": 32, "gamma": 0.99})
        match = r"layers=3/seed=1: hyperparameters differ"
    else:
        write_run(tmp_path, "case1", "finetune", "3", 1, [1.0] * 4, base_hash="otherbase000")
        match = r"layers=3/seed=1: transferred from a base with config_hash otherbase000"
    with pytest.raises(StudyDataError, match=match):
        study.load_study(tmp_path, cases=("case1",), partial=True)


def test_base_runs_are_counted_when_finished(tmp_path):
    small_study(tmp_path, profile="quick")
    grid = study.read_grid(tmp_path)
    assert study.base_runs_present(tmp_path, grid) == 0
    write_run(tmp_path, "base", "baseline", "0", 0, [1.0] * 4)
    write_run(tmp_path, "base", "baseline", "0", 1, [1.0] * 4)
    in_flight(tmp_path, "base", "baseline", "0", 1)
    assert study.base_runs_present(tmp_path, grid) == 1


def test_a_pending_comparison_makes_its_claim_pending():
    assert study.combine(["reproduced", "pending"]) == "pending"
    assert study.combine(["not reproduced", "pending", "inconclusive"]) == "pending"
    assert "pending" in study.VERDICTS


def test_greedy_rollouts_are_read_or_named_missing(tmp_path):
    from _fake_study import write_greedy

    path = write_greedy(tmp_path / "run", [[0, 0], [100, 5]], [[[10, 10], [9, 9]]])
    greedy = study.read_greedy(path)
    assert greedy.own_path.shape == (2, 2) and greedy.target_paths[0][1].tolist() == [9, 9]
    assert greedy.outcome == "goal" and greedy.episode_return == 900.0
    with pytest.raises(StudyDataError, match="nowhere/greedy.json is missing"):
        study.read_greedy(tmp_path / "nowhere" / "greedy.json")
    (tmp_path / "bad.json").write_text(json.dumps({"outcome": "goal"}))
    with pytest.raises(StudyDataError, match="lacks"):
        study.read_greedy(tmp_path / "bad.json")
