"""bf16 (the bf16 reading): the precision setting, its identity and its refusal on a CPU without
bf16; the bf16 network computes the fp32 one to bf16 rounding, keeps fp32 masters and frozen layers;
and the claim that bf16 does not change the base case, recomputed from the stored runs.

Speed is not tested here (benchmarks/bf16.py measures it); bit-identity, a bf16 run trained twice
and the bf16 golden replay included, is study/test_golden.py's.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from _scripts import load_script
from shipcolav import cli, paths
from shipcolav.agent import bf16, dqn, network, transfer
from shipcolav.agent.bf16 import bf16_weights
from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.network import QNetwork
from shipcolav.agent.replay import Batch
from shipcolav.runs import identity, results
from shipcolav.runs.run_config import PRECISIONS, DQNConfig, config_hash
from shipcolav.study import grid_plan

needs_bf16 = pytest.mark.skipif(bf16.bf16_unavailable() is not None,
                                reason=f"no bf16 on this machine: {bf16.bf16_unavailable()}")
TINY = DQNConfig(case="base", seed=3, episodes=3, learning_starts=4, batch_size=4,
                 precision="bf16")


@pytest.fixture
def no_bf16_cpu(monkeypatch):
    """A CPU with AVX2 and nothing of bf16, as torch's cpuinfo would report it."""
    monkeypatch.setattr(torch.cpu, "get_capabilities",
                        lambda: {"cpu_name": "Old Xeon", "avx2": True, "avx512_f": True})


def perturbed_network(seed: int = 0) -> QNetwork:
    """A QNetwork with nonzero biases and weights off their initialisation."""
    torch.manual_seed(seed)
    net = QNetwork()
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.02 * torch.randn_like(p))
    return net


def frames(n: int, seed: int = 0) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    return torch.from_numpy(rng.integers(0, 256, size=(n, 84, 84, 3), dtype=np.uint8))


# --- The setting ------------------------------------------------------------------------------


def test_precision_is_fp32_unless_asked_and_an_unknown_one_is_refused_by_name():
    assert DQNConfig().precision == "fp32"
    assert PRECISIONS == ("fp32", "bf16")
    with pytest.raises(ValueError, match="'fp16'"):
        DQNConfig(precision="fp16")
    with pytest.raises(ValueError, match="'tf32'"):
        dqn.check_precision("tf32")


def test_precision_changes_the_hash_only_away_from_fp32():
    cfg = DQNConfig(episodes=40)
    values = dataclasses.asdict(cfg)
    without = {k: v for k, v in values.items() if k != "precision"}
    assert identity.HASH_OMITTED_AT["precision"] == "fp32"
    assert config_hash(cfg) == identity.config_hash(without) == identity.config_hash(values)
    assert config_hash(dataclasses.replace(cfg, precision="bf16")) != config_hash(cfg)
    # fp32 configurations are stored as before the field existed; bf16 ones say so.
    assert "precision" not in cfg.to_dict()
    assert dataclasses.replace(cfg, precision="bf16").to_dict()["precision"] == "bf16"
    for c in (cfg, dataclasses.replace(cfg, precision="bf16")):
        assert DQNConfig.from_dict(c.to_dict()) == c


@pytest.mark.data
def test_the_stored_base_run_is_still_an_fp32_run_of_its_hash():
    stored = json.loads((paths.PAPER_DATA / "base" / results.CONFIG_FILE).read_text())
    cfg = DQNConfig.from_dict(stored["config"])
    assert cfg.precision == "fp32"
    assert config_hash(cfg) == stored["config_hash"]


def test_the_cli_and_the_grid_take_the_precision():
    fields = {f.name: f for f in dataclasses.fields(DQNConfig)}
    assert fields["precision"].metadata["help"].startswith("our choice: ")
    assert fields["precision"].metadata["choices"] == PRECISIONS
    args = cli.build_parser().parse_args(["train", "--out", "x", "--precision", "bf16"])
    assert args.precision == "bf16"
    profile = grid_plan.get_profile("smoke")
    spec = grid_plan.RunSpec("case2", "finetune", "3", 0)
    assert grid_plan.make_config(spec, profile, Path("base.pt")).precision == "fp32"
    bf16 = dataclasses.replace(profile, precision="bf16")
    assert grid_plan.make_config(spec, bf16, Path("base.pt")).precision == "bf16"
    assert grid_plan.make_config(grid_plan.RunSpec("base", "baseline", "0", 1), bf16,
                            Path("base.pt")).precision == "bf16"


def test_a_bf16_grid_never_writes_into_the_fp32_folder(capsys):
    for argv in (["--precision", "bf16"],
                 ["--precision", "bf16", "--out", str(paths.profile_data("paper"))]):
        with pytest.raises(SystemExit) as exc:
            cli.main(["grid", *argv])
        assert exc.value.code == 2
        assert "--out of its own" in capsys.readouterr().err


# --- A CPU without bf16 -----------------------------------------------------------------------


def test_a_cpu_without_bf16_refuses_bf16_in_one_line(no_bf16_cpu, tmp_path, capsys):
    assert "neither AMX-BF16 nor AVX512-BF16" in bf16.bf16_unavailable()
    dqn.check_precision("fp32")  # fp32 runs anywhere
    with pytest.raises(ValueError) as exc:
        dqn.check_precision("bf16")
    message = str(exc.value)
    assert "\n" not in message and "bf16" in message and "Old Xeon" in message

    with pytest.raises(ValueError, match="bf16"):
        dqn.train(dataclasses.replace(TINY), tmp_path / "lib", progress=False)
    assert not (tmp_path / "lib").exists()

    code = cli.main(["train", "--out", str(tmp_path / "cli"), "--precision", "bf16",
                     "--episodes", "2", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert "bf16" in err and not (tmp_path / "cli").exists()

    code = cli.main(["grid", "--profile", "smoke", "--precision", "bf16", "--cases", "base",
                      "--out", str(tmp_path / "grid")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "bf16" in err
    assert not (tmp_path / "grid").exists()


# --- The bf16 network -------------------------------------------------------------------------


@needs_bf16
def test_the_bf16_network_is_the_fp32_one_to_bf16_rounding():
    net = perturbed_network()
    obs = frames(8)
    with torch.no_grad():
        reference = net(obs)
        ours = bf16_weights(net).forward(obs)
        one = torch.cat([bf16_weights(net).forward(obs[i:i + 1]) for i in range(8)])
    assert ours.dtype == torch.float32 and ours.shape == (8, network.N_ACTIONS)
    scale = reference.abs().max()
    # bf16 keeps 8 significant bits: a few parts in a thousand after four layers.
    assert (ours - reference).abs().max() < 0.02 * scale
    assert (one - reference).abs().max() < 0.02 * scale  # the batch-1 (greedy) path too


@needs_bf16
def test_bf16_gradients_point_where_the_fp32_ones_do():
    net = perturbed_network(1)
    obs = frames(16, seed=1)
    weights = torch.randn(16, network.N_ACTIONS, generator=torch.Generator().manual_seed(0))
    (net(obs) * weights).sum().backward()
    leaves = bf16_weights(net).leaves_of(list(net.parameters()))
    grads = torch.autograd.grad((bf16_weights(net).forward(obs) * weights).sum(), leaves)
    for (name, p), g in zip(net.named_parameters(), grads, strict=True):
        cosine = torch.nn.functional.cosine_similarity(p.grad.flatten(), g.float().flatten(), 0)
        assert cosine > 0.99, name


@needs_bf16
def test_the_bf16_copies_follow_their_masters():
    net = perturbed_network(2)
    copies = bf16_weights(net)
    assert bf16_weights(net) is copies
    first = copies.tensors()
    names = [n for n, _ in net.named_parameters()]
    for name, p, c in zip(names, net.parameters(), first, strict=True):
        if name.startswith(("fc_value", "fc_advantage")):
            assert c is p  # the head computes in fp32 on the master
        else:
            assert c.dtype == torch.bfloat16 and torch.equal(c, p.detach().to(torch.bfloat16))
    other = perturbed_network(3)
    net.load_state_dict(other.state_dict())  # a target sync: version counters move
    assert torch.equal(copies.tensors()[0], other.conv_trunk.conv1.weight.to(torch.bfloat16))
    with torch.no_grad():
        torch._foreach_add_(list(net.parameters()), 1.0)  # bumps the counters too
    assert torch.equal(copies.tensors()[6], net.conv_trunk.conv4.weight.to(torch.bfloat16))
    net.conv_trunk.conv1.requires_grad_(False)  # frozen after the copies were made
    assert not copies.tensors()[0].requires_grad and copies.tensors()[2].requires_grad


def _batch(n: int = 4, seed: int = 0) -> Batch:
    rng = np.random.default_rng(seed)
    return Batch(frames(n, seed).numpy(), rng.integers(0, 7, n).astype(np.int64),
                 rng.normal(0, 100, n).astype(np.float32), frames(n, seed + 1).numpy(),
                 np.array([False, True, False, False][:n]))


@needs_bf16
def test_a_bf16_step_updates_fp32_masters_and_leaves_frozen_layers_alone(tmp_path):
    base = tmp_path / "base.pt"
    cfg0 = DQNConfig(episodes=5)
    write_checkpoint(base, perturbed_network(4).state_dict(), cfg0.to_dict(),
                             config_hash(cfg0))
    q = transfer.build_network("feature_extraction", "2", base, config_hash(cfg0), seed=0)
    cfg = DQNConfig(case="case1", method="feature_extraction", level="2",
                    checkpoint=str(base), precision="bf16")
    bf16.prepare_network(q)
    target = copy.deepcopy(q).requires_grad_(False)
    trainable = transfer.trainable_parameters(q)
    optimizer = dqn.make_optimizer(trainable, cfg)
    before = {k: v.clone() for k, v in q.state_dict().items()}
    for step in range(3):
        loss = bf16.td_update(q, target, optimizer, trainable, _batch(seed=step), cfg, dqn.td_loss)
        assert np.isfinite(loss)
    after = q.state_dict()
    frozen = set(transfer.frozen_parameter_names(q))
    assert frozen == {f"conv_trunk.conv{i}.{w}" for i in (1, 2) for w in ("weight", "bias")}
    for name, value in after.items():
        assert value.dtype == torch.float32, name
        assert torch.equal(value, before[name]) == (name in frozen), name
    for state in optimizer.state.values():
        assert state["exp_avg"].dtype == state["exp_avg_sq"].dtype == torch.float32
    # the next greedy action and step see the updated weights, not the stale copies
    assert torch.equal(bf16_weights(q).tensors()[4], q.conv_trunk.conv3.weight.to(torch.bfloat16))


# --- The claim: bf16 does not change the base case ---------------------------------------------


def _bf16_base_script():
    return load_script("bf16_base", register=True)


@pytest.mark.data
def test_bf16_is_equivalent_to_fp32_in_the_base_case_recomputed_from_the_stored_runs():
    script = _bf16_base_script()
    s = script.summary()  # exits naming the run if any is missing, unfinished or mismatched
    assert s["seeds"] == list(range(10))
    stored = (paths.PAPER_DATA / script.REPORT).read_text(encoding="utf-8")
    assert stored == script.markdown(s), "rerun replication/bf16_base.py"
    margin = script.study_statistics.EQUIVALENCE_MARGIN
    for statistic in ("final_mean", "auc"):  # the claim: equivalent within the margin (TOST)
        comparison = s["comparisons"][statistic]
        low, high = comparison["ci90"]
        assert comparison["verdict"] == "equivalent" and -margin < low <= high < margin
    # ... and what README says besides: one seed's greedy policy (8) collides in bf16, no
    # detectable difference in the goal counts, and bf16 ends ~50 lower (Welch p ~0.06).
    assert (s["goals"]["fp32"], s["goals"]["bf16"]) == (10, 9) and s["goals_p"] > 0.5
    assert s["outcomes_differ"] == {8: ("goal", "collision")}
    assert -60 < s["comparisons"]["final_mean"]["contrast"].estimate < -40


def test_a_reading_in_bf16_is_refused_in_one_line_too(no_bf16_cpu, tmp_path, capsys):
    from shipcolav import readings

    reading = readings.get_reading("bf16")  # registered before its runs
    assert reading is not None and reading.dqn["precision"] == "bf16"
    code = cli.main(["grid", "--profile", "smoke", "--reading", "bf16", "--out",
                     str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "bf16" in err
    assert not (tmp_path / "r").exists()


# --- The grid: is bf16 harmless for the study? (docs/guide/performance.md, pre-registered) --------


def _bf16_grid_script():
    return load_script("bf16_grid", register=True)


def test_the_chance_bound_is_the_pre_registered_one():
    """'at 40 cells: at most 4 of them': 4 differing cells of 40 pass, 5 do not."""
    script = _bf16_grid_script()
    alpha = script.study_statistics.ALPHA
    assert script.chance_p(4, 40) >= alpha > script.chance_p(5, 40)
    assert script.chance_p(0, 40) == 1.0


@pytest.mark.data
def test_the_stored_bf16_grid_comparison_is_what_data_gives():
    """data/bf16_grid.md recomputed from data/ and data/readings/bf16/ (the lines still
    training listed as pending, never averaged over the seeds that exist)."""
    script = _bf16_grid_script()
    reference = script.load.load_study()
    bf16 = script.load.load_reading("bf16", partial=True)
    cells = script.cells(reference, bf16)
    assert len(cells) == 40 * len(script.STATISTICS)
    stored = script.REPORT.read_text(encoding="utf-8")
    assert stored == script.markdown(cells), "data/bf16_grid.md is stale: rerun " \
        "replication/bf16_grid.py"
    pending = {(c.case, c.method, c.level) for c in cells if c.contrast is None}
    assert pending == {key for key in bf16.missing} | (
        {(case, m, lv) for case in script.TARGET_CASES for m, lv in
         script.architecture.CONFIGURATIONS} - set(bf16.curves) - set(bf16.missing))
    assert ("Verdict: pending" in stored) == bool(pending)
    # docs/record/results.md's prose (replication/templates/results.md) says what the verdict is
    results = (paths.REPO_ROOT / "docs" / "record" / "results.md").read_text(encoding="utf-8")
    assert ("counts as harmless" in results) == ("**Verdict: harmless" in stored)
