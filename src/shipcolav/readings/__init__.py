"""Readings: named, pre-registered sets of changes to the frozen reference.

Why readings exist, and the rule they follow, are in docs/guide/decisions.md#readings.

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
class Change:
    """One change of a reading: what it sets, and the paper's words or measurement it rests on."""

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
    (Change(
        "precision fp32 -> bf16 (DQNConfig.precision; bf16.Bf16Weights), for the base network "
        "and every run; nothing else changes",
        "bf16 halves the cost of a run, so the other readings may run in bf16 once this "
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
        "head-on ship (Fig. 4). Measured on the reference "
        "(paper_tests/readings/test_readings.py): in 100 uniform random episodes of case 2 "
        "(numpy default_rng(0)) target ship 2 is first judged crossing give-way 53 times, "
        "stand-on 47 times and head-on never, and the scripted right-turn path judges it "
        "stand-on: the own ship has turned before it comes within R, and the reference's +-6 "
        "deg bow sector follows the heading."),),
    simulator={"head_on": "route", "head_on_half_sector_deg": HEAD_ON_ROUTE_HALF_SECTOR_DEG},
    cases=("case2",),
))

IN_BF16 = Change(
    "precision fp32 -> bf16 (as the bf16 reading), compared with the bf16 reading, never with "
    "the fp32 reference",
    "bf16 is harmless by the criterion pre-registered in docs/guide/performance.md "
    "(data/bf16_grid.md): the base case is equivalent, 4 of the 43 claims of version 2 flip, "
    "each to or from inconclusive, and 4 of the 40 grid cells differ from fp32 in AUC "
    "(binomial p 0.138), 1 in the last-20 % reward (p 0.871); and a bf16 run costs about half "
    "an fp32 one (benchmarks/RESULTS.md)")
"""The change a reading run in bf16 carries besides its own (``bf16_grid.md`` says why)."""

_register(Reading(
    "exploit-early",
    "epsilon falls from 1 to 0.05 over the first 10 % of the episodes instead of 50 %",
    (Change(
        "exploration_fraction 0.5 -> 0.1, for the base network and every run",
        "§5.1.2: transfer 'shows higher reward than the baseline at the beginning'; with "
        "epsilon = 1 at the start and falling over half of the run a transferred network barely "
        "acts in the first episodes, which makes such a head start impossible by construction."),
     IN_BF16),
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
        "change alone cannot change a run (uniform sampling over the transitions stored)"),
     IN_BF16),
    dqn={"learning_starts": 53, "target_sync": 53, "buffer_size": 5000, "precision": "bf16"},
    base="retrain",
    compare_with="bf16",
))


_register(Reading(
    "base-per-seed",
    "target seed s transfers from base seed s instead of every seed from base seed 0",
    (Change(
        "the transfer runs of target seed s start from the base run of seed s (retrained, "
        "checked byte for byte against the bf16 reading's base curves before any transfer); "
        "nothing else changes",
        "measured on the reference (README, 'The base case learns'): the ten base seeds split "
        "5/5 between turning to starboard first and to port first, and every reference transfer "
        "starts from seed 0, a starboard-turning one, so the transferred features may depend "
        "on which base network was picked"),
     IN_BF16),
    dqn={"precision": "bf16"},
    base="per-seed",
    compare_with="bf16",
))


# --- template: the learner the paper most probably ran -------------------------------------------

_ALL_HOURS = template.template_grid_hours(TARGET_CASES, template.TEMPLATE_DQN)
_RUN_HOURS = template.template_grid_hours(template.TEMPLATE_CASES, template.TEMPLATE_DQN)
_CASE4 = template.template_schedule("case4", template.TEMPLATE_DQN)
_CASE4_AT_6000 = template.template_schedule("case4", template.TEMPLATE_DQN, 6000)

_register(Reading(
    "template",
    "the learner of the Double-Dueling-DQN notebook the paper's network matches",
    (Change(
        "network paper -> template (network.TemplateQNetwork): conv1 ... conv4 as the paper's "
        "but without biases; the dueling head reads conv4's halves, channels 0-99 the advantage "
        "stream (7 outputs), 100-199 the value stream (1), each one bias-free linear layer "
        "initialised Glorot uniform; Q = V + (A - mean A)",
        "A. Juliani, 'Simple Reinforcement Learning with Tensorflow Part 4', awjuliani/"
        "DeepRL-Agents, Double-Dueling-DQN.ipynb: 'self.conv1 = slim.conv2d(inputs=self.imageIn,"
        "num_outputs=32,kernel_size=[8,8],stride=[4,4],padding=VALID, biases_initializer=None)' "
        "and likewise 64@4x4/2, 64@3x3/1, h_size@7x7/1 (slim's defaults: ReLU, Glorot-uniform "
        "weights); 'self.streamAC,self.streamVC = tf.split(self.conv4,2,3)'; 'self.AW = "
        "tf.Variable(xavier_init([h_size//2,env.actions]))', 'self.VW = tf.Variable("
        "xavier_init([h_size//2,1]))' with 'xavier_init = tf.contrib.layers.xavier_initializer()' "
        "(uniform by default), as in the notebook's later revision (8e72b7e, which also sizes "
        "conv4 by h_size; its earlier revision 0685c12 drew AW and VW from tf.random_normal): a "
        "2024 paper would have copied the later one; h_size = 512 there, 200 in the paper (§4), "
        "whose '4 conv + 2 fc' this head is"),
     Change(
        "double_dqn False -> True: the online network picks a' = argmax Q(s', .), the target "
        "network values it",
        "the notebook: 'Below we perform the Double-DQN update to the target Q-values': 'Q1 = "
        "sess.run(mainQN.predict, ... trainBatch[:,3])', 'Q2 = sess.run(targetQN.Qout, ...)', "
        "'doubleQ = Q2[range(batch_size),Q1]', 'targetQ = trainBatch[:,2] + (y*doubleQ * "
        "end_multiplier)' with y = .99 (the reference's gamma)"),
     Change(
        "loss huber -> mse (the mean squared TD error); Adam 1e-4 and batch 32 as the reference",
        "the notebook: 'self.td_error = tf.square(self.targetQ - self.Q)', 'self.loss = "
        "tf.reduce_mean(self.td_error)', 'tf.train.AdamOptimizer(learning_rate=0.0001)', "
        "'batch_size = 32'"),
     Change(
        "max_grad_norm 10 -> None: no gradient clipping",
        "the notebook: 'self.updateModel = self.trainer.minimize(self.loss)', Adam on the raw "
        "gradient"),
     Change(
        "target_update_tau None -> 0.001: after every gradient step theta_target <- 0.001 * "
        "theta + 0.999 * theta_target (target_sync unused); the target starts equal to the "
        "online network",
        "the notebook: 'tau = 0.001 #Rate to update target network toward primary network', "
        "'updateTarget(targetOps,sess) #Update the target network toward the primary network.' "
        "after each 'mainQN.updateModel', with 'assign((var.value()*tau) + ((1-tau)*...))'. Its "
        "target network starts from its own initialisation (8e72b7e makes no initial update; "
        "0685c12's comment 'Set the target network to be equal to the primary network' runs "
        "one tau step); we start it equal, as every reading does, so a transferred network's "
        "target holds the transferred layers too"),
     Change(
        "train_frequency 1 -> 4: one gradient step every 4 decisions",
        "the notebook: 'update_freq = 4 #How often to perform a training step.', 'if total_steps "
        "% (update_freq) == 0'"),
     Change(
        "learning_starts 300 -> 10,000; epsilon_schedule episodes -> decisions with "
        "exploration_decisions 10,000 and epsilon_end 0.05 -> 0.1: uniform random actions for "
        "the first 10,000 decisions and no training, then epsilon from 1 to 0.1 linearly over "
        "10,000 decisions, evaluated per decision",
        "the notebook: 'pre_train_steps = 10000 #How many steps of random actions before "
        "training begins.', 'startE = 1', 'endE = 0.1', 'annealing_steps = 10000.', 'if "
        "np.random.rand(1) < e or total_steps < pre_train_steps', 'if total_steps > "
        "pre_train_steps: if e > endE: e -= stepDrop'"),
     Change(
        "buffer_size 10,000 -> 50,000 transitions (about 2.1 GB per run when full)",
        "the notebook: 'def __init__(self, buffer_size = 50000)'"),
     Change(
        f"episodes 400 -> {template.TEMPLATE_EPISODES:,} per run, for the base network and "
        "every run",
        "the notebook runs 10,000 episodes of at most 50 steps; ours are the simulator's "
        f"(median {SCHEDULE_DECISIONS_PER_EPISODE} decisions). The schedule needs 20,000 "
        "decisions to finish, and learning should then settle at epsilon 0.1 over at least as "
        "many decisions as the annealing took (10,000). Uniform random episodes are shortest in "
        f"case 4 ({template.TEMPLATE_RANDOM_EPISODE_DECISIONS['case4']} decisions; "
        f"{template.TEMPLATE_LEARNED_EPISODE_DECISIONS['case4']} in the last fifth of its "
        f"reference runs), so there the random phase takes ~{_CASE4['random_episodes']:,.0f} "
        f"episodes and the annealing ~{_CASE4['anneal_episodes']:,.0f}: "
        f"{template.TEMPLATE_EPISODES:,} episodes leave "
        f"~{_CASE4['settled_decisions']:,.0f} decisions at epsilon 0.1, 6,000 would leave "
        f"~{_CASE4_AT_6000['settled_decisions']:,.0f}. A case-4 run then takes "
        f"~{_CASE4['gradient_steps']:,.0f} gradient steps, against a median of 1,814 (1,232 to "
        "4,213) in the 410 reference runs (the reviewer's question whether ~2,000 are enough)"),
     Change(
        "precision bf16, compared with the bf16 reading; base network retrained under this "
        "reading",
        "the reading's rule, fixed with it: run it in bf16 once bf16 is shown harmless (the bf16 "
        "reading), with a base network retrained under it"),
     Change(
        "cases: registered on case1 and case4 only (case2, case3 omitted: neither run nor "
        "reused)",
        "the reading's rule, fixed with it: if its measured cost would pass 8 h, run cases 1 "
        "and 4 only (the most and the least similar to the base case). At the measured cost "
        f"(TEMPLATE_COST_MS, under load) the whole grid would take ~{_ALL_HOURS:.1f} h on "
        f"{template.TEMPLATE_CORES} cores, cases 1 and 4 ~{_RUN_HOURS:.1f} h"),
     Change(
        "cases extended to case2 and case3 (2026-12-18), under the same definition: every "
        "setting above unchanged, the same base network, definition() still listing the "
        "registered cases 1 and 4 (registered_cases), so the 210 runs stored before keep their "
        "hashes and the new runs are keyed as they would have been had all four been run",
        "the paper's central finding (section 5.2: transfer gains less as the cases grow less "
        "alike) reads cases 2 and 3, so under this learner, the one most likely to be the "
        "paper's, it was never measured; its cost (about 200 runs, 3-6 h on 2 cores) was "
        "accepted for that. The runs are keyed by the definition registered on 2026-12-16, "
        "which this extension leaves as it was; the extension itself (this entry and "
        "registered_cases) was committed on 2026-12-18 at 08:02, minutes after the first case-2 "
        "runs had started at 07:55 under that unchanged definition (the grid's --cases)"),
     Change(
        "not taken from the notebook: its replay (an episode's transitions added at the "
        "episode's end, minibatches drawn without replacement), its raw 0-255 pixels, its +-1 "
        "rewards, its 50-step episodes",
        "ours store every transition at once and sample with replacement (shipcolav.agent.replay), "
        "feed pixels / 255 (the environment-network interface of every reading), scale rewards "
        "by reward_scale 0.01 (O(1) targets, as the reference), and end episodes at the "
        "simulator's TIME_LIMIT: the learner changes, the task does not")),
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
