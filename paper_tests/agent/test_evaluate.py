"""Greedy rollouts (the own-ship paths of Fig. 4) on the real environment."""

from __future__ import annotations

import pytest

from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.evaluate import evaluate
from shipcolav.agent.transfer import build_network
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim.scenarios import get_case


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


def test_one_episode_loop_sums_what_its_steps_say() -> None:
    """rollout.Episode, the loop of every episode (training, greedy, scripted, random): the
    return, decisions, simulation steps, reward terms and paths are its steps' own."""
    from shipcolav.sim.env import ShipEnv
    from shipcolav.sim.rollout import Episode

    env = ShipEnv("case2")
    actions = iter([6, 6, 3, 0] * 20)
    episode = Episode(env, lambda _obs: next(actions), seed=0)
    steps = list(episode)
    assert [s.action for s in steps] == ([6, 6, 3, 0] * 20)[:len(steps)]
    assert steps[-1].terminated or steps[-1].truncated
    assert not any(s.terminated or s.truncated for s in steps[:-1])
    total = 0.0
    for s in steps:
        total += float(s.reward)
    assert episode.episode_return == total and episode.decisions == len(steps)
    assert episode.sim_steps == sum(s.info["sim_steps"] for s in steps)
    assert episode.outcome == steps[-1].info["outcome"]
    assert sum(episode.reward_terms.values()) == pytest.approx(total, rel=1e-12)
    assert len(episode.own_path) == len(steps) + 1
    assert all(len(p) == len(steps) + 1 for p in episode.target_paths)
    assert episode.own_path[1:] == [s.info["own_ship"][:2] for s in steps]
    assert all(a.next_obs is b.obs for a, b in zip(steps[:-1], steps[1:], strict=True))
