"""The base case learns (docs/guide/decisions.md#findings-and-the-freeze), checked on the stored
runs: the baseline trained in the base case reaches the waypoint without collision under the greedy
policy for at least 9 of 10 seeds, and its learning curve rises from the random policy's level to
near the scripted policy's return. The table of docs/record/base_case.md is the one
replication/base_learning.py wrote."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from shipcolav import paths
from shipcolav.analysis import load
from shipcolav.runs import random_returns, results
from shipcolav.sim import scripted

pytestmark = pytest.mark.data  # every test here reads the committed base runs

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def base_runs() -> list[Path]:
    """The stored base runs of the seeds data/grid.json names (read when a test asks, so that
    collecting this module, or deselecting it with -m "not data", reads nothing)."""
    seeds = load.read_grid(paths.PAPER_DATA).seeds
    return [results.run_dir(paths.PAPER_DATA, "base", "baseline", "0", seed) for seed in seeds]


def test_at_least_nine_of_ten_base_seeds_reach_the_waypoint_greedily(base_runs) -> None:
    outcomes = [json.loads((d / "greedy.json").read_text())["outcome"] for d in base_runs]
    assert len(outcomes) == 10
    assert sum(o == "goal" for o in outcomes) >= 9, outcomes


def test_the_base_learning_curve_rises_from_random_to_near_scripted(base_runs) -> None:
    """Random policy: about 53; scripted turn-right policy: 1250 (replication/base_learning.py)."""
    curves = np.stack([results.load_run(d).curve["reward"] for d in base_runs])
    first, last = curves[:, :40].mean(), curves[:, -80:].mean()
    assert first < 300
    assert last > 1000


def test_the_stored_random_returns_are_the_random_policy_s() -> None:
    """data/base/random_returns.json (the random policy's level base_learning.py draws, written
    by the grid after the base runs) is what ``scripted.random_policy_returns`` gives now: its
    first episodes are replayed (one random stream, so a prefix is the same episodes)."""
    stored_file = paths.PAPER_DATA / "base" / random_returns.RANDOM_RETURNS_FILE
    stored = json.loads(stored_file.read_text())
    assert (stored["case"], stored["seed"], len(stored["returns"])) == (
        "base", 0, stored["episodes"])
    replayed = scripted.random_policy_returns("base", episodes=5, seed=stored["seed"])
    assert replayed == stored["returns"][:5]
    # docs/record/base_case.md: "random policy: 53"
    assert round(float(np.mean(stored["returns"]))) == 53


def test_write_random_returns_stores_what_read_random_returns_gives(tmp_path) -> None:
    path = random_returns.write_random_returns(tmp_path / "base", episodes=3, seed=4)
    assert path == tmp_path / "base" / random_returns.RANDOM_RETURNS_FILE
    assert random_returns.read_random_returns(tmp_path / "base") == scripted.random_policy_returns(
        "base", episodes=3, seed=4)


def test_the_docs_show_the_stored_base_learning_table() -> None:
    text = (REPO / "docs" / "record" / "base_case.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- base_learning:start -->\n(.*?)\n<!-- base_learning:end -->", text,
                      re.S)
    assert found, "docs/record/base_case.md lacks the base_learning markers"
    stored = (paths.PAPER_DATA / "base_learning.md").read_text(encoding="utf-8").strip()
    assert found.group(1).strip() == stored, ("rerun replication/base_learning.py, paste its "
                                              "table into docs/record/base_case.md")
    with open(paths.PAPER_DATA / "base_learning.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 10


def test_the_stored_greedy_rollout_is_the_committed_base_network_s() -> None:
    """data/base/greedy.json is what data/base/model.pt does greedily (0.1 s): a replaced network
    or a stale rollout fails here, not in a figure."""
    from shipcolav.agent.evaluate import evaluate

    base = paths.PAPER_DATA / "base"
    stored = json.loads((base / "greedy.json").read_text(encoding="utf-8"))
    rollout = evaluate(base / results.MODEL_FILE, "base", episodes=1)["rollouts"][0]
    assert (rollout["outcome"], rollout["decisions"], rollout["sim_steps"]) == (
        stored["outcome"], stored["decisions"], stored["sim_steps"])
    assert rollout["return"] == stored["return"]
    assert rollout["own_ship"] == stored["own_path"]
    assert rollout["target_ships"] == stored["target_paths"]


def test_the_stored_zero_shot_episodes_are_the_committed_base_network_s() -> None:
    """data/base/zero_shot.json (the base network played greedily in every case, read by the
    report) is what data/base/model.pt does now."""
    from shipcolav.agent.evaluate import evaluate
    from shipcolav.sim.cases import CASE_NAMES

    base = paths.PAPER_DATA / "base"
    stored = json.loads((base / "zero_shot.json").read_text(encoding="utf-8"))
    assert sorted(stored) == sorted(CASE_NAMES)
    for case in CASE_NAMES:
        rollout = evaluate(base / results.MODEL_FILE, case, episodes=1)["rollouts"][0]
        assert {k: rollout[k] for k in stored[case]} == stored[case], case
