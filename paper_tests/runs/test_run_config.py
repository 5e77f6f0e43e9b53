"""DQNConfig: every value with its source, the configuration hash, the epsilon schedule."""

from __future__ import annotations

import dataclasses
import importlib
import json
import subprocess
import sys

import pytest

from shipcolav.agent import dqn, transfer
from shipcolav.agent.dqn import epsilon_at
from shipcolav.runs.run_config import DQNConfig, config_hash

RUN_FIELDS = {"case", "method", "level", "seed", "episodes", "checkpoint", "base_config_hash",
              "reading", "case_spec"}


def test_every_hyperparameter_says_where_its_value_comes_from():
    for f in dataclasses.fields(DQNConfig):
        text = f.metadata["help"]
        assert text, f.name
        if f.name not in RUN_FIELDS:
            assert text.startswith(("anchor: docs/guide/decisions.md#", "our choice: ")), f.name


def test_anchors_are_specs_values():
    cfg = DQNConfig()
    assert (cfg.learning_rate, cfg.batch_size, cfg.gamma, cfg.epsilon_start, cfg.epsilon_end) == (
        1e-4, 32, 0.99, 1.0, 0.05
    )
    assert (cfg.huber_delta, cfg.torch_threads, cfg.train_frequency) == (1.0, 1, 1)
    assert cfg.reward_scale == 0.01  # returns of +-1000 -> O(1) TD targets


def test_hash_ignores_the_seed_and_the_checkpoint_path_only():
    cfg = DQNConfig(episodes=50)
    h = config_hash(cfg)
    assert len(h) == 12 and int(h, 16) >= 0
    assert config_hash(dataclasses.replace(cfg, seed=9)) == h
    for change in ({"learning_rate": 3e-4}, {"case": "case1"}, {"episodes": 51},
                   {"target_sync": 100}, {"fused_adam": False}):
        assert config_hash(dataclasses.replace(cfg, **change)) != h, change
    a = DQNConfig(method="finetune", level="2", checkpoint="/a/model.pt", base_config_hash="x" * 12)
    b = dataclasses.replace(a, checkpoint="/elsewhere/model.pt")
    assert config_hash(a) == config_hash(b)
    assert config_hash(dataclasses.replace(a, base_config_hash="y" * 12)) != config_hash(a)


@pytest.mark.parametrize(("module", "name", "change"), [
    ("config", "SIM_DT", lambda v: v / 2),
    ("dynamics", "SUBSTEPS", lambda v: v + 1),
    ("env", "SUBSTEPS", lambda v: v + 1),
    ("dynamics", "MAX_PIECE", lambda v: v / 2),
    ("config", "COLOUR_TARGET", lambda v: (1, 2, 3)),
    ("colregs", "_HEAD_ON", lambda v: 2 * v),
])
def test_hash_changes_with_every_simulator_constant(monkeypatch, module, name, change):
    cfg = DQNConfig()
    h = config_hash(cfg)
    target = importlib.import_module(f"shipcolav.sim.{module}")
    monkeypatch.setattr(target, name, change(getattr(target, name)))
    assert config_hash(cfg) != h, f"{module}.{name}"


def test_hash_changes_with_the_case_geometry_but_not_its_description(monkeypatch):
    from shipcolav.sim import scenarios

    cfg = DQNConfig()
    h = config_hash(cfg)
    case4 = scenarios.CASES["case4"]
    ts1, ts2 = case4.target_ships
    moved = dataclasses.replace(case4, target_ships=(ts1, dataclasses.replace(ts2, x=-ts2.x)))
    monkeypatch.setitem(scenarios.CASES, "case4", moved)
    assert config_hash(cfg) != h, "target ship 2 of case 4 moved to the other side"
    monkeypatch.setitem(scenarios.CASES, "case4",
                        dataclasses.replace(case4, description="reworded"))
    assert config_hash(cfg) == h, "rewording a description is no change of behaviour"


def test_hash_omits_a_later_field_only_at_its_reference_value(monkeypatch):
    from shipcolav.runs import identity

    values = DQNConfig().to_dict()
    h = identity.config_hash(values)
    monkeypatch.setitem(identity.HASH_OMITTED_AT, "new_field", "reference")
    assert identity.config_hash({**values, "new_field": "reference"}) == h
    assert identity.config_hash({**values, "new_field": "other"}) != h


@pytest.mark.data
def test_the_stored_configurations_read_back_to_the_same_dict_and_hash():
    """``to_dict`` gives, field for field and in order, what config.json holds, and the hash is
    the stored one: moving ``DQNConfig`` changed no run's identity."""
    from shipcolav import paths

    for path in (paths.PAPER_DATA / "base" / "config.json",
                 *sorted(paths.PAPER_DATA.glob("runs/case1/finetune/layers=2/seed=*/config.json"))):
        stored = json.loads(path.read_text(encoding="utf-8"))
        cfg = DQNConfig.from_dict(stored["config"])
        assert list(cfg.to_dict().items()) == list(stored["config"].items()), path
        assert config_hash(cfg) == stored["config_hash"], path


def test_hashing_a_configuration_imports_no_torch():
    """A grid manifest or a figure script names a run by its hash without the learner."""
    code = ("import sys\n"
            "from shipcolav.runs import run_config\n"
            "cfg = run_config.DQNConfig(case='case1', method='finetune', level='2',"
            " checkpoint='m.pt', base_config_hash='0' * 12)\n"
            "print(run_config.config_hash(cfg))\n"
            "assert 'torch' not in sys.modules, 'run_config imported torch'\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.strip()) == 12


def test_epsilon_decays_linearly_in_episodes_then_stays():
    cfg = DQNConfig(episodes=200)  # decay over the first 0.5 * 200 = 100 episodes
    assert epsilon_at(0, cfg) == 1.0
    assert epsilon_at(50, cfg) == pytest.approx(0.525)
    assert epsilon_at(100, cfg) == 0.05
    assert epsilon_at(199, cfg) == 0.05
    values = [epsilon_at(e, cfg) for e in range(200)]
    assert values == sorted(values, reverse=True)


def test_config_round_trips_and_refuses_unknown_fields():
    cfg = DQNConfig(case="case3", seed=4, episodes=12)
    assert DQNConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="bogus"):
        DQNConfig.from_dict({**cfg.to_dict(), "bogus": 1})


@pytest.mark.parametrize(("change", "named"), [
    ({"case": "case9"}, "case9"),
    ({"episodes": 0}, "episodes"),
    ({"seed": -1}, "seed"),
    ({"gamma": 1.5}, "gamma"),
    ({"learning_rate": 0.0}, "learning_rate"),
    ({"method": "feature_extraction", "level": "4+2fc", "checkpoint": "m.pt"}, r"4\+2fc"),
    ({"method": "finetune", "level": "2"}, "checkpoint"),
])
def test_invalid_configurations_are_refused_naming_the_value(change, named):
    with pytest.raises(ValueError, match=named):
        DQNConfig(**change)


def test_baseline_level_is_canonical():
    assert DQNConfig(level=None).level == "0"


def test_optimiser_sees_only_trainable_parameters(tmp_path):
    from shipcolav.agent.checkpoint import write_checkpoint

    cfg = DQNConfig()
    net = transfer.build_network("baseline", None, None, None, seed=0)
    path = tmp_path / "model.pt"
    write_checkpoint(path, net.state_dict(), cfg.to_dict(), config_hash(cfg))
    fe = transfer.build_network("feature_extraction", "4", path, config_hash(cfg), seed=1)
    optimizer = dqn.make_optimizer(transfer.trainable_parameters(fe), cfg)
    names = {id(p): n for n, p in fe.named_parameters()}
    seen = [names[id(p)] for g in optimizer.param_groups for p in g["params"]]
    assert seen == ["fc_value.weight", "fc_value.bias", "fc_advantage.weight",
                    "fc_advantage.bias"]
