"""A hand-worked learner example shared by test_dqn.py and test_template.py: Q-"networks"
that read Q(s, .) from a table (states 0, 1, 2), and a two-transition batch.

Transition A: state 0, action 2, r = +100, s' = 1, not terminal.
Transition B: state 1, action 0, r = -200, s' = 2, terminal.
The online and target tables differ in every entry a bootstrap could read, so a target drawn from
the wrong network, or through the terminal transition, gives another loss. In s' = 1 the online
network prefers action 0 (3.0), the target network action 4 (2.0), so Double DQN
(Q_target(1, 0) = 0) and plain DQN (max Q_target(1, .) = 2) give other targets.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from shipcolav.agent.replay import Batch
from shipcolav.architecture import N_ACTIONS


class QTable(nn.Module):
    """Q(s, .) read from a table: the "network" of a hand-worked example."""

    def __init__(self, rows: list[list[float]]) -> None:
        super().__init__()
        self.q = nn.Parameter(torch.tensor(rows, dtype=torch.float32))

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        return self.q[states.long()]


def row(value_at: dict[int, float], default: float = 0.0) -> list[float]:
    """One state's Q-values over Table 1's actions: ``default`` except where ``value_at`` says."""
    return [value_at.get(a, default) for a in range(N_ACTIONS)]


ONLINE = [row({2: 0.5}), row({0: 3.0}), row({}, 10.0)]
TARGET = [row({}, -1.0), row({4: 2.0}, 0.0), row({}, 5.0)]
BATCH = Batch(
    obs=np.array([0, 1]), actions=np.array([2, 0]), rewards=np.array([100.0, -200.0], np.float32),
    next_obs=np.array([1, 2]), terminated=np.array([False, True]),
)
