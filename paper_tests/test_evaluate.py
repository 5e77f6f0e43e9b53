"""Greedy rollouts (the own-ship paths of Fig. 4) on the real environment."""

from __future__ import annotations

import pytest

from shipcolav.checkpoint import write_checkpoint
from shipcolav.evaluate import evaluate
from shipcolav.run_config import DQNConfig, config_hash
from shipcolav.scenarios import get_case
from shipcolav.transfer import build_network


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    cfg = DQNConfig()
    path = tmp_path_factory.mktemp("model") / "model.pt"
    net = build_network("baseline", None, None, None, seed=0)
    write_checkpoint(path, net.state_dict(), cfg.to_dict(), config_hash(cfg))
    return path


@pytest.mark.parametrize("case", ["base", "case3"])
def test_greedy_rollouts_record_outcomes_returns_and_paths(model, case):
    summary = evaluate(model, case, episodes=2, seed=0)
    assert summary["episodes"] == 2 and len(summary["returns"]) == 2
    assert sum(summary["outcomes"].values()) == 2
    assert set(summary["outcomes"]) <= {"goal", "collision", "timeout", "off_chart"}
    n_targets = len(get_case(case).target_ships)
    for rollout in summary["rollouts"]:
        n = rollout["decisions"] + 1  # the start, then after every decision
        assert len(rollout["own_ship"]) == n
        assert len(rollout["target_ships"]) == n_targets
        assert all(len(path) == n for path in rollout["target_ships"])
        assert all(len(p) == 2 for p in rollout["own_ship"])
    # Greedy policy, deterministic environment: every episode is the same.
    first, second = summary["rollouts"]
    assert first == second
