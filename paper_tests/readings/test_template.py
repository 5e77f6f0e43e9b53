"""The ``template`` reading: the Double-Dueling-DQN notebook's learner, pre-registered.

* its network (``network.TemplateQNetwork``): shapes, parameter count, no biases, which half of
  conv4 feeds which stream, the initialisation; bf16 within bf16's rounding of fp32; its
  checkpoints fit only a template network, and the paper's only a paper network;
* its learner: the Double-DQN target and the squared error worked by hand, the soft update's
  arithmetic, the per-decision epsilon schedule, and a short run that trains with them;
* its definition: every setting the notebook gives, its own hashes, its numbers (episode
  lengths, the schedule's course, the projected cost) from the measurements and data they cite;
* the grid and the study expect its episode count, not the profile's.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import statistics

import numpy as np
import pytest
import torch
from torch import nn

from _q_tables import BATCH, ONLINE, TARGET, QTable
from _scripts import load_script
from shipcolav import paths, readings
from shipcolav.agent import bf16, dqn, network, replay, transfer
from shipcolav.agent.checkpoint import CheckpointError, load_checkpoint, write_checkpoint
from shipcolav.agent.network import TemplateQNetwork, layer_parameters
from shipcolav.analysis import load
from shipcolav.architecture import N_ACTIONS, TRANSFER_LEVELS
from shipcolav.readings import template
from shipcolav.report import sections
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim.cases import CASE_NAMES, TARGET_CASES
from shipcolav.study import grid, grid_plan

TEMPLATE = readings.READINGS["template"]
readings_doc = load_script("readings_doc")  # docs/record/readings.md: the reading's reasons
BF16 = bf16.bf16_unavailable()

# --- The network --------------------------------------------------------------------------------


def _template(seed: int = 0) -> TemplateQNetwork:
    net = transfer.build_network("baseline", "0", None, None, seed, network="template")
    assert type(net) is TemplateQNetwork
    return net


def test_the_template_network_has_the_notebook_s_layers_and_no_bias() -> None:
    net = _template()
    shapes = {name: tuple(p.shape) for name, p in net.named_parameters()}
    assert shapes == {
        "conv_trunk.conv1.weight": (32, 3, 8, 8), "conv_trunk.conv2.weight": (64, 32, 4, 4),
        "conv_trunk.conv3.weight": (64, 64, 3, 3), "conv_trunk.conv4.weight": (200, 64, 7, 7),
        "fc_value.weight": (1, 100), "fc_advantage.weight": (N_ACTIONS, 100)}
    assert sum(p.numel() for p in net.parameters()) == (
        32 * 3 * 64 + 64 * 32 * 16 + 64 * 64 * 9 + 200 * 64 * 49 + 100 * 1 + 100 * 7) == 703_776
    assert not any("bias" in name for name in shapes)
    assert network.TEMPLATE_HALF == 100
    q = net(torch.zeros((5, 84, 84, 3), dtype=torch.uint8))
    assert q.shape == (5, N_ACTIONS)
    # Every transfer level selects the same layers as in the paper's network (weights only).
    for level, layers in TRANSFER_LEVELS.items():
        names = layer_parameters(net, level)
        assert {n.rsplit(".", 2)[-2] for n in names} == set(layers), level


def test_the_first_half_of_conv4_feeds_the_advantage_the_second_the_value() -> None:
    net = _template().eval()
    features = torch.rand(4, 200)
    with torch.no_grad():
        net.conv_trunk.forward = lambda images: features  # the head alone, on known features
        q = net(torch.zeros((4, 84, 84, 3), dtype=torch.uint8))
        advantage = features[:, :100] @ net.fc_advantage.weight.T
        value = features[:, 100:] @ net.fc_value.weight.T
    assert torch.allclose(q, value + advantage - advantage.mean(dim=1, keepdim=True), atol=1e-5)
    with torch.no_grad():  # the value reads only the second half: the first moves no V
        swapped = features.clone()
        swapped[:, 100:] = 0.0
        net.conv_trunk.forward = lambda images: swapped
        q_no_value = net(torch.zeros((4, 84, 84, 3), dtype=torch.uint8))
    assert torch.allclose(q - q_no_value, value.expand(-1, N_ACTIONS), atol=1e-5)


def test_the_template_initialisation_is_glorot_uniform_everywhere() -> None:
    net = _template(3)
    for layer in ("conv1", "conv2", "conv3", "conv4"):
        w = getattr(net.conv_trunk, layer).weight.detach()
        fan_in, fan_out = w[0].numel(), w.shape[0] * w[0, 0].numel()
        bound = math.sqrt(6.0 / (fan_in + fan_out))
        assert w.abs().max() <= bound and w.abs().max() > 0.95 * bound, layer
        assert w.std().item() == pytest.approx(bound / math.sqrt(3.0), rel=0.1), layer
    for layer, (fan_out, fan_in) in (("fc_advantage", (7, 100)), ("fc_value", (1, 100))):
        w = getattr(net, layer).weight.detach()  # xavier_init: U(-b, b), b = sqrt(6 / (in + out))
        assert tuple(w.shape) == (fan_out, fan_in), layer
        bound = math.sqrt(6.0 / (fan_in + fan_out))
        assert w.abs().max() <= bound and w.abs().max() > 0.9 * bound, layer
    assert not torch.equal(_template(3).fc_value.weight, _template(4).fc_value.weight)


@pytest.mark.skipif(BF16 is not None, reason=f"no bf16 on this machine: {BF16}")
def test_bf16_runs_the_template_network_within_bf16_rounding_of_fp32() -> None:
    net = bf16.prepare_network(_template(1))
    obs = torch.randint(0, 256, (32, 84, 84, 3), dtype=torch.uint8, generator=torch.Generator()
                        .manual_seed(0))
    weights = bf16.bf16_weights(net)
    with torch.no_grad():
        exact, rounded = net(obs), weights.forward(obs)
        single = weights.forward(obs[:1])
    scale = exact.abs().max().item()
    assert rounded.dtype == torch.float32
    assert (rounded - exact).abs().max().item() <= 0.02 * scale
    assert (single - exact[:1]).abs().max().item() <= 0.02 * scale
    # A soft update moves the target's masters; its bf16 copies follow at the next use.
    target = bf16.prepare_network(_template(2)).requires_grad_(False)
    before = bf16.bf16_weights(target).forward(obs[:4]).clone()
    dqn.soft_update(target, net, 0.5)
    with torch.no_grad():
        after = bf16.bf16_weights(target).forward(obs[:4])
        fresh = bf16.Bf16Weights(target).forward(obs[:4])
    assert not torch.equal(after, before) and torch.equal(after, fresh)


def test_a_checkpoint_loads_only_into_the_network_it_holds(tmp_path) -> None:
    template_cfg = DQNConfig(**{**TEMPLATE.dqn, "precision": "fp32"})
    paper_cfg = DQNConfig()
    paths_of = {}
    for name, net, cfg in (("template", _template(), template_cfg),
                           ("paper", transfer.build_network("baseline", "0", None, None, 0),
                            paper_cfg)):
        paths_of[name] = tmp_path / f"{name}.pt"
        write_checkpoint(paths_of[name], net.state_dict(), cfg.to_dict(), config_hash(cfg))
    assert load_checkpoint(paths_of["template"], network="template")
    assert load_checkpoint(paths_of["paper"], network="paper")
    with pytest.raises(CheckpointError, match="'template' network.*into a 'paper' network"):
        load_checkpoint(paths_of["template"], network="paper")
    with pytest.raises(CheckpointError, match="'paper' network.*into a 'template' network"):
        load_checkpoint(paths_of["paper"], network="template")
    with pytest.raises(CheckpointError, match="'paper' network.*into a 'template' network"):
        transfer.build_network("finetune", "2", paths_of["paper"], None, 0, network="template")
    with pytest.raises(CheckpointError, match="'template' network.*into a 'paper' network"):
        transfer.build_network("finetune", "2", paths_of["template"], None, 0)
    # A template state dict under a paper configuration: caught by the architecture check.
    mislabelled = tmp_path / "mislabelled.pt"
    write_checkpoint(mislabelled, _template().state_dict(), paper_cfg.to_dict(), "x")
    with pytest.raises(CheckpointError, match="another architecture than the 'paper' network"):
        load_checkpoint(mislabelled)
    # A template transfer copies the base's layers into a template network.
    net = transfer.build_network("finetune", "2", paths_of["template"], None, 5,
                                 network="template")
    stored = torch.load(paths_of["template"], weights_only=True)["state_dict"]
    assert torch.equal(net.conv_trunk.conv2.weight, stored["conv_trunk.conv2.weight"])
    assert not torch.equal(net.conv_trunk.conv3.weight, stored["conv_trunk.conv3.weight"])


# --- The learner ---------------------------------------------------------------------------------


LEARNER = {"double_dqn": True, "loss": "mse", "max_grad_norm": None}


def test_the_double_dqn_squared_error_matches_the_hand_worked_targets() -> None:
    online, target = QTable(ONLINE), QTable(TARGET)
    optimizer = torch.optim.SGD(online.parameters(), lr=1.0)
    cfg = DQNConfig(**LEARNER)
    loss = dqn.td_update(online, target, optimizer, list(online.parameters()), BATCH, cfg)
    target_a = 100.0 * 0.01 + 0.99 * 0.0  # a* = argmax_a Q_online(1, a) = 0; Q_target(1, 0) = 0
    target_b = -200.0 * 0.01  # terminal: no bootstrap
    expected = ((0.5 - target_a) ** 2 + (3.0 - target_b) ** 2) / 2
    assert (target_a, target_b, expected) == pytest.approx((1.0, -2.0, 12.625))
    assert loss == pytest.approx(expected, rel=1e-6)
    others = {"plain DQN + mse": ((0.5 - 2.98) ** 2 + 25.0) / 2,
              "double DQN + huber": (0.5 * 0.5 ** 2 + (5.0 - 0.5)) / 2}
    for name in ("plain DQN + mse", "double DQN + huber"):
        fields = {"double_dqn": False} if name.startswith("plain") else {"loss": "huber"}
        cfg_other = DQNConfig(**{**LEARNER, **fields})
        got = dqn.td_loss(QTable(ONLINE), QTable(TARGET), BATCH, cfg_other).item()
        assert got == pytest.approx(others[name], rel=1e-6) and abs(got - loss) > 1.0, name
    # The step: d(mse)/dQ(s, a) = (Q - target) on each of the two read, lr 1, no clip.
    q = online.q.detach()
    assert q[0, 2].item() == pytest.approx(0.5 - (0.5 - 1.0))
    assert q[1, 0].item() == pytest.approx(3.0 - (3.0 + 2.0))
    assert (q != torch.tensor(ONLINE)).nonzero().tolist() == [[0, 2], [1, 0]]
    assert torch.equal(target.q.detach(), torch.tensor(TARGET))


def test_without_max_grad_norm_the_gradient_is_not_clipped() -> None:
    online = QTable(ONLINE)
    optimizer = torch.optim.SGD(online.parameters(), lr=1.0)
    cfg = DQNConfig(**{**LEARNER, "max_grad_norm": 0.1})  # clipped: the step is 0.1 long
    dqn.td_update(online, QTable(TARGET), optimizer, list(online.parameters()), BATCH, cfg)
    moved = (online.q.detach() - torch.tensor(ONLINE)).norm().item()
    assert moved == pytest.approx(0.1, rel=1e-4)
    with pytest.raises(ValueError, match="max_grad_norm must be positive or None, got 0.0"):
        DQNConfig(max_grad_norm=0.0)


def test_the_soft_update_moves_the_target_by_tau_and_keeps_shared_weights_exact() -> None:
    target, online = QTable([[1.0, 0.1], [-4.0, 0.3]]), QTable([[2.0, 0.1], [0.0, 0.3]])
    target.requires_grad_(False)
    dqn.soft_update(target, online, 0.25)
    assert target.q.flatten().tolist() == pytest.approx([1.25, 0.1, -3.0, 0.3])
    # 0.001: 1 + 0.001 * (2 - 1); the shared 0.1 and 0.3 stay bit for bit (a frozen layer's)
    target, online = QTable([[1.0, 0.1], [-4.0, 0.3]]), QTable([[2.0, 0.1], [0.0, 0.3]])
    dqn.soft_update(target, online, 0.001)
    assert target.q[0, 0].item() == pytest.approx(1.001) and target.q[1, 0].item() == \
        pytest.approx(-3.996)
    assert target.q[0, 1].item() == online.q[0, 1].item()
    assert target.q[1, 1].item() == online.q[1, 1].item()
    assert torch.equal(online.q.detach(), torch.tensor([[2.0, 0.1], [0.0, 0.3]]))


def test_the_decisions_schedule_is_random_then_linear_then_constant() -> None:
    cfg = DQNConfig(**{k: TEMPLATE.dqn[k] for k in ("learning_starts", "epsilon_schedule",
                                                    "exploration_decisions", "epsilon_end")})
    eps = lambda d: dqn.epsilon_at_decision(d, cfg)  # noqa: E731
    assert [eps(d) for d in (1, 5_000, 10_000, 10_001)] == [1.0] * 4  # pre-training
    assert eps(10_002) == pytest.approx(1.0 - 0.9 / 10_000)  # one stepDrop per decision after
    assert eps(15_001) == pytest.approx(0.55)  # halfway
    assert eps(20_001) == pytest.approx(0.1) and eps(20_001 + 37) == pytest.approx(0.1)
    values = [eps(d) for d in range(1, 25_000, 97)]
    assert all(a >= b for a, b in zip(values, values[1:], strict=False))
    # The episodes schedule is the reference's, unchanged.
    assert dqn.epsilon_at(0, DQNConfig()) == 1.0
    with pytest.raises(ValueError, match="needs exploration_decisions, a positive integer, got "
                                         "None"):
        DQNConfig(epsilon_schedule="decisions")
    with pytest.raises(ValueError, match="exploration_decisions 10 needs epsilon_schedule"):
        DQNConfig(exploration_decisions=10)


@pytest.mark.parametrize("fields, message", [
    ({"network": "big"}, "unknown network 'big'"),
    ({"loss": "l1"}, "unknown loss 'l1'"),
    ({"double_dqn": 1}, "double_dqn must be True or False, got 1"),
    ({"target_update_tau": 0.0}, r"target_update_tau must lie in \(0, 1\] or be None, got 0.0"),
    ({"target_update_tau": 1.5}, "got 1.5"),
    ({"epsilon_schedule": "steps"}, "unknown epsilon_schedule 'steps'"),
    ({"epsilon_schedule": "decisions", "exploration_decisions": 0}, "got 0"),
])
def test_every_new_field_is_refused_in_one_line_naming_its_value(fields, message) -> None:
    with pytest.raises(ValueError, match=message) as caught:
        DQNConfig(**fields)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_a_short_template_run_trains_with_soft_updates(tmp_path, monkeypatch, precision) -> None:
    """The template's learner on the smoke profile's scale (2 episodes, learning from the 5th
    decision): a gradient step every 4 decisions, each followed by one soft update by tau, and
    no hard copy."""
    if precision == "bf16" and BF16 is not None:
        pytest.skip(f"no bf16 on this machine: {BF16}")
    steps, updates = [], []
    td_update, soft_update = dqn.td_update, dqn.soft_update

    def counting_step(*args, **kwargs):
        steps.append(1)
        return td_update(*args, **kwargs)

    def checking_update(target, online, tau):
        before = [p.detach().clone() for p in target.parameters()]
        soft_update(target, online, tau)
        for old, new, theta in zip(before, target.parameters(), online.parameters(), strict=True):
            assert torch.allclose(new, old + tau * (theta.detach() - old), atol=1e-7)
        updates.append(max((new - old).abs().max().item()
                           for old, new in zip(before, target.parameters(), strict=True)))

    monkeypatch.setattr(dqn, "td_update", counting_step)
    monkeypatch.setattr(dqn, "soft_update", checking_update)
    monkeypatch.setattr(nn.Module, "load_state_dict", lambda *a, **k: pytest.fail("hard copy"))
    smoke = grid_plan.PROFILES["smoke"]
    cfg = DQNConfig(**{**TEMPLATE.dqn, "precision": precision, "episodes": smoke.episodes,
                       "learning_starts": smoke.learning_starts, "exploration_decisions": 4})
    run = dqn.train(cfg, tmp_path, progress=False)
    decisions = json.loads((run / "result.json").read_text())["decisions"]
    expected = sum(d > cfg.learning_starts and d % 4 == 0 for d in range(1, decisions + 1))
    assert expected >= 1 and len(steps) == len(updates) == expected
    assert all(u > 0 for u in updates)  # the target moved, by tau of the gap (checked above)
    rows = list(csv.DictReader((run / "curve.csv").open()))
    assert float(rows[0]["epsilon"]) == 1.0
    config = json.loads((run / "config.json").read_text())["config"]
    assert config["network"] == "template" and config["target_update_tau"] == 0.001


# --- The definition ------------------------------------------------------------------------------


def test_the_reading_sets_every_setting_of_the_notebook() -> None:
    assert dict(TEMPLATE.dqn) == {
        "network": "template", "double_dqn": True, "loss": "mse", "target_update_tau": 0.001,
        "train_frequency": 4, "learning_starts": 10_000, "epsilon_schedule": "decisions",
        "exploration_decisions": 10_000, "epsilon_end": 0.1, "buffer_size": 50_000,
        "max_grad_norm": None, "precision": "bf16", "episodes": template.TEMPLATE_EPISODES}
    cfg = DQNConfig(reading="template", **TEMPLATE.dqn)
    # What the notebook shares with the reference stays: Adam 1e-4, batch 32, gamma 0.99, start 1.
    assert (cfg.learning_rate, cfg.batch_size, cfg.gamma, cfg.epsilon_start) == (
        1e-4, 32, 0.99, 1.0)
    assert (TEMPLATE.base, TEMPLATE.compare_with, TEMPLATE.cases, TEMPLATE.registered_cases) == (
        "retrain", "bf16", TARGET_CASES, ("case1", "case4"))
    assert TEMPLATE.omitted == () and TEMPLATE.reused_cases() == ()
    # Cases 2 and 3 were added under the registered definition: it still lists cases 1 and 4.
    assert TEMPLATE.definition()["cases"] == ["case1", "case4"]
    hashes = {config_hash(DQNConfig()), config_hash(DQNConfig(reading="bf16", precision="bf16")),
              config_hash(cfg), config_hash(dataclasses.replace(cfg, case="case1"))}
    assert len(hashes) == 4
    assert config_hash(DQNConfig()) == "ee96ef8b0f20"  # the reference keeps its identity
    with pytest.raises(ValueError, match="sets loss = 'mse'"):
        DQNConfig(reading="template", **{**TEMPLATE.dqn, "loss": "huber"})
    text = " ".join((*TEMPLATE.changes, *readings_doc.reasons("template")))
    for words in ("Double-Dueling-DQN.ipynb", "biases_initializer=None", "tf.split(self.conv4,2,3)",
                  "xavier_init", "8e72b7e", "doubleQ", "tf.square", "tau = 0.001",
                  "update_freq = 4",
                  "pre_train_steps = 10000", "endE = 0.1", "annealing_steps", "buffer_size = 50000",
                  "not taken", "without replacement", "0-255", "TIME_LIMIT", "cases 1 and 4"):
        assert words in text, words
    assert "10,000" in text and f"{template.TEMPLATE_EPISODES:,}" in text


@pytest.mark.data
def test_the_reading_s_numbers_are_the_measurements_and_data_s() -> None:
    from shipcolav.sim.env import ShipEnv

    for case in CASE_NAMES:  # uniform random episode lengths, as TEMPLATE_RANDOM_... says
        env, rng, lengths = ShipEnv(case), np.random.default_rng(0), []
        for i in range(200):
            env.reset(seed=0 if i == 0 else None)
            n, done = 0, False
            while not done:
                _, _, terminated, truncated, _ = env.step(int(rng.integers(N_ACTIONS)))
                n, done = n + 1, terminated or truncated
            lengths.append(n)
        env.close()
        assert round(statistics.mean(lengths), 2) == template.TEMPLATE_RANDOM_EPISODE_DECISIONS[
            case], case
    last_fifth: dict[str, list[float]] = {case: [] for case in CASE_NAMES}
    steps = []
    for path in sorted(paths.PAPER_DATA.glob("runs/*/*/layers=*/seed=*/curve.csv")):
        decisions = [int(row["decisions"]) for row in csv.DictReader(path.open())]
        last_fifth[path.parts[-5]].append(statistics.mean(decisions[4 * len(decisions) // 5:]))
        steps.append(sum(decisions) - DQNConfig().learning_starts)
    for case in CASE_NAMES:
        assert round(statistics.mean(last_fifth[case]), 2) == \
            template.TEMPLATE_LEARNED_EPISODE_DECISIONS[case], case
    assert (len(steps), statistics.median(steps), min(steps), max(steps)) == (
        410, 1_813.5, 1_232, 4_213)  # gradient steps of the reference runs, as the text says
    text = " ".join(readings_doc.reasons("template"))
    assert "a median of 1,814 (1,232 to 4,213) in the 410 reference runs" in text
    # ~2.1 GB when full
    assert 50_000 * replay.BYTES_PER_TRANSITION / 1e9 == pytest.approx(2.1, abs=0.05)


def test_the_cost_model_projects_the_settings_it_is_given_and_imports_nothing() -> None:
    """``template_schedule`` reads the DQN settings it is handed (no reading looked up: the
    module below the readings imports nothing of the package)."""
    import ast

    assert template.TEMPLATE_DQN == dict(TEMPLATE.dqn)
    assert TEMPLATE.registered_cases == template.TEMPLATE_CASES
    course = template.template_schedule("case4", TEMPLATE.dqn)
    sooner = template.template_schedule("case4", {**TEMPLATE.dqn, "learning_starts": 5_000})
    assert sooner["random_episodes"] == pytest.approx(course["random_episodes"] / 2)
    assert sooner["settled_decisions"] > course["settled_decisions"]
    every = template.template_schedule("case4", {**TEMPLATE.dqn, "train_frequency": 1})
    assert every["gradient_steps"] == pytest.approx(4 * course["gradient_steps"])
    assert template.template_settled_decisions(30_000, {"learning_starts": 300,
                                                        "exploration_decisions": 0}) == 29_700
    tree = ast.parse((paths.REPO_ROOT / "src/shipcolav/readings/template.py").read_text())
    imported = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)] + [
        a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m and m.startswith("shipcolav")], imported


def test_the_registered_projection_of_the_episode_count_is_the_one_its_text_gives() -> None:
    """The projection the episode count was chosen by, at registration (cases 1 and 4). What the
    stored runs did is measured, not projected: ``test_the_stored_runs_settled_phase_is_reported``.
    """
    for case in ("base", *TEMPLATE.registered_cases):
        course = template.template_schedule(case, TEMPLATE.dqn)
        assert course["settled_decisions"] >= TEMPLATE.dqn["exploration_decisions"], case
        assert course["gradient_steps"] > 2 * 1_814, case  # the reference's median, twice over
    assert template.template_schedule("case4", TEMPLATE.dqn, 6000)["settled_decisions"] < 10_000
    assert template.template_schedule("case4", TEMPLATE.dqn, template.TEMPLATE_EPISODES - 500)[
        "settled_decisions"] < 10_000  # 7,000 is the round number that is enough
    # The reading's cost rule: the whole grid would pass 8 h, cases 1 and 4 do not.
    hours = {cases: template.template_grid_hours(cases, TEMPLATE.dqn)
             for cases in (TARGET_CASES, TEMPLATE.registered_cases)}
    assert hours[TARGET_CASES] > 8 > hours[TEMPLATE.registered_cases]
    text = readings_doc.projection()  # docs/record/readings.md's, test_readings checks
    assert f"~{hours[TARGET_CASES]:.1f} h" in text
    assert f"~{hours[TEMPLATE.registered_cases]:.1f} h" in text


@pytest.mark.data
def test_the_stored_runs_settled_phase_is_reported() -> None:
    """The promise of at least ``exploration_decisions`` decisions at epsilon 0.1, checked on the
    stored runs: data/readings/template/settled.csv and REPORT's section are what the runs give,
    and the count short of it is the one the runs give (76 of the 100 case-4 runs at the
    extension to cases 2 and 3), not the projection's none."""
    import csv
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "template_settled", paths.REPO_ROOT / "replication" / "template_settled.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rows = script.settled_rows(paths.PAPER_DATA)
    stored = (readings.results_root("template", paths.PAPER_DATA) / script.CSV_NAME).read_text(
        encoding="utf-8")
    assert stored == script.csv_text(rows)
    assert sections.block(paths.report_page("template"), script.MARKERS) == sections.on_page(
        "template", script.section(rows))
    by_case = {}
    for row in csv.DictReader(stored.splitlines()):
        by_case.setdefault(row["case"], []).append(int(row["settled"]))
    assert len(by_case["case4"]) == 100 and sum(v < 10_000 for v in by_case["case4"]) == 76
    assert all(v >= 10_000 for v in by_case["case1"] + by_case["base"])
    # The count is the schedule's: a run's decisions past the random phase and the annealing.
    cfg = DQNConfig(reading="template", **TEMPLATE.dqn)
    first = cfg.learning_starts + cfg.exploration_decisions + 1
    assert dqn.epsilon_at_decision(first - 1, cfg) > cfg.epsilon_end
    assert dqn.epsilon_at_decision(first, cfg) == cfg.epsilon_end
    assert template.template_settled_decisions(first - 1, TEMPLATE.dqn) == 0
    assert template.template_settled_decisions(first + 9, TEMPLATE.dqn) == 10


# --- The grid and the study -----------------------------------------------------------------------


def test_the_grid_runs_the_reading_s_episodes_not_the_profile_s(tmp_path, monkeypatch) -> None:
    profile = dataclasses.replace(grid_plan.PROFILES["paper"], reading="template")
    base = grid_plan.base_checkpoint(tmp_path)
    for spec in (grid_plan.RunSpec("base", "baseline", "0", 0),
                 grid_plan.RunSpec("case4", "finetune", "3", 2)):
        cfg = grid_plan.make_config(spec, profile, base)
        assert (cfg.episodes, cfg.reading, cfg.network) == (
            template.TEMPLATE_EPISODES, "template", "template")
    if BF16 is not None:
        pytest.skip(f"run_grid checks bf16 first: {BF16}")
    monkeypatch.setattr(grid, "in_parallel", lambda *args, **kwargs: [])
    summary = grid.run_grid("paper", tmp_path, jobs=1, cases=("base",), progress=False,
                            reading="template")
    assert summary["profile"]["episodes"] == summary["profile"]["base_episodes"] == \
        template.TEMPLATE_EPISODES
    stored = json.loads((tmp_path / "grid.json").read_text())["profile"]
    assert stored["episodes"] == template.TEMPLATE_EPISODES


def test_the_study_expects_the_reading_s_episodes_and_reuses_no_case(tmp_path,
                                                                    monkeypatch) -> None:
    from _fake_study import write_study

    short = dataclasses.replace(TEMPLATE, dqn={**TEMPLATE.dqn, "episodes": 3})
    monkeypatch.setitem(readings.READINGS, "template", short)
    reference = write_study(tmp_path / "data", seeds=(0, 1), episodes=5, profile="quick")
    write_study(tmp_path / "data" / "readings" / "template", seeds=(0, 1), episodes=3,
                cases=TEMPLATE.cases)  # no grid.json: the grid runner is still at work
    loaded = load.load_reading("template", reference_root=reference)
    assert loaded.grid.episodes == 3 and loaded.grid.seeds == (0, 1)
    assert {case for case, _, _ in loaded.runs} == set(TEMPLATE.cases)
    assert all(curves.shape == (2, 3) for curves in loaded.curves.values())


def test_with_runs_of_its_two_cases_the_claims_and_robustness_tables_still_work(
        tmp_path, monkeypatch) -> None:
    """A claim reading an omitted case is "not run" for the reading (never measured there, not
    merely pending), not an error; the reading's Figs. 7-8 rows are its own cases."""
    import matplotlib

    matplotlib.use("Agg")
    from _fake_study import write_study
    from shipcolav.analysis import claims, paper_claims, robustness
    from shipcolav.report import plotting

    # As registered: cases 1 and 4 run, cases 2 and 3 omitted (the machinery a reading that
    # leaves cases out still uses).
    short = dataclasses.replace(TEMPLATE, dqn={**TEMPLATE.dqn, "episodes": 6},
                                cases=("case1", "case4"), omitted=("case2", "case3"),
                                registered_cases=None)
    monkeypatch.setitem(readings.READINGS, "template", short)
    reference = write_study(tmp_path / "data", seeds=(0, 1), episodes=5, profile="quick")
    write_study(tmp_path / "data" / "readings" / "template", seeds=(0, 1), episodes=6,
                cases=short.cases, profile="paper")
    names = robustness.readings_with_runs(reference)
    assert names == ["reference", "template"]
    by_reading = robustness.load_readings(names, reference)
    assert (by_reading["template"].n_runs, by_reading["template"].grid.episodes) == (40, 6)
    results = {name: claims.evaluate(loaded, paper_claims.CLAIMS_V2)
               for name, loaded in by_reading.items()}
    for result in results["template"]:
        if robustness.claim_cases(result.claim) & {"case2", "case3"}:
            assert result.verdict == "not run", result.claim.id
        else:
            assert result.verdict != "pending", result.claim.id
    rows = robustness.classify(results)
    assert len(rows) == len(paper_claims.CLAIMS_V2)
    for case in short.cases:
        plotting.learning_curves(by_reading["template"], (case,), "template")


def test_train_with_reading_template_takes_every_setting_of_the_reading(tmp_path) -> None:
    from shipcolav import cli

    _, args = cli.parse(["train", "--reading", "template", "--out", str(tmp_path)])
    cfg = args.config()
    assert {name: getattr(cfg, name) for name in TEMPLATE.dqn} == dict(TEMPLATE.dqn)
    assert cfg.episodes == template.TEMPLATE_EPISODES and cfg.reading == "template"
    _, args = cli.parse(["train", "--out", str(tmp_path), "--epsilon-schedule", "decisions",
                         "--exploration-decisions", "50"])
    assert args.config().exploration_decisions == 50
