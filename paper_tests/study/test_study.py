"""Loading the study: the configurations mirror the training code, the loader's refusals (missing
seed, short run, foreign configuration) on tiny fake run folders, and a partial grid
(``partial=True``: incomplete lines left out whole, foreign runs still refused). The statistics
and the verdict rule are paper_tests/analysis/test_statistics.py."""

from __future__ import annotations

import json

import pytest

from _fake_study import flat, write_base, write_grid, write_run, write_study
from _scripts import load_script
from shipcolav import architecture
from shipcolav.analysis import load, study_statistics
from shipcolav.analysis.load import StudyDataError
from shipcolav.runs import results

# --- The grid's configurations mirror the training code -------------------------------------------


def test_configurations_mirror_the_network_the_transfer_and_the_grid():
    from shipcolav import architecture
    from shipcolav.agent import network
    from shipcolav.runs import run_config
    from shipcolav.sim import cases
    from shipcolav.study import grid_plan

    assert architecture.LAYERS == network.LAYERS
    assert architecture.TRANSFER_LEVELS == network.TRANSFER_LEVELS
    assert architecture.METHODS == run_config.METHODS
    assert architecture.CONFIGURATIONS == grid_plan.CONFIGURATIONS
    assert cases.TARGET_CASES == grid_plan.TARGET_CASES
    for method, level in architecture.CONFIGURATIONS:
        checkpoint = None if method == "baseline" else "base.pt"
        assert run_config.check_method_level(method, level, checkpoint) == level


def test_layer_roles_are_what_build_network_copies_and_freezes(tmp_path):
    """Fig. 3 is drawn from ``layer_roles``: it must say what the training code does."""
    import torch

    from shipcolav.agent import network, transfer
    from shipcolav.agent.checkpoint import write_checkpoint

    base = transfer.build_network("baseline", None, None, None, seed=1)
    path = tmp_path / "model.pt"
    write_checkpoint(path, base.state_dict(), {"case": "base"}, "h")
    for method, level in architecture.CONFIGURATIONS:
        net = transfer.build_network(method, level, None if method == "baseline" else path,
                                     None, seed=2)
        for layer, role in architecture.layer_roles(method, level).items():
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
    loaded = load.load_study(tmp_path, cases=("case1",))
    assert loaded.grid.profile == "quick" and loaded.grid.seeds == (0, 1)
    assert len(loaded.curves) == len(architecture.CONFIGURATIONS)
    assert loaded.rewards("case1", "finetune", "3").shape == (2, 4)
    assert loaded.base["config_hash"] == "base00000000"
    assert load_script('_tables', register=True).freeze_commit(loaded.base, tmp_path) == "abc123"


def test_without_grid_json_the_grid_is_inferred(tmp_path):
    small_study(tmp_path)
    grid = load.read_grid(tmp_path, cases=("case1",))
    assert grid.profile is None and grid.seeds == (0, 1) and grid.episodes == 4
    assert "inferred" in grid.source


def test_a_missing_seed_is_refused_by_name(tmp_path):
    small_study(tmp_path)
    victim = tmp_path / "runs/case1/finetune/layers=2/seed=1"
    for f in victim.iterdir():
        f.unlink()
    victim.rmdir()
    with pytest.raises(StudyDataError, match=r"layers=2/seed=1: missing"):
        load.load_study(tmp_path, cases=("case1",))


def test_a_seed_missing_everywhere_is_refused_when_grid_json_names_it(tmp_path):
    small_study(tmp_path)
    write_grid(tmp_path, "quick", seeds=3, episodes=4)
    with pytest.raises(StudyDataError, match=r"baseline/layers=0/seed=2: missing") as info:
        load.load_study(tmp_path, cases=("case1",))
    assert "10 problem(s)" in str(info.value)  # one per configuration


def test_an_unfinished_run_is_refused(tmp_path):
    small_study(tmp_path)
    (tmp_path / "runs/case1/feature_extraction/layers=4/seed=0/result.json").unlink()
    with pytest.raises(StudyDataError, match=r"layers=4/seed=0: no result.json"):
        load.load_study(tmp_path, cases=("case1",))


def test_a_short_run_is_refused(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "finetune", "3", 1, [1.0, 1.0, 1.0])
    with pytest.raises(StudyDataError, match=r"finetune/layers=3/seed=1: 3 episodes, the grid"):
        load.load_study(tmp_path, cases=("case1",))


def test_a_run_of_another_configuration_is_refused(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "finetune", "3", 1, [1.0] * 4, config_hash="foreign00000")
    with pytest.raises(StudyDataError, match=r"seed=1: config_hash foreign00000"):
        load.load_study(tmp_path, cases=("case1",))


def test_other_hyperparameters_are_refused_by_field(tmp_path):
    small_study(tmp_path)
    write_run(tmp_path, "case1", "baseline", "0", 0, [1.0] * 4,
              hyperparameters={"learning_rate": 1e-3, "batch_size": 32, "gamma": 0.99})
    with pytest.raises(StudyDataError, match=r"learning_rate=0.001 \(grid: 0.0001\)"):
        load.load_study(tmp_path, cases=("case1",))


def test_a_transfer_from_another_base_is_refused(tmp_path):
    small_study(tmp_path)
    write_base(tmp_path, config_hash="newbase00000")
    with pytest.raises(StudyDataError, match=r"from a base with config_hash base00000000"):
        load.load_study(tmp_path, cases=("case1",))


def test_seeds_outside_the_grid_are_left_out_and_listed(tmp_path):
    small_study(tmp_path, profile="quick")
    extra = write_run(tmp_path, "case1", "baseline", "0", 5, [99.0] * 4)
    loaded = load.load_study(tmp_path, cases=("case1",))
    assert loaded.rewards("case1", "baseline", "0").shape == (2, 4)
    assert str(extra) in loaded.ignored


# --- A partial grid: whole lines or nothing -------------------------------------------------------


def remove_run(root, case, method, level, seed):
    """Delete one run directory (a seed the grid has not started)."""
    from shipcolav.runs.results import run_dir

    victim = run_dir(root, case, method, level, seed)
    for f in victim.iterdir():
        f.unlink()
    victim.rmdir()


def in_flight(root, case, method, level, seed):
    """Turn one run into a run still training: every file but result.json (written last)."""
    from shipcolav.runs.results import RESULT_FILE, run_dir

    (run_dir(root, case, method, level, seed) / RESULT_FILE).unlink()


def test_a_partial_grid_leaves_out_incomplete_lines_whole(tmp_path):
    small_study(tmp_path, profile="quick")
    remove_run(tmp_path, "case1", "finetune", "2", 1)
    in_flight(tmp_path, "case1", "feature_extraction", "4", 0)
    loaded = load.load_study(tmp_path, cases=("case1",), partial=True)
    assert not loaded.complete
    assert loaded.missing == {
        ("case1", "finetune", "2"): ("case1/finetune/layers=2/seed=1 (not started)",),
        ("case1", "feature_extraction", "4"): (
            "case1/feature_extraction/layers=4/seed=0 (no result.json, the run did not finish)",),
    }
    # Never a subset of seeds: the finished seed of each incomplete line is not loaded.
    assert set(loaded.curves) == set(loaded.runs) == {
        ("case1", m, lv) for m, lv in architecture.CONFIGURATIONS} - set(loaded.missing)
    assert all(c.shape == (2, 4) for c in loaded.curves.values())
    with pytest.raises(StudyDataError, match=r"finetune/layers=2 is not complete: .*seed=1"):
        loaded.rewards("case1", "finetune", "2")
    assert loaded.runs_present("case1", "finetune", "2") == 1
    assert loaded.runs_present("case1", "finetune", "3") == 2
    assert (loaded.n_runs, loaded.n_runs_expected) == (18, 20)
    assert len(loaded.lines) == 10
    # Without partial the same data is refused, naming both runs.
    with pytest.raises(StudyDataError, match=r"2 problem\(s\)") as info:
        load.load_study(tmp_path, cases=("case1",))
    assert "layers=2/seed=1: missing" in str(info.value)
    assert "layers=4/seed=0: no result.json" in str(info.value)


def test_a_partial_grid_with_no_run_of_a_case_lists_every_line(tmp_path):
    small_study(tmp_path, profile="quick")
    loaded = load.load_study(tmp_path, cases=("case1", "case2"), partial=True)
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
        load.load_study(tmp_path, cases=("case1",), partial=True)


def test_base_runs_are_counted_when_finished(tmp_path):
    small_study(tmp_path, profile="quick")
    grid = load.read_grid(tmp_path)
    assert load_script('_tables', register=True).base_runs_present(tmp_path, grid) == 0
    write_run(tmp_path, "base", "baseline", "0", 0, [1.0] * 4)
    write_run(tmp_path, "base", "baseline", "0", 1, [1.0] * 4)
    in_flight(tmp_path, "base", "baseline", "0", 1)
    assert load_script('_tables', register=True).base_runs_present(tmp_path, grid) == 1


def test_a_pending_comparison_makes_its_claim_pending():
    assert study_statistics.combine(["reproduced", "pending"]) == "pending"
    assert study_statistics.combine(["not reproduced", "pending", "inconclusive"]) == "pending"
    assert "pending" in study_statistics.VERDICTS


def test_greedy_rollouts_are_read_or_named_missing(tmp_path):
    from _fake_study import write_greedy

    path = write_greedy(tmp_path / "run", [[0, 0], [100, 5]], [[[10, 10], [9, 9]]])
    greedy = results.read_greedy(path)
    assert greedy.own_path.shape == (2, 2) and greedy.target_paths[0][1].tolist() == [9, 9]
    assert greedy.outcome == "goal" and greedy.episode_return == 900.0
    with pytest.raises(results.IncompleteRunError, match="nowhere/greedy.json is missing"):
        results.read_greedy(tmp_path / "nowhere" / "greedy.json")
    (tmp_path / "bad.json").write_text(json.dumps({"outcome": "goal"}))
    with pytest.raises(results.IncompleteRunError, match="lacks"):
        results.read_greedy(tmp_path / "bad.json")
