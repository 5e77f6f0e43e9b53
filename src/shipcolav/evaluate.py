"""Greedy-policy rollouts of a trained Q-network: outcomes, returns and the ships' paths (Fig. 4).

The result is a JSON-ready dict::

    model, model_config_hash, case, episodes, seed
    outcomes       {outcome: count} over the episodes (goal, collision, timeout, off_chart)
    returns        [cumulated unscaled reward per episode]
    rollouts       one per episode: return, outcome, decisions, sim_steps,
                   own_ship     [[x_north, y_east], ...] at the start and after every decision (m)
                   target_ships [[[x, y], ...] per target ship], sampled at the same instants

Positions come from ``info["own_ship"]`` and ``info["target_ships"]`` of ``reset`` and ``step``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from shipcolav.checkpoint import load_checkpoint
from shipcolav.network import QNetwork


def _positions(info: dict[str, Any]) -> tuple[list[float], list[list[float]]]:
    own = [float(v) for v in info["own_ship"][:2]]
    targets = [[float(v) for v in ship[:2]] for ship in info["target_ships"]]
    return own, targets


def evaluate(model_path: str | os.PathLike, case: str, episodes: int, seed: int = 0,
             reading: str = "reference") -> dict:
    """Run the greedy policy of ``model_path`` for ``episodes`` episodes of ``case``.

    Args:
        model_path: a ``shipcolav-qnet-v1`` checkpoint (``model.pt`` of a run).
        case: one of ``shipcolav.CASE_NAMES``.
        episodes: number of episodes.
        seed: passed to the first ``env.reset``.
        reading: the reading whose simulator the episodes run in (``shipcolav.readings``).

    Returns:
        The dict described in the module docstring.
    """
    from shipcolav.env import ShipEnv

    checkpoint = load_checkpoint(model_path)
    q_network = QNetwork()
    q_network.load_state_dict(checkpoint["state_dict"])
    q_network.eval()
    env = ShipEnv(case=case, reading=reading)
    obs_tensor = torch.empty((1, *env.observation_space.shape), dtype=torch.uint8)

    rollouts = []
    for episode in range(episodes):
        obs, info = env.reset(seed=seed) if episode == 0 else env.reset()
        own, targets = _positions(info) if "own_ship" in info else (None, None)
        own_path = [own] if own is not None else []
        target_paths = [[t] for t in targets] if targets is not None else None
        episode_return, decisions, sim_steps = 0.0, 0, 0
        terminated = truncated = False
        while not (terminated or truncated):
            obs_tensor.numpy()[0] = obs
            with torch.no_grad():
                action = int(q_network(obs_tensor).argmax(dim=1))
            obs, reward, terminated, truncated, info = env.step(action)
            episode_return += float(reward)
            decisions += 1
            sim_steps += int(info["sim_steps"])
            own, targets = _positions(info)
            own_path.append(own)
            if target_paths is None:
                target_paths = [[] for _ in targets]
            for path, position in zip(target_paths, targets, strict=True):
                path.append(position)
        rollouts.append({
            "return": episode_return, "outcome": info.get("outcome"), "decisions": decisions,
            "sim_steps": sim_steps, "own_ship": own_path, "target_ships": target_paths or [],
        })
    env.close()

    outcomes: dict[str, int] = {}
    for r in rollouts:
        key = "none" if r["outcome"] is None else str(r["outcome"])
        outcomes[key] = outcomes.get(key, 0) + 1
    return {
        "model": str(model_path),
        "model_config_hash": checkpoint["config_hash"],
        "case": case,
        "episodes": episodes,
        "seed": seed,
        "outcomes": outcomes,
        "returns": [r["return"] for r in rollouts],
        "mean_return": float(np.mean([r["return"] for r in rollouts])) if rollouts else None,
        "rollouts": rollouts,
    }
