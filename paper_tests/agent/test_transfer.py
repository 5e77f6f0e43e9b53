"""Layer-level transfer (§3.3, Fig. 3): what is copied, what stays frozen, what is refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F

from shipcolav.agent import dqn, transfer
from shipcolav.agent.checkpoint import (
    CheckpointError,
    load_checkpoint,
    prepare_config,
    write_checkpoint,
)
from shipcolav.agent.network import QNetwork, layer_parameters
from shipcolav.agent.transfer import build_network
from shipcolav.runs.run_config import DQNConfig, config_hash


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> tuple[Path, str, dict[str, torch.Tensor]]:
    """A base checkpoint (random weights of seed 123), its config hash and its state dict."""
    cfg = DQNConfig(case="base", episodes=7)
    h = config_hash(cfg)
    net = build_network("baseline", None, None, None, seed=123)
    path = tmp_path_factory.mktemp("base") / "model.pt"
    write_checkpoint(path, net.state_dict(), cfg.to_dict(), h)
    return path, h, {k: v.clone() for k, v in net.state_dict().items()}


def train_steps(net: QNetwork, steps: int = 3) -> torch.optim.Optimizer:
    """A few Huber/Adam steps on random frames and targets, as train() takes them."""
    params = transfer.trainable_parameters(net)
    optimizer = dqn.make_optimizer(params, DQNConfig(learning_rate=1e-3))
    g = torch.Generator().manual_seed(0)
    for _ in range(steps):
        obs = torch.randint(0, 256, (8, 84, 84, 3), dtype=torch.uint8, generator=g)
        actions = torch.randint(0, 7, (8, 1), generator=g)
        targets = torch.randn(8, generator=g)
        loss = F.huber_loss(net(obs).gather(1, actions).squeeze(1), targets)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    return optimizer


def test_feature_extraction_freezes_exactly_the_copied_layers(base):
    path, h, base_sd = base
    net = build_network("feature_extraction", "3", path, h, seed=0)
    copied = layer_parameters(net, "3")
    assert transfer.frozen_parameter_names(net) == copied
    before = {k: v.clone() for k, v in net.state_dict().items()}
    optimizer = train_steps(net)
    after = net.state_dict()
    for name in after:
        if name in copied:
            assert torch.equal(after[name], base_sd[name]), f"{name} moved while frozen"
            assert net.get_parameter(name).grad is None
        else:
            assert not torch.equal(after[name], before[name]), f"{name} did not train"
    # The optimiser never saw the frozen layers: no state (Adam moments) for them.
    seen = {id(p) for group in optimizer.param_groups for p in group["params"]}
    frozen = {id(net.get_parameter(n)) for n in copied}
    assert not seen & frozen
    assert all(id(p) not in frozen for p in optimizer.state)


def test_finetuning_copies_then_trains_everything(base):
    path, h, base_sd = base
    net = build_network("finetune", "4+2fc", path, h, seed=0)
    for name, value in net.state_dict().items():
        assert torch.equal(value, base_sd[name])
    assert transfer.frozen_parameter_names(net) == []
    train_steps(net)
    for name, value in net.state_dict().items():
        assert not torch.equal(value, base_sd[name]), f"{name} did not train"


def test_layers_not_transferred_are_freshly_initialised_from_the_seed(base):
    path, h, base_sd = base
    fresh = build_network("baseline", None, None, None, seed=0).state_dict()
    net = build_network("finetune", "2", path, h, seed=0).state_dict()
    copied = set(layer_parameters(QNetwork(), "2"))
    for name in net:
        reference = base_sd if name in copied else fresh
        assert torch.equal(net[name], reference[name]), name


def test_baseline_copies_nothing(base):
    _, _, base_sd = base
    net = build_network("baseline", "0", None, None, seed=0)
    for name, value in net.state_dict().items():
        if name.endswith("weight"):  # biases all start at zero
            assert not torch.equal(value, base_sd[name])
    assert transfer.frozen_parameter_names(net) == []


def test_initialisation_depends_on_the_seed_only_and_spares_the_global_rng():
    state = torch.get_rng_state()
    a = build_network("baseline", None, None, None, seed=5).state_dict()
    b = build_network("baseline", None, None, None, seed=5).state_dict()
    c = build_network("baseline", None, None, None, seed=6).state_dict()
    assert torch.equal(torch.get_rng_state(), state)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["conv_trunk.conv1.weight"], c["conv_trunk.conv1.weight"])


def test_feature_extraction_of_the_whole_network_is_refused(base):
    """§5: nothing would be left to train."""
    path, h, _ = base
    with pytest.raises(ValueError, match=r"4\+2fc"):
        build_network("feature_extraction", "4+2fc", path, h, seed=0)


@pytest.mark.parametrize(
    ("method", "level", "with_checkpoint", "named"),
    [
        ("baseline", "2", False, "'2'"),
        ("baseline", "0", True, "model.pt"),
        ("finetuning", "2", True, "'finetuning'"),
        ("finetune", "5", True, "'5'"),
        ("finetune", "0", True, "'0'"),
        ("finetune", None, True, "None"),
        ("feature_extraction", "2", False, "checkpoint"),
    ],
)
def test_invalid_combinations_are_refused_naming_the_value(base, method, level, with_checkpoint,
                                                           named):
    path, h, _ = base
    with pytest.raises(ValueError, match=named):
        build_network(method, level, path if with_checkpoint else None, h, seed=0)


def test_checkpoint_of_another_architecture_is_refused(base, tmp_path):
    path, h, base_sd = base
    foreign = dict(base_sd)
    foreign["conv_trunk.conv4.weight"] = torch.zeros(100, 64, 7, 7)
    del foreign["fc_value.bias"]
    foreign["fc_extra.weight"] = torch.zeros(3)
    bad = tmp_path / "foreign.pt"
    write_checkpoint(bad, foreign, {}, h)
    with pytest.raises(CheckpointError, match="another architecture") as err:
        build_network("finetune", "2", bad, h, seed=0)
    for name in ("conv_trunk.conv4.weight", "fc_value.bias", "fc_extra.weight"):
        assert name in str(err.value)


def test_checkpoint_with_another_configuration_hash_is_refused(base):
    path, h, _ = base
    with pytest.raises(CheckpointError, match=f"{h}.*0123456789ab"):
        build_network("finetune", "2", path, "0123456789ab", seed=0)


def test_truncated_checkpoint_is_refused(base, tmp_path):
    path, h, _ = base
    cut = tmp_path / "cut.pt"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="truncated or not a shipcolav checkpoint") as err:
        build_network("finetune", "1", cut, h, seed=0)
    assert str(cut) in str(err.value)
    garbage = tmp_path / "garbage.pt"
    garbage.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="truncated or not a shipcolav checkpoint"):
        load_checkpoint(garbage)


def test_bare_state_dict_and_missing_file_are_refused(base, tmp_path):
    _, _, base_sd = base
    bare = tmp_path / "bare.pt"
    torch.save(base_sd, bare)
    with pytest.raises(CheckpointError, match="not a shipcolav checkpoint"):
        load_checkpoint(bare)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "absent.pt")


def test_stale_base_is_refused_when_the_configuration_changed(base, tmp_path):
    """prepare_config recomputes the base's hash from its stored configuration with the current
    code: a base trained under other settings (here: a stored hash that no longer matches) is
    refused before anything is trained."""
    path, h, base_sd = base
    cfg = DQNConfig(case="case1", method="finetune", level="3", checkpoint=str(path))
    assert prepare_config(cfg).base_config_hash == h
    stale = tmp_path / "stale.pt"
    write_checkpoint(stale, base_sd, DQNConfig(episodes=7).to_dict(), "ffffffffffff")
    with pytest.raises(CheckpointError, match="ffffffffffff"):
        prepare_config(dataclasses.replace(cfg, checkpoint=str(stale)))
