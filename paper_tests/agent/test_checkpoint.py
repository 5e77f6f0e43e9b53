"""The checkpoint as one transfer run uses it: the base network is read once, the run's own
model.pt is never read back (its digest is the bytes written), and reading draws no random number.

Each run here is a tiny one (3 episodes, a base network of random weights): a few seconds.
"""

from __future__ import annotations

import builtins
import collections
import dataclasses
import hashlib
import io
import json
from pathlib import Path

import pytest
import torch

from shipcolav.agent import checkpoint, dqn
from shipcolav.agent.transfer import build_network
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig, config_hash


@pytest.fixture
def base(tmp_path) -> Path:
    """A base checkpoint of random weights (seed 123) under a configuration of its own."""
    cfg = DQNConfig(case="base", episodes=7)
    path = tmp_path / "base" / "model.pt"
    path.parent.mkdir()
    checkpoint.write_checkpoint(path, build_network("baseline", None, None, None, seed=123)
                                .state_dict(), cfg.to_dict(), config_hash(cfg))
    return path


def _transfer(base: Path) -> DQNConfig:
    return DQNConfig(case="case2", method="finetune", level="2", checkpoint=str(base),
                     episodes=3, learning_starts=4, batch_size=4)


@pytest.fixture
def opened(monkeypatch) -> collections.Counter[Path]:
    """Every file opened for reading from now on, by resolved path (``open``, ``Path.read_bytes``
    and ``torch.load`` all open through ``io.open``)."""
    counts: collections.Counter[Path] = collections.Counter()
    real_open = io.open

    def counting_open(file, mode="r", *args, **kwargs):
        if isinstance(file, (str, Path)) and "r" in mode:
            counts[Path(file).resolve()] += 1
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", counting_open)
    monkeypatch.setattr(io, "open", counting_open)
    return counts


def test_a_transfer_run_reads_its_base_once_and_its_own_model_never(base, tmp_path, opened):
    run = dqn.train(_transfer(base), tmp_path / "out", progress=False)
    model = run / results.MODEL_FILE
    assert opened[base.resolve()] == 1  # the weights, the checks and the digest: one read
    assert opened[model.resolve()] == 0
    digest = hashlib.sha256(model.read_bytes()).hexdigest()
    assert json.loads((run / results.RESULT_FILE).read_text())["model_sha256"] == digest
    stored = json.loads((run / results.CONFIG_FILE).read_text())
    assert stored[results.CHECKPOINT_SHA256] == hashlib.sha256(base.read_bytes()).hexdigest()


def test_a_base_read_by_prepare_run_is_not_read_again(base, tmp_path, opened):
    cfg, read = checkpoint.prepare_run(_transfer(base))
    assert opened[base.resolve()] == 1
    assert (read.path, read.config_hash) == (str(base), cfg.base_config_hash)
    assert cfg.base_config_hash == config_hash(DQNConfig(case="base", episodes=7))
    run = dqn.train(cfg, tmp_path / "out", progress=False, base=read)
    assert opened[base.resolve()] == 1
    # the same run as the one that reads its base itself
    again = dqn.train(_transfer(base), tmp_path / "again", progress=False)
    assert (run / results.CURVE_FILE).read_bytes() == (again / results.CURVE_FILE).read_bytes()
    assert (run / results.MODEL_FILE).read_bytes() == (again / results.MODEL_FILE).read_bytes()


def test_a_base_that_is_not_the_configuration_s_is_refused_in_one_line(base, tmp_path):
    cfg, read = checkpoint.prepare_run(_transfer(base))
    baseline = DQNConfig(case="case2", seed=1, episodes=3)  # a run without a base network
    for wrong in (baseline, dataclasses.replace(cfg, base_config_hash="0123456789ab")):
        with pytest.raises(ValueError, match="is not the one the configuration names") as err:
            dqn.train(wrong, tmp_path / "out", progress=False, base=read)
        assert "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_write_checkpoint_returns_the_sha256_of_the_bytes_on_disk(tmp_path):
    cfg = DQNConfig(episodes=2)
    path = tmp_path / "model.pt"
    digest = checkpoint.write_checkpoint(path, build_network("baseline", None, None, None, 0)
                                         .state_dict(), cfg.to_dict(), config_hash(cfg))
    assert digest == results.file_sha256(path) and len(digest) == 64


def test_reading_a_checkpoint_builds_no_weights_and_draws_no_random_number(base):
    torch.manual_seed(5)
    state = torch.random.get_rng_state()
    checkpoint.load_checkpoint(base)
    checkpoint.prepare_run(_transfer(base))
    assert torch.equal(torch.random.get_rng_state(), state)


def test_a_grid_run_reads_its_base_once(base, tmp_path, opened, monkeypatch):
    """The grid's run (``study.grid.run_one``): the base network read once for the configuration
    hash, the checks and the weights (``prepare_run``), then handed to ``dqn.train``."""
    from shipcolav.study import grid, grid_plan

    monkeypatch.setattr(grid, "make_config", lambda spec, profile, base_path: _transfer(base))
    spec = grid_plan.RunSpec("case2", "finetune", "2", 0)
    report = grid.run_one(spec, grid_plan.get_profile("smoke"), tmp_path / "out", base)
    assert report["status"] == "done", report
    assert opened[base.resolve()] == 1
