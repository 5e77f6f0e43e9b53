"""Greedy-policy rollouts of a trained Q-network: outcomes, returns and the ships' paths (Fig. 4).

The result is a JSON-ready dict::

    model, model_config_hash, case, episodes, seed
    outcomes       {outcome: count} over the episodes (goal, collision, timeout, off_chart)
    returns        [cumulated unscaled reward per episode]
    rollouts       one per episode: return, outcome, decisions, sim_steps,
                   own_ship     [[x_north, y_east], ...] at the start and after every decision (m)
                   target_ships [[[x, y], ...] per target ship], sampled at the same instants

Positions come from ``info["own_ship"]`` and ``info["target_ships"]`` of ``reset`` and ``step``
(``rollout.Episode``); :func:`greedy_episode` is the same episode as a run's greedy.json holds it.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from shipcolav import readings
from shipcolav.agent.checkpoint import load_checkpoint, stored_network_of
from shipcolav.agent.network import QNetwork, network_class
from shipcolav.runs import results
from shipcolav.sim.rollout import Episode, Policy


def load_q_network(model_path: str | os.PathLike) -> tuple[QNetwork, dict[str, Any]]:
    """The Q-network of a ``shipcolav-qnet-v1`` checkpoint (the class its configuration names),
    in eval mode, and the checkpoint."""
    checkpoint = load_checkpoint(model_path)
    q_network = network_class(stored_network_of(checkpoint))()
    q_network.load_state_dict(checkpoint["state_dict"])
    q_network.eval()
    return q_network, checkpoint


def greedy_policy(q_network: torch.nn.Module) -> Policy:
    """argmax_a Q(obs, a) of ``q_network`` on one (84, 84, 3) uint8 frame (ties: the lowest
    index), the frame copied into one reused (1, 84, 84, 3) input."""
    obs_tensor: torch.Tensor | None = None

    def policy(obs: np.ndarray) -> int:
        nonlocal obs_tensor
        if obs_tensor is None:
            obs_tensor = torch.empty((1, *obs.shape), dtype=torch.uint8)
        obs_tensor.numpy()[0] = obs
        with torch.no_grad():
            return int(q_network(obs_tensor).argmax(dim=1))

    return policy


def _summary(episode: Episode) -> dict[str, Any]:
    return {"return": episode.episode_return, "outcome": episode.outcome,
            "decisions": episode.decisions, "sim_steps": episode.sim_steps,
            "own_ship": episode.own_path, "target_ships": episode.target_paths}


def evaluate(model_path: str | os.PathLike, case: Any, episodes: int, seed: int = 0,
             reading: str = "reference") -> dict:
    """Run the greedy policy of ``model_path`` for ``episodes`` episodes of ``case``.

    Args:
        model_path: a ``shipcolav-qnet-v1`` checkpoint (``model.pt`` of a run).
        case: a built-in case's name or a checked description (``encounters.CaseSpec``, as
            ``cases.case_files.case_argument`` reads a case file).
        episodes: number of episodes.
        seed: passed to the first ``env.reset``.
        reading: the reading whose simulator the episodes run in (``shipcolav.readings``).

    Returns:
        The dict described in the module docstring.
    """
    from shipcolav.sim.env import ShipEnv

    q_network, checkpoint = load_q_network(model_path)
    policy = greedy_policy(q_network)
    env = ShipEnv(case=case, **readings.env_kwargs(reading))
    rollouts = [_summary(Episode(env, policy, seed if episode == 0 else None).run())
                for episode in range(episodes)]
    env.close()

    outcomes: dict[str, int] = {}
    for r in rollouts:
        key = "none" if r["outcome"] is None else str(r["outcome"])
        outcomes[key] = outcomes.get(key, 0) + 1
    return {
        "model": str(model_path),
        "model_config_hash": checkpoint["config_hash"],
        "case": case if isinstance(case, str) else case.name,
        "episodes": episodes,
        "seed": seed,
        "outcomes": outcomes,
        "returns": [r["return"] for r in rollouts],
        "mean_return": float(np.mean([r["return"] for r in rollouts])) if rollouts else None,
        "rollouts": rollouts,
    }


def greedy_episode(model_path: str | os.PathLike, case: str,
                   reading: str = "reference") -> results.Greedy:
    """The greedy episode of ``model_path`` in ``case`` (seed 0), as a run's greedy.json holds it
    (the environment and the policy are deterministic: one episode is the policy's whole
    behaviour)."""
    rollout = evaluate(model_path, case, episodes=1, reading=reading)["rollouts"][0]
    return results.Greedy(
        outcome=rollout["outcome"], episode_return=rollout["return"],
        decisions=rollout["decisions"], sim_steps=rollout["sim_steps"],
        own_path=np.asarray(rollout["own_ship"], dtype=float),
        target_paths=tuple(np.asarray(p, dtype=float) for p in rollout["target_ships"]))
