"""Tiny fake studies for the tests of study.py, claims.py and the figure scripts.

Everything is written with the package's own writers (``shipcolav.runs.results``) into a folder the
test owns (``tmp_path``), never into the repository's data/. ``model.pt`` is a placeholder
(``results.load_run`` only checks it exists), so no torch is needed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from shipcolav import architecture
from shipcolav.runs import atomic, results
from shipcolav.sim.cases import TARGET_CASES

HYPERPARAMETERS = {"learning_rate": 1e-4, "batch_size": 32, "gamma": 0.99}
BASE_HASH = "base00000000"
PROVENANCE = {"shipcolav_version": "0.0.0", "git_commit": "abc123", "git_dirty": False,
              "versions": {}}
"""Fixed in place of ``runs.provenance.environment_info()`` (which asks git twice per file): fast,
and independent of the checkout the tests run in."""


def write_config(path: Path, config: dict, config_hash: str, **provenance) -> None:
    """config.json as ``results.write_config`` lays it out, with fixed provenance."""
    atomic.write_json(path, {"config": config, "config_hash": config_hash,
                              **PROVENANCE, **provenance})

Mean = Callable[[str, str, str, np.ndarray], np.ndarray]
"""(case, method, level, episodes) -> mean reward per episode."""


def flat(value: float = 0.0) -> Mean:
    """Every configuration's mean reward is ``value`` at every episode."""
    return lambda case, method, level, episodes: np.full(episodes.shape, float(value))


def write_run(root: Path, case: str, method: str, level: str, seed: int,
              rewards: Sequence[float], *, config_hash: str | None = None,
              hyperparameters: dict | None = None, base_hash: str = BASE_HASH,
              episodes: int | None = None) -> Path:
    """One complete run directory under ``root/runs`` with the given per-episode rewards."""
    directory = results.run_dir(root, case, method, level, seed)
    directory.mkdir(parents=True, exist_ok=True)
    rewards = [float(r) for r in rewards]
    config = {
        "case": case, "method": method, "level": level, "seed": seed,
        "episodes": len(rewards) if episodes is None else episodes,
        "checkpoint": None if method == "baseline" else "data/base/model.pt",
        "base_config_hash": None if method == "baseline" else base_hash,
        **(HYPERPARAMETERS if hyperparameters is None else hyperparameters),
    }
    config_hash = config_hash or f"{case}-{method}-{level}"
    rows = [
        {"episode": i, "reward": r, "decisions": 20, "sim_steps": 80,
         "outcome": "goal" if r > 0 else "collision", "colreg_reward": 0.0,
         "colreg_penalties": 0, "epsilon": 0.05}
        for i, r in enumerate(rewards)
    ]
    write_config(directory / results.CONFIG_FILE, config, config_hash)
    results.write_curve(directory / results.CURVE_FILE, rows)
    atomic.atomic_write_bytes(directory / results.MODEL_FILE, b"placeholder")
    atomic.write_json(directory / results.RESULT_FILE, results.summarize(rows, 1.0, config_hash))
    return directory


def write_base(root: Path, config_hash: str = BASE_HASH, commit: str | None = "abc123") -> Path:
    """data/base with its config.json, recording ``commit`` as the commit it was trained at."""
    base = root / "base"
    base.mkdir(parents=True, exist_ok=True)
    config = {"case": "base", "method": "baseline", "level": "0", "seed": 0, "episodes": 3,
              **HYPERPARAMETERS}
    write_config(base / results.CONFIG_FILE, config, config_hash, git_commit=commit)
    return base


def write_study(root: Path, mean: Mean | None = None, seeds: Sequence[int] = (0, 1, 2),
                episodes: int = 10, noise: float = 10.0,
                cases: Sequence[str] = TARGET_CASES,
                configurations: Sequence[tuple[str, str]] = architecture.CONFIGURATIONS,
                profile: str | None = None) -> Path:
    """A complete fake study: data/base, every run and, with ``profile``, data/grid.json naming
    that profile (in ``shipcolav.study.grid.run_grid``'s format).

    Rewards are ``mean(...)`` (default: 0 everywhere) plus Gaussian noise of std ``noise``,
    seeded by the run's identity, so two calls write the same bytes.
    """
    mean = flat() if mean is None else mean
    write_base(root)
    episode_index = np.arange(episodes)
    for ci, case in enumerate(cases):
        for ki, (method, level) in enumerate(configurations):
            for seed in seeds:
                rng = np.random.default_rng([ci, ki, seed])
                rewards = mean(case, method, level, episode_index) + noise * rng.standard_normal(
                    episodes)
                write_run(root, case, method, level, seed, rewards)
    if profile is not None:
        write_grid(root, profile, len(seeds), episodes)
    return root


def write_grid(root: Path, profile: str, seeds: int, episodes: int) -> Path:
    """data/grid.json as ``shipcolav.study.grid.run_grid`` leaves it (the parts study reads)."""
    path = root / results.GRID_FILE
    atomic.write_json(path, {
        "profile": {"name": profile, "seeds": seeds, "episodes": episodes,
                    "base_episodes": episodes, "description": "fake"},
        "counts": {}, "runs": [],
    })
    return path


def write_greedy(directory: Path, own_path, target_paths, outcome: str = "goal",
                 ret: float = 900.0, sim_steps: int = 0) -> Path:
    """A greedy.json written as the grid writes one (``results.write_greedy``)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / results.GREEDY_FILE
    results.write_greedy(path, results.Greedy(
        outcome=outcome, episode_return=ret, decisions=len(own_path) - 1, sim_steps=sim_steps,
        own_path=np.asarray(own_path, dtype=float),
        target_paths=tuple(np.asarray(t, dtype=float) for t in target_paths)))
    return path
