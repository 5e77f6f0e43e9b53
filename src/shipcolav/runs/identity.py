"""What makes a run what it is: the configuration hash and the simulator's behavioural fingerprint.

A stored run is reused only while the code would make the same run again, so its identity must
cover everything that can change its behaviour:

* ``config_hash``: sha256 over the run's configuration (``run_config.DQNConfig`` as a dict, less
  the seed and the checkpoint path) and over ``simulator_constants()``, the values of the
  simulator constants declared in ``IDENTITY_CONSTANTS``: the paper's constants of
  ``config.CONSTANTS``, the integrator's ``SUBSTEPS`` and ``MAX_PIECE``, the case geometry of
  ``scenarios.CASES``, the colours and sizes of the frame. The list is declared, not found by
  reflection, so a new constant in a simulator module re-keys no stored run until it is declared
  here on purpose (``paper_tests/runs/test_identity.py`` requires every UPPERCASE name of
  ``SIMULATOR_MODULES`` to be declared either here or in ``NOT_IDENTITY``).
* ``behaviour_fingerprint``: what the simulator *does*, which no list of constants can cover (a
  changed line of code): the return, outcome and decisions of scripted and seeded random episodes
  in every case, and a digest of every frame they show the network. It is stored with the freeze
  (``data/base/FREEZE.json``) and checked by ``paper_tests/data/test_freeze.py``; the learner's own
  drift is caught by the golden replay (``paper_tests/study/test_golden.py``).

Hash versions: version 1 hashed ``config.CONSTANTS`` only; version 2, which every stored run
carries, hashes every constant of ``IDENTITY_CONSTANTS``. The one-off re-keying of the stored runs
from 1 to 2 is in the git history (``shipcolav/study/rekey.py``); their version-1 hash stays in
their files as ``config_hash_v1`` (data: the regeneration of the similarity networks writes
their checkpoints with it, as they were trained).

This module imports no learner (no torch): hashing a configuration needs only its dict.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import math
from collections.abc import Mapping
from typing import Any

from shipcolav import readings

HASH_VERSION = 2

SIMULATOR_MODULES = ("config", "dynamics", "colregs", "reward", "scenarios", "render", "env")
"""The modules of ``shipcolav.sim`` whose constants define the simulator (the layers up to
env/render of docs/guide/decisions.md#layers)."""

IDENTITY_CONSTANTS: tuple[tuple[str, str], ...] = tuple((module, name) for module, names in (
    ("colregs", ("TWO_PI", "_HEAD_ON", "_PORT_START", "_STBD_END")),
    ("config", (
        "ACTIONS_DEG", "BUMPER_AHEAD_FRACTION", "BUMPER_LENGTH", "BUMPER_WIDTH",
        "CHART_HALF_SIZE", "COLOUR_BUMPER", "COLOUR_DOMAIN", "COLOUR_OWN", "COLOUR_R",
        "COLOUR_SEA", "COLOUR_TARGET", "COLOUR_WAYPOINT_LINE", "COLREG_R",
        "COMPLETION_HEADING_DEG", "COMPLETION_YAW_RATE_DEG_S", "DIST_UNIT", "DOMAIN_HALF_MAJOR",
        "DOMAIN_HALF_MINOR", "GOAL_RADIUS", "HEAD_ON_HALF_SECTOR_DEG", "IMAZU_DISTANCE",
        "K1_DIST", "K2_DEV", "KEEP_COURSE_ACTION", "K_BASE", "K_CASE1", "LINE_WIDTH_DIVISOR",
        "MIN_ACTION_DURATION", "MIN_BUMPER_LENGTH_PX", "MIN_BUMPER_WIDTH_PX",
        "MIN_DOMAIN_HALF_MAJOR_PX", "MIN_DOMAIN_HALF_MINOR_PX", "MIN_SHIP_BEAM_PX",
        "MIN_SHIP_LENGTH_PX", "MIN_WAYPOINT_MARKER_PX", "NM", "OBS_SIZE", "PHI1_DEG",
        "PHI2_DEG", "PORT_SECTOR_START_DEG", "RUDDER_GAIN", "R_COL", "R_COLREG_FOLLOW",
        "R_COLREG_VIOLATE", "R_GOAL", "SHIP_BEAM_FRACTION", "SHIP_LENGTH", "SIM_DT", "SPEED",
        "STARBOARD_SECTOR_END_DEG", "TIME_LIMIT", "T_BASE", "T_CASE1", "VIEW_HALF_WIDTH",
        "WAYPOINT_MARKER_RADIUS", "WINDOW_SIZE")),
    ("dynamics", (
        "BASE_SHIP", "CASE1_SHIP", "COMPLETION_HEADING", "COMPLETION_YAW_RATE", "MAX_PIECE",
        "PHI1", "PHI2", "SUBSTEPS")),
    ("env", ("ACTIONS", "SUBSTEPS", "TERMS")),
    ("render", (
        "LINE_WIDTH_DIVISOR", "MIN_BUMPER_LENGTH_PX", "MIN_BUMPER_WIDTH_PX",
        "MIN_DOMAIN_HALF_MAJOR_PX", "MIN_DOMAIN_HALF_MINOR_PX", "MIN_SHIP_BEAM_PX",
        "MIN_SHIP_LENGTH_PX", "MIN_WAYPOINT_MARKER_PX", "SHIP_BEAM_FRACTION",
        "WAYPOINT_MARKER_RADIUS")),
    ("reward", ("TERMS",)),
    ("scenarios", (
        "BASE_SHIP", "CASE1_SHIP", "CASES", "MEETING_TIME", "_TS1", "_TURN_POINT", "_TURN_TIME")),
) for name in names)
"""(module of ``SIMULATOR_MODULES``, name): the simulator constants whose values are a run's
identity. A constant imported into a second module is declared where it is used too (the same
value twice: ``env.SUBSTEPS``, ``render.MIN_SHIP_LENGTH_PX``), as the version-2 hash of the stored
runs was made. Declaring a new constant here, or changing a declared value, re-keys every stored
run (``paper_tests/data/test_freeze.py`` then names them); a constant that changes no behaviour
goes in ``NOT_IDENTITY`` instead."""

NOT_IDENTITY: tuple[tuple[str, str], ...] = (
    ("config", "CONSTANTS"),
)
"""(module, name) of the UPPERCASE names of ``SIMULATOR_MODULES`` that are not part of a run's
identity, each on purpose: ``config.CONSTANTS`` is the table of ``config``'s constants with their
documentation, whose values are declared one by one above under their own names."""

HASH_EXCLUDED = ("seed", "checkpoint")
"""Left out of ``config_hash``: all seeds of one configuration share it, and the base checkpoint
counts by its own hash (``base_config_hash``), not by where its file lies."""

HASH_OMITTED_AT: dict[str, Any] = {
    "reading": readings.REFERENCE, "precision": "fp32", "network": "paper", "double_dqn": False,
    "loss": "huber", "target_update_tau": None, "epsilon_schedule": "episodes",
    "exploration_decisions": None, "case_spec": None,
}
"""Configuration fields added after the reference runs were made, each with the value that
reproduces the reference: at that value the field is left out of the hash, so adding the field
keeps every stored run's identity, and any other value changes it. ``precision`` (the bf16
reading): the reference runs are fp32. ``network`` ... ``exploration_decisions`` (the
``template`` reading): the paper network, plain DQN, Huber, the hard target copy, the per-episode
schedule. ``case_spec`` (cases as data, ``shipcolav.sim.encounters``): the paper's cases record
none, their geometry is ``scenarios.CASES``'s."""


DOCUMENTATION_FIELDS = ("description", "note", "source", "unit", "name", "label", "title")
"""Fields of a constant's dataclass that document it and change no behaviour: left out of its
canonical form, so rewording a case's description does not re-key the stored runs."""

def _canonical(value: Any) -> str:
    """A behaviour-only text of ``value``: repr, with dataclasses as their non-documentation
    fields (recursively, also inside tuples, lists and dicts)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = ", ".join(f"{f.name}={_canonical(getattr(value, f.name))}"
                           for f in dataclasses.fields(value) if f.name not in DOCUMENTATION_FIELDS)
        return f"{type(value).__name__}({fields})"
    if isinstance(value, (tuple, list)):
        inner = ", ".join(_canonical(v) for v in value)
        return f"({inner})" if isinstance(value, tuple) else f"[{inner}]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k!r}: {_canonical(v)}" for k, v in value.items()) + "}"
    return repr(value)


def simulator_constants() -> list[tuple[str, str]]:
    """(``module.NAME``, canonical value) of every constant of ``IDENTITY_CONSTANTS``, sorted: the
    simulator's identity."""
    return sorted((f"{module}.{name}",
                   _canonical(getattr(importlib.import_module(f"shipcolav.sim.{module}"), name)))
                  for module, name in IDENTITY_CONSTANTS)


def config_hash(config: Mapping[str, Any]) -> str:
    """First 12 hex digits of sha256 over the canonical JSON of ``config`` (a ``DQNConfig`` as a
    dict, less ``HASH_EXCLUDED``, less the fields of ``HASH_OMITTED_AT`` at their reference value)
    and of ``simulator_constants()``: changing any of them changes the hash."""
    dqn = {k: v for k, v in config.items()
           if k not in HASH_EXCLUDED and not (k in HASH_OMITTED_AT and v == HASH_OMITTED_AT[k])}
    payload: dict[str, Any] = {"hash_version": HASH_VERSION, "dqn": dqn,
                               "simulator": simulator_constants()}
    reading = readings.get_reading(config.get("reading", readings.REFERENCE))
    if reading is not None:  # a reading's runs are keyed by what it changes, not by its name only
        payload["reading"] = reading.definition()
    canonical = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:12]


# --- The behavioural fingerprint ---------------------------------------------------------------

FINGERPRINT_RANDOM_SEEDS = (0, 1, 2)
"""Seeds of the uniform random episodes of the fingerprint, per case."""

FINGERPRINT_DIGITS = 6
"""Returns are stored rounded to this many decimals and compared within 10**-digits: exact on one
machine, and safe against a last-bit difference of libm on another."""


def _episode(env: Any, choose: Any, seed: int) -> dict[str, Any]:
    """One episode of ``choose(env) -> action`` from ``env.reset(seed=seed)`` (``rollout.Episode``):
    return, its COLREG part (Eq. 13), outcome, decisions, actions, and a digest of every
    observation the network sees."""
    from shipcolav.sim.rollout import Episode

    episode = Episode(env, lambda _obs: choose(env), seed=seed)
    frames = hashlib.sha256(episode.obs.tobytes())
    actions = []
    for step in episode:
        frames.update(step.next_obs.tobytes())
        actions.append(step.action)
    return {"return": round(episode.episode_return, FINGERPRINT_DIGITS),
            "colregs_reward": round(float(episode.reward_terms["colregs"]), FINGERPRINT_DIGITS),
            "outcome": episode.outcome, "decisions": episode.decisions,
            "actions": "".join(map(str, actions)),
            "frames_sha256": frames.hexdigest()[:16]}


def _uniform(rng: Any) -> Any:
    """A policy of uniform random actions of Table 1 drawn from ``rng``."""
    from shipcolav.sim.env import ACTIONS

    return lambda _env: int(rng.integers(len(ACTIONS)))


def behaviour_fingerprint(reading: str = readings.REFERENCE,
                          cases: tuple[str, ...] | None = None
                          ) -> dict[str, dict[str, dict[str, Any]]]:
    """Per case, per episode name: what the simulator does (``_episode``'s summary).

    Episodes: ``keep_course``, ``turn_right`` / ``turn_left`` (25 deg to starboard / port first,
    then the look-ahead of ``scripted.FirstTurnThenLookahead``) and ``random_{s}`` (uniform random
    actions from ``numpy.random.default_rng(s)``), in the simulator of ``reading``, for ``cases``
    (None: all five).
    """
    import numpy as np

    from shipcolav.sim import scripted
    from shipcolav.sim.env import ACTIONS, ShipEnv
    from shipcolav.sim.scenarios import CASES

    policies: dict[str, Any] = {
        "keep_course": scripted.keep_course,
        "turn_right": scripted.FirstTurnThenLookahead(len(ACTIONS) - 1),
        "turn_left": scripted.FirstTurnThenLookahead(0),
    }
    fingerprint: dict[str, dict[str, dict[str, Any]]] = {}
    for case in CASES if cases is None else cases:
        env = ShipEnv(case, **readings.env_kwargs(reading))
        episodes = {}
        for name, policy in policies.items():
            episodes[name] = _episode(env, policy, seed=0)
        for seed in FINGERPRINT_RANDOM_SEEDS:
            episodes[f"random_{seed}"] = _episode(env, _uniform(np.random.default_rng(seed)), seed)
        env.close()
        fingerprint[case] = episodes
    return fingerprint


def fingerprint_differences(stored: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """Where two fingerprints disagree, one line each ("case2 turn_right: outcome goal ->
    collision"); empty when they agree (returns within ``FINGERPRINT_DIGITS``)."""
    tolerance = 10.0 ** -FINGERPRINT_DIGITS
    lines = []
    for case in sorted(set(stored) | set(current)):
        if case not in stored or case not in current:
            lines.append(f"{case}: only in the {'current' if case in current else 'stored'} one")
            continue
        for name in sorted(set(stored[case]) | set(current[case])):
            a, b = stored[case].get(name), current[case].get(name)
            if a is None or b is None:
                lines.append(f"{case} {name}: only in the {'current' if a is None else 'stored'}")
                continue
            for key in sorted(set(a) | set(b)):
                x, y = a.get(key), b.get(key)
                same = (math.isclose(x, y, rel_tol=0.0, abs_tol=tolerance)
                        if isinstance(x, float) and isinstance(y, float) else x == y)
                if not same:
                    lines.append(f"{case} {name}: {key} {x!r} -> {y!r}")
    return lines
