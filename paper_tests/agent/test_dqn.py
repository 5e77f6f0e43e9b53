"""The learner, tested by behaviour (§3.2; Mnih et al. 2015), not by comparing the code with itself.

* ``td_update`` against a hand-worked minibatch: the TD target, the terminal mask, which network
  each side of the target comes from, the Huber loss and the step it takes;
* exploration: the share of random actions is epsilon (binomial bounds), in ``choose_action`` and
  in a whole run of ``train``;
* the target network equals the online network exactly at each sync and differs between syncs;
* feature extraction: after real gradient steps the frozen layers are the base network's, bit for
  bit, and every other layer has moved.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from torch import nn

from _q_tables import BATCH, ONLINE, TARGET, QTable
from shipcolav import paths
from shipcolav.agent import dqn, transfer
from shipcolav.agent.checkpoint import prepare_config
from shipcolav.agent.dqn import choose_action, td_update
from shipcolav.agent.network import N_ACTIONS, QNetwork, layer_parameters
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig

# --- td_update, worked by hand -----------------------------------------------------------------


def _hand_worked(gamma: float = 0.99, scale: float = 0.01) -> tuple[list[float], float]:
    """Targets and Huber loss (delta 1) of BATCH, written out."""
    target_a = 100.0 * scale + gamma * 2.0   # max_a' Q_target(1, a') = 2; 2.98
    target_b = -200.0 * scale                # terminal: no bootstrap; -2.0
    errors = [0.5 - target_a, 3.0 - target_b]  # -2.48, 5.0: both beyond delta = 1

    def huber(e: float) -> float:
        return 0.5 * e * e if abs(e) <= 1.0 else abs(e) - 0.5

    return [target_a, target_b], sum(huber(e) for e in errors) / 2


def test_td_update_matches_the_hand_worked_targets_and_loss() -> None:
    online, target = QTable(ONLINE), QTable(TARGET)
    before_target = target.q.detach().clone()
    optimizer = torch.optim.SGD(online.parameters(), lr=1.0)
    loss = td_update(online, target, optimizer, list(online.parameters()), BATCH, DQNConfig())
    (target_a, target_b), expected = _hand_worked()
    assert (target_a, target_b) == pytest.approx((2.98, -2.0))
    assert loss == pytest.approx(expected, rel=1e-6)  # (1.98 + 4.5) / 2 = 3.24
    assert expected == pytest.approx(3.24)
    # What the breaks would give instead: each is another number.
    mse = ((0.5 - 2.98) ** 2 + 5.0 ** 2) / 2
    no_mask = (abs(0.5 - 2.98) - 0.5 + abs(3.0 - (-2.0 + 0.99 * 5.0)) - 0.5) / 2
    online_bootstrap = (abs(0.5 - (1.0 + 0.99 * 3.0)) - 0.5 + 4.5) / 2
    half_gamma = (abs(0.5 - (1.0 + 0.5 * 2.0)) - 0.5 + 4.5) / 2
    for wrong in (mse, no_mask, online_bootstrap, half_gamma):
        assert abs(loss - wrong) > 0.05, wrong
    # The step: the Huber gradient is sign(error) * delta / batch = -/+0.5 on the two Q(s, a)
    # read, nothing else moves, and the target network is untouched (no gradient reaches it).
    q = online.q.detach()
    assert q[0, 2].item() == pytest.approx(0.5 + 0.5)
    assert q[1, 0].item() == pytest.approx(3.0 - 0.5)
    changed = (q != torch.tensor(ONLINE)).nonzero().tolist()
    assert changed == [[0, 2], [1, 0]]
    assert torch.equal(target.q.detach(), before_target) and target.q.grad is None


def test_td_update_uses_the_configured_discount_and_reward_scale() -> None:
    for gamma, scale in ((0.5, 0.01), (0.99, 0.02)):
        online, target = QTable(ONLINE), QTable(TARGET)
        optimizer = torch.optim.SGD(online.parameters(), lr=0.0)
        cfg = DQNConfig(gamma=gamma, reward_scale=scale)
        loss = td_update(online, target, optimizer, list(online.parameters()), BATCH, cfg)
        assert loss == pytest.approx(_hand_worked(gamma, scale)[1], rel=1e-6), (gamma, scale)


# --- Exploration --------------------------------------------------------------------------------


class CountingNet(nn.Module):
    """Always prefers action 3 and counts the frames it is asked about."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        self.calls += obs.shape[0]
        q = torch.zeros((obs.shape[0], N_ACTIONS))
        q[:, 3] = 1.0
        return q


def _binomial_bounds(n: int, p: float, z: float = 4.5) -> tuple[float, float]:
    sd = math.sqrt(n * p * (1 - p))
    return n * p - z * sd - 1e-9, n * p + z * sd + 1e-9


@pytest.mark.parametrize("epsilon", [1.0, 0.5, 0.05])
def test_the_share_of_random_actions_is_epsilon(epsilon: float) -> None:
    n = 4000
    net, rng = CountingNet(), np.random.default_rng(7)
    obs = np.zeros((84, 84, 3), np.uint8)
    actions = [choose_action(net, obs, epsilon, rng) for _ in range(n)]
    random_choices = n - net.calls
    low, high = _binomial_bounds(n, epsilon)
    assert low <= random_choices <= high, (epsilon, random_choices)
    # Random actions are uniform over Table 1's seven; greedy ones are the argmax (3).
    counts = np.bincount(actions, minlength=N_ACTIONS)
    for a in range(N_ACTIONS):
        expected = n * (epsilon / N_ACTIONS + (1 - epsilon) * (a == 3))
        lo, hi = _binomial_bounds(n, expected / n)
        assert lo <= counts[a] <= hi, (epsilon, a, counts)


def _counting_build(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Make ``train`` build its Q-network with a hook counting batch-1 (action-choice) calls."""
    calls: list[int] = []
    real = transfer.build_network

    def build(*args, **kwargs):
        net = real(*args, **kwargs)
        net.register_forward_hook(
            lambda _m, inputs, _out: calls.append(1) if inputs[0].shape[0] == 1 else None)
        return net

    monkeypatch.setattr(transfer, "build_network", build)
    return calls


def test_a_training_run_explores_at_its_epsilon(tmp_path, monkeypatch) -> None:
    calls = _counting_build(monkeypatch)
    cfg = DQNConfig(episodes=30, epsilon_start=0.5, epsilon_end=0.5, learning_starts=10_000)
    run = dqn.train(cfg, tmp_path, progress=False)
    decisions = json.loads((run / results.RESULT_FILE).read_text())["decisions"]
    low, high = _binomial_bounds(decisions, 0.5)
    assert low <= decisions - len(calls) <= high, (decisions, len(calls))


# --- Truncation ---------------------------------------------------------------------------------


def test_a_time_limit_truncation_is_stored_as_not_terminal(tmp_path, monkeypatch) -> None:
    """A timeout ends the episode but not the task: its transition goes into the replay memory as
    not terminal, so its target bootstraps from s' (``train``'s ``replay.add``). The time limit
    is cut to 40 s so that every episode times out, whatever the CPU's kernels make of a run."""
    from shipcolav.agent.replay import ReplayBuffer
    from shipcolav.sim import config as sim_config

    monkeypatch.setattr(sim_config, "TIME_LIMIT", 40.0)
    stored: list[bool] = []
    real_add = ReplayBuffer.add

    def spy(self, obs, action, reward, next_obs, terminated):
        stored.append(bool(terminated))
        return real_add(self, obs, action, reward, next_obs, terminated)

    monkeypatch.setattr(ReplayBuffer, "add", spy)
    cfg = DQNConfig(episodes=2, learning_starts=10_000)
    run = dqn.train(cfg, tmp_path, progress=False)
    rows = (run / results.CURVE_FILE).read_text(encoding="utf-8").splitlines()[1:]
    assert [row.split(",")[4] for row in rows] == ["timeout", "timeout"]
    assert stored and not any(stored), "a truncated transition was stored as terminal"


# --- The target network -------------------------------------------------------------------------


def _flat(net: nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten().clone() for p in net.parameters()])


def test_the_target_network_is_the_online_network_at_each_sync_and_only_then(
        tmp_path, monkeypatch) -> None:
    learning_starts, sync = 4, 3
    seen: list[tuple[torch.Tensor, torch.Tensor]] = []  # (online, target) before each step
    real = dqn.td_update

    def spy(q_network, target_network, *args, **kwargs):
        seen.append((_flat(q_network), _flat(target_network)))
        return real(q_network, target_network, *args, **kwargs)

    monkeypatch.setattr(dqn, "td_update", spy)
    cfg = DQNConfig(episodes=6, batch_size=4, learning_starts=learning_starts, target_sync=sync,
                    learning_rate=1e-3)
    dqn.train(cfg, tmp_path, progress=False)
    assert len(seen) > 4 * sync, "too few gradient steps to see several syncs"
    # Call k (0-based) is the step of decision d = learning_starts + 1 + k; before it, the online
    # network is as after decision d - 1 and the target as at the last sync s <= d - 1, i.e. as
    # the online network before the step of decision s + 1 (or untrained, if s + 1 is earlier).
    for k, (online, target) in enumerate(seen):
        d = learning_starts + 1 + k
        s = sync * ((d - 1) // sync)
        synced_from = seen[max(0, s + 1 - (learning_starts + 1))][0]
        assert torch.equal(target, synced_from), f"decision {d}: target is not the sync of {s}"
        if s != d - 1 and s >= learning_starts + 1:
            assert not torch.equal(target, online), f"decision {d}: target moved between syncs"


# --- Feature extraction after real learning -----------------------------------------------------


@pytest.mark.data
@pytest.mark.parametrize(("method", "level"), [("feature_extraction", "2"), ("finetune", "3")])
def test_transferred_layers_after_gradient_steps(tmp_path, method, level) -> None:
    if not paths.BASE_CHECKPOINT.exists():
        pytest.fail(f"{paths.BASE_CHECKPOINT} is missing: the base network is committed")
    cfg = DQNConfig(case="case2", method=method, level=level, checkpoint=str(paths.BASE_CHECKPOINT),
                    episodes=8, batch_size=8, learning_starts=8, learning_rate=1e-3)
    run = dqn.train(cfg, tmp_path, progress=False)
    decisions = json.loads((run / results.RESULT_FILE).read_text())["decisions"]
    assert decisions > cfg.learning_starts + 10, "the run must take gradient steps"
    trained = torch.load(run / results.MODEL_FILE, weights_only=True)["state_dict"]
    base = torch.load(paths.BASE_CHECKPOINT, weights_only=True)["state_dict"]
    cfg = prepare_config(cfg)
    initial = transfer.build_network(method, level, cfg.checkpoint, cfg.base_config_hash,
                                     cfg.seed).state_dict()
    transferred = set(layer_parameters(QNetwork(), level))
    for name in base:
        if name in transferred:
            assert torch.equal(initial[name], base[name]), f"{name} was not transferred"
        if name in transferred and method == "feature_extraction":
            assert torch.equal(trained[name], base[name]), f"frozen {name} changed"
        else:
            assert not torch.equal(trained[name], initial[name]), f"{name} did not move"
