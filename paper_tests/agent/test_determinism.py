"""One configuration and seed give one run, bit for bit; another seed gives another (§5: the seeds
are what varies between the 10 samples of a curve). Uses the real environment."""

from __future__ import annotations

import torch

from shipcolav.agent.dqn import train
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig

# Small enough for seconds, large enough that gradient steps and a target sync happen.
CFG = DQNConfig(case="base", seed=0, episodes=3, learning_starts=5, batch_size=8, target_sync=10)


def state_dict(run) -> dict[str, torch.Tensor]:
    return torch.load(run / results.MODEL_FILE, weights_only=True)["state_dict"]


def test_same_seed_same_run_other_seed_other_run(tmp_path):
    first = train(CFG, tmp_path / "a", progress=False)
    again = train(CFG, tmp_path / "b", progress=False)
    other = train(DQNConfig(**{**CFG.to_dict(), "seed": 1}), tmp_path / "c", progress=False)

    curve = (first / results.CURVE_FILE).read_bytes()
    assert curve == (again / results.CURVE_FILE).read_bytes()
    assert sum(results.load_run(first).curve["decisions"]) > CFG.learning_starts  # it trained
    a, b = state_dict(first), state_dict(again)
    assert all(torch.equal(a[k], b[k]) for k in a)

    assert curve != (other / results.CURVE_FILE).read_bytes()
    c = state_dict(other)
    assert not torch.equal(a["fc_advantage.weight"], c["fc_advantage.weight"])
    # Seeds share the configuration hash: they are samples of one configuration.
    assert results.load_run(first).config_hash == results.load_run(other).config_hash
