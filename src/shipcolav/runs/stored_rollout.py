"""Stored greedy rollouts, read and replayed through the environment.

A run's ``greedy.json`` (``shipcolav.runs.results.write_greedy``) keeps the outcome, the return and
the ships' positions at the start and after every decision, but not the actions, and only the base
network's weights are committed. The environment is deterministic, so a stored rollout is replayed
instead: at each decision, of Table 1's seven actions (previewed with ``ShipEnv.preview``) the one
that ends nearest where the stored path goes next is taken. It must lie within
``POSITION_TOLERANCE`` of it, and nearer than any other action: actions usually end hundreds of
metres apart, but an episode's last action may end after one simulation step, where Table 1's
actions part by centimetres. A rollout that no action continues, or whose replay ends with
another outcome or return, raises :class:`ReplayError` naming where it parted.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import readings
from shipcolav.runs import results
from shipcolav.sim.cases import CASE_NAMES
from shipcolav.sim.encounters import CaseSpec, builtin_case, builtin_names
from shipcolav.sim.env import ACTIONS, ShipEnv
from shipcolav.sim.rollout import Moment, Policy, play

POSITION_TOLERANCE = 1e-3
"""m. Our choice: how far a replayed position may lie from the stored one. Replays on the machine
that wrote the grid match to the bit (0 m, all 411 stored rollouts); 1 mm leaves room for another
platform's floating point over ~20 km, and is below the 6 cm by which two actions can part when
the episode ends one simulation step into the last action (case1/finetune/layers=2/seed=7)."""

TIE_MARGIN = 1e-6
"""m. Our choice: the nearest action must be nearer than the next by this much, else two actions
reproduce the stored position equally and the replay cannot tell which was taken."""

RETURN_TOLERANCE = 1e-6
"""Relative (and absolute, for returns near 0). Our choice: a replay sums the same rewards in the
same order as the stored rollout, so its return matches to rounding."""


class ReplayError(ValueError):
    """A stored rollout that cannot be read, or that the environment does not reproduce."""


@dataclass(frozen=True)
class StoredRollout:
    """A stored greedy rollout (``greedy.json``): positions at the start and after every
    decision, outcome and return."""

    path: Path
    case: str
    reading: str
    """The reading whose simulator made it (``shipcolav.readings``)."""
    outcome: str | None
    episode_return: float
    own_path: tuple[tuple[float, float], ...]
    target_paths: tuple[tuple[tuple[float, float], ...], ...]


def _config_beside(path: Path) -> dict[str, Any]:
    """The configuration in the run's config.json next to ``path`` ({} if there is none)."""
    try:
        with open(path.parent / results.CONFIG_FILE, encoding="utf-8") as f:
            found = json.load(f)["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return found if isinstance(found, dict) else {}


def read_rollout(path: str | os.PathLike, case: str | None = None,
                 reading: str | None = None) -> StoredRollout:
    """Read a ``greedy.json``; ``case`` and ``reading`` default to those its run's config.json
    names (a run without a reading is the reference's).

    Raises:
        ReplayError: the file is missing or malformed, no case is known, or the stored ships do
            not start where the case's do.
        ValueError: an unknown reading.
    """
    path = Path(path)
    if not path.is_file():
        raise ReplayError(f"rollout {path} does not exist")
    try:
        greedy = results.read_greedy(path)
    except (OSError, ValueError) as exc:
        raise ReplayError(f"rollout {exc}") from None
    own = tuple((float(x), float(y)) for x, y in greedy.own_path)
    targets = tuple(tuple((float(x), float(y)) for x, y in p) for p in greedy.target_paths)
    stored = (greedy.outcome, greedy.episode_return)
    if not own:
        raise ReplayError(f"rollout {path} has an empty own_path")
    beside = _config_beside(path)
    case = case or beside.get("case")
    reading = reading or beside.get("reading") or readings.REFERENCE
    readings.get_reading(reading)  # a ValueError naming the known ones
    if case is None:
        raise ReplayError(f"rollout {path}: no {results.CONFIG_FILE} beside it names its case; "
                          f"pass --case ({', '.join(CASE_NAMES)})")
    scenario = _scenario(case, beside)
    starts = [scenario.own_start[:2]] + [(ts.x, ts.y) for ts in scenario.target_ships]
    found = [own[0]] + [p[0] for p in targets if p]
    if len(targets) != len(scenario.target_ships) or any(
        math.dist(a, b) > POSITION_TOLERANCE for a, b in zip(starts, found, strict=True)
    ):
        raise ReplayError(f"rollout {path} does not start as {case} does ({len(targets)} target "
                          f"ships stored, {len(scenario.target_ships)} in {case}): wrong --case?")
    return StoredRollout(path, case, reading, stored[0], stored[1], own, targets)


def _scenario(case: str, beside: dict[str, Any]) -> Any:
    """The case a rollout was played in: a built-in case by name (the paper's and Imazu's), a
    case file's run by the description its config.json records (``case_spec``)."""
    if case not in builtin_names() and case == beside.get("case") and beside.get("case_spec"):
        return CaseSpec.from_json(beside["case_spec"], "config.json's case_spec").build()
    return builtin_case(case)


def recover_actions(rollout: StoredRollout, env: ShipEnv | None = None) -> list[int]:
    """The actions that reproduce ``rollout``, found by replaying it (module docstring), and
    checked: the replay must end with the stored outcome and return.

    Raises:
        ReplayError: at a decision no action reaches the stored position, or two do, or the
            replay's outcome or return differs from the stored one.
    """
    env = env or ShipEnv(rollout.case, **readings.env_kwargs(rollout.reading))
    env.reset(seed=0)
    actions, total, outcome = [], 0.0, None
    where = f"rollout {rollout.path} ({rollout.case}"
    where += ")" if rollout.reading == readings.REFERENCE else f", reading {rollout.reading})"
    for k, target in enumerate(rollout.own_path[1:], start=1):
        if outcome is not None:
            raise ReplayError(f"{where}: the replay ended ({outcome}) at decision {k - 1} but "
                              f"{len(rollout.own_path) - 1} decisions are stored")
        misses = sorted((math.dist((after.own.x, after.own.y), target), a)
                        for a, after in ((a, env.preview(a)[2]) for a in range(len(ACTIONS))))
        (miss, action), (second, _) = misses[0], misses[1]
        if miss > POSITION_TOLERANCE or second - miss < TIE_MARGIN:
            raise ReplayError(f"{where}: at decision {k} no single action reaches the stored "
                              f"position (nearest {miss:.3f} m off, next {second:.3f} m): the "
                              "rollout does not come from this environment")
        _, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        total += float(reward)
        outcome = info["outcome"] if terminated or truncated else None
    tolerance = RETURN_TOLERANCE * max(1.0, abs(rollout.episode_return))
    if outcome != rollout.outcome or abs(total - rollout.episode_return) > tolerance:
        raise ReplayError(f"{where}: the replay ends {outcome} with return {total:.6f}, the "
                          f"stored rollout {rollout.outcome} with {rollout.episode_return:.6f}")
    return actions


def replay_policy(actions: Iterable[int]) -> Policy:
    """A policy that plays ``actions`` in order, whatever it sees."""
    queue = iter(actions)

    def policy(obs: np.ndarray) -> int:
        try:
            return next(queue)
        except StopIteration:
            raise ReplayError("the replay ran past its stored actions") from None

    return policy


def replay(rollout: StoredRollout, env: ShipEnv | None = None) -> list[Moment]:
    """Every :class:`Moment` of ``rollout``, replayed and checked (:func:`recover_actions`)."""
    actions = recover_actions(rollout, env)
    env = env or ShipEnv(rollout.case, **readings.env_kwargs(rollout.reading))
    return list(play(env, replay_policy(actions)))
