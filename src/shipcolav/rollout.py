"""Episodes: the one episode loop, every simulation step of one, stored greedy rollouts replayed.

:class:`Episode` is the loop every episode of the package runs through, whoever acts: training
(``dqn.train``), the greedy policy (``shipcolav.evaluate``), the scripted and random policies
(``shipcolav.scripted``), the probe frames (``shipcolav.probing``), the behavioural fingerprint
(``shipcolav.identity``) and the benchmarks' replay.

A run's ``greedy.json`` (``shipcolav.results.write_greedy``) keeps the outcome, the return and the
ships' positions at the start and after every decision, but not the actions, and only the base
network's weights are committed. The environment is deterministic, so a stored rollout is replayed
instead: at each decision, of Table 1's seven actions (previewed with ``ShipEnv.preview``) the one
that ends nearest where the stored path goes next is taken. It must lie within
``POSITION_TOLERANCE`` of it, and nearer than any other action: actions usually end hundreds of
metres apart, but an episode's last action may end after one simulation step, where Table 1's
actions part by centimetres. A rollout that no action continues, or whose replay ends with
another outcome or return, raises :class:`ReplayError` naming where it parted.

:func:`play` turns an episode into :class:`Moment` s, one at the reset and one per simulation step
(``ShipEnv.record_trace``), which is what the viewer (``shipcolav.watch``) and Fig. 4 draw.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import config, readings, results
from shipcolav.cases import CASE_NAMES
from shipcolav.env import ACTIONS, ShipEnv
from shipcolav.reward import TERMS
from shipcolav.scenarios import get_case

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

Policy = Callable[[np.ndarray], int]
"""Maps the network's 84 x 84 x 3 observation to an action index of Table 1."""


@dataclass(frozen=True)
class Step:
    """One decision: the transition {s, a, r_a, s'} (§3.2) and the environment's info after it."""

    obs: np.ndarray
    action: int
    reward: float
    next_obs: np.ndarray
    terminated: bool
    truncated: bool
    info: dict[str, Any]


def _xy(position: Iterable[float]) -> list[float]:
    x, y = list(position)[:2]
    return [float(x), float(y)]


class Episode:
    """One episode of ``env`` under ``policy`` (``policy(obs) -> action``): ``env.reset(seed=
    seed)`` when made, then, while iterated, ``policy(obs)`` and ``env.step`` until the episode is
    terminated or truncated, one :class:`Step` per decision.

    Along the way it sums what its callers read: ``episode_return`` (unscaled rewards, summed in
    order), ``decisions``, ``sim_steps``, ``reward_terms`` (each term of Eq. 12 summed), the
    ``outcome`` and the ships' positions [m] at the reset and after every decision
    (``own_path``: [x, y] each; ``target_paths``: one such list per target ship). ``run()`` plays
    it to the end.
    """

    def __init__(self, env: ShipEnv, policy: Policy, seed: int | None = None) -> None:
        self.env, self.policy = env, policy
        self.obs, self.start_info = env.reset(seed=seed)
        self.episode_return = 0.0
        self.decisions = self.sim_steps = 0
        self.reward_terms: dict[str, float] = {}
        self.outcome: str | None = None
        self.own_path = [_xy(self.start_info["own_ship"])]
        self.target_paths = [[_xy(t)] for t in self.start_info["target_ships"]]

    def __iter__(self) -> Iterator[Step]:
        obs, done = self.obs, False
        while not done:
            action = int(self.policy(obs))
            next_obs, reward, terminated, truncated, info = self.env.step(action)
            self.episode_return += float(reward)
            self.decisions += 1
            self.sim_steps += int(info["sim_steps"])
            for term, value in info["reward_terms"].items():
                self.reward_terms[term] = self.reward_terms.get(term, 0.0) + value
            self.outcome = info.get("outcome")
            self.own_path.append(_xy(info["own_ship"]))
            for path, position in zip(self.target_paths, info["target_ships"], strict=True):
                path.append(_xy(position))
            yield Step(obs, action, reward, next_obs, terminated, truncated, info)
            obs, done = next_obs, terminated or truncated

    def run(self) -> Episode:
        """Play the episode to its end; returns itself."""
        for _ in self:
            pass
        return self


class ReplayError(ValueError):
    """A stored rollout that cannot be read, or that the environment does not reproduce."""


@dataclass(frozen=True)
class Moment:
    """The episode at one instant: the reset, or the end of one simulation step."""

    time: float
    """Simulated time [s]."""
    step: int
    """Simulation steps since the reset."""
    decision: int
    """Decisions taken, counting the one under way (0 at the reset)."""
    action: int | None
    """Table 1's index of the action under way (None at the reset)."""
    own_ship: tuple[float, float, float]
    """(x north [m], y east [m], heading [rad])."""
    target_ships: tuple[tuple[float, float, float], ...]
    """(x, y, course) of each target ship."""
    reward_terms: dict[str, float]
    """Eq. 12's five terms, each summed from the reset to this instant."""
    colregs: tuple[tuple[str | None, str], ...]
    """Per target ship: the latched encounter (None before it first came within R) and the
    zone, as ``info["colregs"]``."""
    outcome: str | None
    """goal, collision, off_chart or timeout at the episode's last moment, else None."""
    at_decision: bool
    """True at the reset and where an action completes: the frames the network sees."""

    @property
    def reward(self) -> float:
        """The cumulated reward from the reset to this instant."""
        return sum(self.reward_terms.values())

    @property
    def action_deg(self) -> float | None:
        """The heading change of the action under way [deg], positive to starboard."""
        return None if self.action is None else config.ACTIONS_DEG[self.action]


def play(env: ShipEnv, policy: Policy, seed: int = 0) -> Iterator[Moment]:
    """Run one episode of ``env`` under ``policy``, yielding a :class:`Moment` at the reset and
    after every simulation step. The environment is stepped as in training (``env.step``);
    ``record_trace`` only adds each action's simulation steps to its ``info``."""
    env.record_trace = True
    episode = Episode(env, policy, seed)
    totals = dict.fromkeys(TERMS, 0.0)
    step = decision = 0

    def moment(entry: dict[str, Any], action: int | None, sums: dict[str, float],
               outcome: str | None, at_decision: bool) -> Moment:
        return Moment(
            time=float(entry["time"]), step=step, decision=decision, action=action,
            own_ship=tuple(entry["own_ship"]),
            target_ships=tuple(tuple(t) for t in entry["target_ships"]),
            reward_terms=sums, colregs=tuple(tuple(c) for c in entry["colregs"]),
            outcome=outcome, at_decision=at_decision,
        )

    yield moment(episode.start_info, None, dict(totals), None, True)
    for taken in episode:
        action, info = taken.action, taken.info
        decision += 1
        trace = info["trace"]
        for i, entry in enumerate(trace):
            step += 1
            last = i == len(trace) - 1
            sums = {k: totals[k] + entry[f"cum_{k}"] for k in TERMS}
            pose = {"own_ship": (entry["x"], entry["y"], entry["heading"]), **entry}
            yield moment(pose, action, sums, info["outcome"] if last else None, last)
        for k in TERMS:
            totals[k] += info["reward_terms"][k]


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
    scenario = get_case(case)
    starts = [scenario.own_start[:2]] + [(ts.x, ts.y) for ts in scenario.target_ships]
    found = [own[0]] + [p[0] for p in targets if p]
    if len(targets) != len(scenario.target_ships) or any(
        math.dist(a, b) > POSITION_TOLERANCE for a, b in zip(starts, found, strict=True)
    ):
        raise ReplayError(f"rollout {path} does not start as {case} does ({len(targets)} target "
                          f"ships stored, {len(scenario.target_ships)} in {case}): wrong --case?")
    return StoredRollout(path, case, reading, stored[0], stored[1], own, targets)


def recover_actions(rollout: StoredRollout, env: ShipEnv | None = None) -> list[int]:
    """The actions that reproduce ``rollout``, found by replaying it (module docstring), and
    checked: the replay must end with the stored outcome and return.

    Raises:
        ReplayError: at a decision no action reaches the stored position, or two do, or the
            replay's outcome or return differs from the stored one.
    """
    env = env or ShipEnv(rollout.case, reading=rollout.reading)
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
    env = env or ShipEnv(rollout.case, reading=rollout.reading)
    return list(play(env, replay_policy(actions)))
