"""Readings: named, pre-registered sets of changes to the frozen reference.

Why readings exist, and the rule they follow, are in docs/guide/decisions.md#readings; why each
reading changes what it changes, change by change, with the paper's words and the measurements
each change rests on, is docs/record/readings.md. This module holds the definitions: a reading's
name, its one-line summary, what each change sets, and the values it runs with.

The paper leaves much unsaid, so the reference configuration (frozen at the commit in
``data/base/FREEZE.json``) is one reading of it among several. A ``Reading`` changes the reference
one factor at a time, each change resting on the paper's words or on a measurement, written here
*before* any of its runs exist (its definition enters every one of its runs' configuration hashes,
so editing it afterwards makes those runs stale). Its runs live under
``data/readings/<name>/`` in the reference's layout; the reference stays in ``data/``, untouched.

What a reading may change:

* ``dqn``: ``DQNConfig`` fields, set in a run's configuration by ``Reading.apply`` (the
  exploration schedule, the replay schedule, the precision, the learner; ``episodes`` too, which
  then overrides the grid profile's run length, so such a reading reuses no reference case);
* ``simulator``: the environment's settings, handed over as keyword arguments
  (``ShipEnv(case, **reading.env_kwargs())``; so far only ``head_on``: how the scenario's head-on
  ship is judged);
* ``cases``: the target cases it retrains; the others cannot change under it (shown by
  identical rollouts, ``paper_tests/readings/test_readings.py``) and are reused from the reference,
  except those in ``omitted``: cases it changes but does not run (for cost), neither retrained
  nor reused;
* ``base``: where its transfers start: ``"reference"`` (``data/base/model.pt``; the base case
  cannot change under it), ``"retrain"`` (its own base network, trained under it, seed 0
  published as ``data/readings/<name>/base/model.pt``) or ``"per-seed"`` (target seed s starts
  from base seed s, all ten retrained).
* ``compare_with``: the reading its verdicts are compared with: the reference, or the ``bf16``
  reading for readings run in bf16 (never bf16 against fp32).

This module is data and imports only ``sim.cases`` and ``readings.template`` (the ``template``
reading's learner and its cost). The layer's one floor above ``sim/``: every layer above reads it.

May import: ``sim/``.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from shipcolav.readings import template
from shipcolav.sim.cases import TARGET_CASES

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
class Reading:
    """A named set of changes to the reference (see the module docstring)."""

    name: str
    summary: str
    """What the reading is, in one line."""
    changes: tuple[str, ...]
    """What each change sets, one line each; why, change by change, is docs/record/readings.md's."""
    dqn: Mapping[str, Any] = field(default_factory=dict)
    simulator: Mapping[str, Any] = field(default_factory=dict)
    cases: tuple[str, ...] = TARGET_CASES
    base: str = "reference"
    compare_with: str = REFERENCE
    omitted: tuple[str, ...] = ()
    """Target cases the reading changes but does not run (for cost). Not in ``definition()``: it
    changes no run."""
    registered_cases: tuple[str, ...] | None = None
    """The case list the reading was registered with, where it later runs more cases under the
    same learner (``template``: registered on cases 1 and 4, cases 2 and 3 added once their cost
    was accepted). ``definition()`` keeps this list, so the runs stored before the extension keep
    their configuration hash and the new cases' runs are keyed by the same definition; None: the
    registered list is ``cases``."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dqn", MappingProxyType(dict(self.dqn)))
        object.__setattr__(self, "simulator", MappingProxyType(dict(self.simulator)))
        if self.base not in BASES:
            raise ValueError(f"reading {self.name}: base {self.base!r} is not one of {BASES}")
        unknown = sorted(set(self.cases) - set(TARGET_CASES))
        if unknown:
            raise ValueError(f"reading {self.name}: unknown cases {unknown}")
        if set(self.omitted) & set(self.cases) or set(self.omitted) - set(TARGET_CASES):
            raise ValueError(f"reading {self.name}: omitted cases {list(self.omitted)} must be "
                             "target cases it does not run")
        if self.registered_cases is not None and set(self.registered_cases) - set(self.cases):
            raise ValueError(f"reading {self.name}: registered cases "
                             f"{list(self.registered_cases)} must be among its cases")
        if "episodes" in self.dqn and self.reused_cases():
            raise ValueError(f"reading {self.name} sets episodes, so it cannot reuse the "
                             f"reference's {list(self.reused_cases())} (runs of another length)")

    def reused_cases(self) -> tuple[str, ...]:
        """The target cases whose runs are the reference's: neither retrained nor omitted."""
        return tuple(c for c in TARGET_CASES if c not in self.cases and c not in self.omitted)

    def env_kwargs(self) -> dict[str, Any]:
        """The settings this reading gives the simulator: ``ShipEnv(case, **env_kwargs())``."""
        return dict(self.simulator)

    def apply(self, settings: Mapping[str, Any], keep: Collection[str] = ()) -> dict[str, Any]:
        """A run's ``DQNConfig`` fields ``settings`` as this reading runs them: its ``dqn`` over
        them (its run length among them) and ``reading`` its name; but a setting in ``keep``
        (a command line's flag) is kept, for ``DQNConfig`` to refuse if it is not the reading's."""
        return {**settings, **{k: v for k, v in self.dqn.items() if k not in keep},
                "reading": self.name}

    def definition(self) -> dict[str, Any]:
        """What the reading changes, as JSON-ready data (it enters the configuration hash; the
        wording of ``summary`` and ``changes`` does not)."""
        return {"name": self.name, "dqn": dict(sorted(self.dqn.items())),
                "simulator": dict(sorted(self.simulator.items())),
                "cases": list(self.cases if self.registered_cases is None
                              else self.registered_cases),
                "base": self.base}


READINGS: dict[str, Reading] = {}


def _register(reading: Reading) -> None:
    READINGS[reading.name] = reading


_register(Reading(
    "bf16",
    "the reference in bf16 on the CPU's matrix units: the base network and every run",
    ("precision fp32 -> bf16 (DQNConfig.precision; bf16.Bf16Weights), for the base network and "
     "every run; nothing else changes",),
    dqn={"precision": "bf16"},
    base="retrain",
))

_register(Reading(
    "head-on",
    "case 2's target ship 2 is judged head-on, as the paper builds case 2",
    ("the scenario's head-on ship (a target ship whose course is reciprocal, within "
     f"{HEAD_ON_ROUTE_HALF_SECTOR_DEG:g} deg, to the own ship's starting course to the "
     "waypoint: in these scenarios case 2's target ship 2 only) is judged, when it enters R, "
     "against the own ship's course to the waypoint: head-on if it bears within "
     f"+-{HEAD_ON_ROUTE_HALF_SECTOR_DEG:g} deg of that course on a reciprocal course; every "
     "other ship and every other case is judged as in the reference",),
    simulator={"head_on": "route", "head_on_half_sector_deg": HEAD_ON_ROUTE_HALF_SECTOR_DEG},
    cases=("case2",),
))

IN_BF16 = ("precision fp32 -> bf16 (as the bf16 reading), compared with the bf16 reading, never "
           "with the fp32 reference")
"""The change a reading run in bf16 carries besides its own (docs/record/readings.md says why)."""

_register(Reading(
    "exploit-early",
    "epsilon falls from 1 to 0.05 over the first 10 % of the episodes instead of 50 %",
    ("exploration_fraction 0.5 -> 0.1, for the base network and every run", IN_BF16),
    dqn={"exploration_fraction": 0.1, "precision": "bf16"},
    base="retrain",
    compare_with="bf16",
))

SCHEDULE_DECISIONS_PER_EPISODE = 5.28
"""Median decisions per episode over the 410 reference runs (result.json: decisions / episodes;
checked against data/ by ``paper_tests/readings/test_readings.py``)."""

SCHEDULE_LONGEST_RUN = 4513
"""Most decisions of any reference run (case 1), checked the same way."""

_register(Reading(
    "schedule",
    "learning_starts, target_sync and buffer_size re-derived from the measured episode length",
    ("learning_starts 300 -> 53 decisions (10 episodes of "
     f"{SCHEDULE_DECISIONS_PER_EPISODE} decisions)",
     "target_sync 250 -> 53 decisions (a sync about every 10 episodes)",
     f"buffer_size 10,000 -> 5,000 transitions (holds the longest run, {SCHEDULE_LONGEST_RUN:,} "
     "decisions)",
     IN_BF16),
    dqn={"learning_starts": 53, "target_sync": 53, "buffer_size": 5000, "precision": "bf16"},
    base="retrain",
    compare_with="bf16",
))

_register(Reading(
    "base-per-seed",
    "target seed s transfers from base seed s instead of every seed from base seed 0",
    ("the transfer runs of target seed s start from the base run of seed s (retrained, checked "
     "byte for byte against the bf16 reading's base curves before any transfer); nothing else "
     "changes",
     IN_BF16),
    dqn={"precision": "bf16"},
    base="per-seed",
    compare_with="bf16",
))

_register(Reading(
    "template",
    "the learner of the Double-Dueling-DQN notebook the paper's network matches",
    ("network paper -> template (network.TemplateQNetwork): conv1 ... conv4 as the paper's but "
     "without biases; the dueling head reads conv4's halves, channels 0-99 the advantage stream "
     "(7 outputs), 100-199 the value stream (1), each one bias-free linear layer initialised "
     "Glorot uniform; Q = V + (A - mean A)",
     "double_dqn False -> True: the online network picks a' = argmax Q(s', .), the target network "
     "values it",
     "loss huber -> mse (the mean squared TD error); Adam 1e-4 and batch 32 as the reference",
     "max_grad_norm 10 -> None: no gradient clipping",
     "target_update_tau None -> 0.001: after every gradient step theta_target <- 0.001 * theta + "
     "0.999 * theta_target (target_sync unused); the target starts equal to the online network",
     "train_frequency 1 -> 4: one gradient step every 4 decisions",
     "learning_starts 300 -> 10,000; epsilon_schedule episodes -> decisions with "
     "exploration_decisions 10,000 and epsilon_end 0.05 -> 0.1: uniform random actions for the "
     "first 10,000 decisions and no training, then epsilon from 1 to 0.1 linearly over 10,000 "
     "decisions, evaluated per decision",
     "buffer_size 10,000 -> 50,000 transitions (about 2.1 GB per run when full)",
     f"episodes 400 -> {template.TEMPLATE_EPISODES:,} per run, for the base network and every run",
     "precision bf16, compared with the bf16 reading; base network retrained under this reading",
     "cases: registered on case1 and case4 only (case2, case3 omitted: neither run nor reused)",
     "cases extended to case2 and case3 under the same definition: every setting above "
     "unchanged, the same base network, definition() still listing the registered cases 1 and 4 "
     "(registered_cases), so the runs stored before keep their hashes and the new runs are keyed "
     "as they would have been had all four been run",
     "not taken from the notebook: its replay (an episode's transitions added at the episode's "
     "end, minibatches drawn without replacement), its raw 0-255 pixels, its +-1 rewards, its "
     "50-step episodes"),
    dqn=template.TEMPLATE_DQN,
    cases=TARGET_CASES,
    registered_cases=template.TEMPLATE_CASES,
    base="retrain",
    compare_with="bf16",
))


def env_kwargs(name: str) -> dict[str, Any]:
    """The ``ShipEnv`` settings of the reading called ``name`` ({} for the reference, whose
    simulator is the default); a ValueError naming the known readings otherwise."""
    reading = get_reading(name)
    return {} if reading is None else reading.env_kwargs()


def apply(name: str, settings: Mapping[str, Any], keep: Collection[str] = ()) -> dict[str, Any]:
    """``Reading.apply`` of the reading called ``name`` (the reference: ``settings`` and its name);
    a ValueError naming the known readings otherwise."""
    reading = get_reading(name)
    return {**settings, "reading": REFERENCE} if reading is None else reading.apply(settings, keep)


def get_reading(name: str) -> Reading | None:
    """The reading called ``name`` (None for the reference); a ValueError in one line naming
    the known ones otherwise."""
    if name == REFERENCE:
        return None
    if name not in READINGS:
        raise ValueError(f"unknown reading {name!r}; known: {', '.join([REFERENCE, *READINGS])}")
    return READINGS[name]


def results_root(name: str, root: Path) -> Path:
    """Where reading ``name`` stores its runs under the results root ``root`` (``data/``): the
    root itself for the reference, ``{root}/readings/{name}`` for any other reading."""
    return Path(root) if name == REFERENCE else Path(root) / "readings" / name


def names() -> tuple[str, ...]:
    """Every reading's name, the reference first."""
    return (REFERENCE, *READINGS)
