"""Readings: named, pre-registered sets of changes to the frozen reference (SPEC, "Readings").

The paper leaves much unsaid, so the reference configuration (frozen at the commit in
``data/base/FREEZE.json``) is one reading of it among several. A ``Reading`` changes the reference
one factor at a time, each change resting on the paper's words or on a measurement, written here
*before* any of its runs exist (its definition enters every one of its runs' configuration hashes,
so editing it afterwards makes those runs stale). Its runs live under
``data/readings/<name>/`` in the reference's layout; the reference stays in ``data/``, untouched.

What a reading may change:

* ``dqn``: ``DQNConfig`` fields (the exploration schedule, the replay schedule, the precision);
* ``simulator``: switches the environment reads through ``ShipEnv(reading=...)`` (so far only
  ``head_on``: how the scenario's head-on ship is judged);
* ``cases``: the target cases it retrains; the others cannot change under it (shown by
  identical rollouts, ``paper_tests/test_readings.py``) and are reused from the reference;
* ``base``: where its transfers start: ``"reference"`` (``data/base/model.pt``; the base case
  cannot change under it), ``"retrain"`` (its own base network, trained under it, seed 0
  published as ``data/readings/<name>/base/model.pt``) or ``"per-seed"`` (target seed s starts
  from base seed s, all ten retrained).
* ``compare_with``: the reading its verdicts are compared with: the reference, or the ``bf16``
  reading for readings run in bf16 (never bf16 against fp32).

This module is data and imports nothing of the package, so that every layer can read it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from shipcolav.cases import TARGET_CASES

REFERENCE = "reference"
"""The frozen configuration of the paper profile: ``data/``."""

BASES = ("reference", "retrain", "per-seed")

HEAD_ON_ROUTE_HALF_SECTOR_DEG = 22.5
"""``head-on`` reading: half-width of the sector, about the own ship's course to the waypoint,
within which the scenario's head-on ship is judged head-on, and the tolerance on its course being
reciprocal to that course. 22.5 deg is the sector half-width of the common COLREG encounter
classifications (e.g. Tam & Bucknall 2010: head-on when the target bears within the bow sector
and steers a reciprocal course); the reference's +-6 deg bow sector stays for every other ship."""


@dataclass(frozen=True)
class Change:
    """One change of a reading: what it sets, and the paper's words or the measurement it rests
    on."""

    what: str
    why: str


@dataclass(frozen=True)
class Reading:
    """A named set of changes to the reference (see the module docstring)."""

    name: str
    summary: str
    changes: tuple[Change, ...]
    dqn: Mapping[str, Any] = field(default_factory=dict)
    simulator: Mapping[str, Any] = field(default_factory=dict)
    cases: tuple[str, ...] = TARGET_CASES
    base: str = "reference"
    compare_with: str = REFERENCE

    def __post_init__(self) -> None:
        object.__setattr__(self, "dqn", MappingProxyType(dict(self.dqn)))
        object.__setattr__(self, "simulator", MappingProxyType(dict(self.simulator)))
        if self.base not in BASES:
            raise ValueError(f"reading {self.name}: base {self.base!r} is not one of {BASES}")
        unknown = sorted(set(self.cases) - set(TARGET_CASES))
        if unknown:
            raise ValueError(f"reading {self.name}: unknown cases {unknown}")

    def definition(self) -> dict[str, Any]:
        """What the reading changes, as JSON-ready data (it enters the configuration hash; the
        wording of ``summary`` and ``changes`` does not)."""
        return {"name": self.name, "dqn": dict(sorted(self.dqn.items())),
                "simulator": dict(sorted(self.simulator.items())), "cases": list(self.cases),
                "base": self.base}


READINGS: dict[str, Reading] = {}


def _register(reading: Reading) -> None:
    READINGS[reading.name] = reading


_register(Reading(
    "bf16",
    "the reference in bf16 on the CPU's matrix units: the base network and every run",
    (Change(
        "precision fp32 -> bf16 (DQNConfig.precision; network.Bf16Weights), for the base network "
        "and every run; nothing else changes",
        "issue 12: bf16 halves the cost of a run, so the other readings may run in bf16 once this "
        "reading shows it does not change the science, and are then compared with this reading, "
        "never with fp32. On the base case (data/bf16_base.md, 10 seeds) the last-20 % reward is "
        "equivalent within the +-100 margin (bf16 - fp32 = -49.6, 90 % CI [-91.8, -7.3]) and 9 "
        "of 10 greedy policies reach the waypoint against 10 of 10."),),
    dqn={"precision": "bf16"},
    base="retrain",
))

_register(Reading(
    "head-on",
    "case 2's target ship 2 is judged head-on, as the paper builds case 2",
    (Change(
        "the scenario's head-on ship (a target ship whose course is reciprocal, within "
        f"{HEAD_ON_ROUTE_HALF_SECTOR_DEG:g} deg, to the own ship's starting course to the "
        "waypoint: in these scenarios case 2's target ship 2 only) is judged, when it enters R, "
        "against the own ship's course to the waypoint: head-on if it bears within "
        f"+-{HEAD_ON_ROUTE_HALF_SECTOR_DEG:g} deg of that course on a reciprocal course; every "
        "other ship and every other case is judged as in the reference",
        "§4.1: case 2 adds 'an extra target-ship [...] to vary the rule-related feature', a "
        "head-on ship (Fig. 4). Measured on the reference (paper_tests/test_readings.py): in 100 "
        "uniform random episodes of case 2 (numpy default_rng(0)) target ship 2 is first judged "
        "crossing give-way 53 times, stand-on 47 times and head-on never, and the scripted "
        "right-turn path judges it stand-on: the own ship has turned before it comes within R, "
        "and the reference's +-6 deg bow sector follows the heading."),),
    simulator={"head_on": "route", "head_on_half_sector_deg": HEAD_ON_ROUTE_HALF_SECTOR_DEG},
    cases=("case2",),
))

_register(Reading(
    "exploit-early",
    "epsilon falls from 1 to 0.05 over the first 10 % of the episodes instead of 50 %",
    (Change(
        "exploration_fraction 0.5 -> 0.1, for the base network and every run",
        "§5.1.2: transfer 'shows higher reward than the baseline at the beginning'; with "
        "epsilon = 1 at the start and falling over half of the run a transferred network barely "
        "acts in the first episodes, which makes such a head start impossible by construction."),),
    dqn={"exploration_fraction": 0.1},
    base="retrain",
))

SCHEDULE_DECISIONS_PER_EPISODE = 5.28
"""Median decisions per episode over the 410 reference runs (result.json: decisions / episodes;
checked against data/ by ``paper_tests/test_readings.py``)."""

SCHEDULE_LONGEST_RUN = 4513
"""Most decisions of any reference run (case 1), checked the same way."""

_register(Reading(
    "schedule",
    "learning_starts, target_sync and buffer_size re-derived from the measured episode length",
    (Change(
        "learning_starts 300 -> 53 decisions (10 episodes of 5.28 decisions)",
        "the reference's own intent: 'decisions of (mostly random) experience before the first "
        "gradient step, ~10 episodes'; 300 decisions are 33-124 episodes in the data"),
     Change(
        "target_sync 250 -> 53 decisions (a sync about every 10 episodes)",
        "the reference's intent '~10 episodes'; 250 decisions are about 50 episodes"),
     Change(
        "buffer_size 10,000 -> 5,000 transitions (holds the longest run, 4,513 decisions)",
        "the reference's intent 'a buffer holding a whole run'; neither size ever fills, so this "
        "change alone cannot change a run (uniform sampling over the transitions stored)")),
    dqn={"learning_starts": 53, "target_sync": 53, "buffer_size": 5000},
    base="retrain",
))


_register(Reading(
    "base-per-seed",
    "target seed s transfers from base seed s instead of every seed from base seed 0",
    (Change(
        "the transfer runs of target seed s start from the base run of seed s (retrained, "
        "checked byte for byte against the stored base curves before any transfer); nothing "
        "else changes",
        "measured on the reference (README, 'The base case learns'): the ten base seeds split "
        "5/5 between turning to starboard first and to port first, and every reference transfer "
        "starts from seed 0, a starboard-turning one, so the transferred features may depend "
        "on which base network was picked"),),
    base="per-seed",
))


def get_reading(name: str) -> Reading | None:
    """The reading called ``name`` (None for the reference); a ValueError in one line naming
    the known ones otherwise."""
    if name == REFERENCE:
        return None
    if name not in READINGS:
        raise ValueError(f"unknown reading {name!r}; known: {', '.join([REFERENCE, *READINGS])}")
    return READINGS[name]


def names() -> tuple[str, ...]:
    """Every reading's name, the reference first."""
    return (REFERENCE, *READINGS)
