"""Case-pair similarity, measured: the base network against each case's baselines.

Two measures, both of the base network (base seed 0, the one
every transfer starts from) against each case's from-scratch baselines (10 seeds):

* **behavioural**: the base network's greedy policy played zero-shot in the case (outcome and
  return, against the scripted and the random policy: ``normalised``), and how often its greedy
  action agrees with a baseline's on the case's probe frames (``agreement``);
* **representational**: linear CKA (Kornblith et al. 2019, ``shipcolav.analysis.cka``) per layer,
conv1 to
  conv4 (after their ReLU) and the head (the value and advantage streams' outputs, 8 numbers per
  frame), on the case's probe set. Its ceiling is CKA(base seed 0, base seed 1), two networks
  trained in the same case; its floor CKA between two untrained initialisations (the baselines'
  own, seeds 0-9, paired 0-1, 2-3, ...).

``shipcolav.study.probing`` regenerates the networks, builds the probe sets and writes
``data/similarity/measures.json`` (``read_measures``); this module only reads it, with numpy, so
figure scripts may use it, and summarises it per case (``behaviour``, ``layer_cka``).
``shipcolav.analysis.similarity`` sets these measures against the transfer gains of the stored runs.

Every statistic states its input's shape (after rliable).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from shipcolav import paths
from shipcolav.analysis.estimates import Estimate
from shipcolav.architecture import BASELINE_LEVEL
from shipcolav.runs import results
from shipcolav.sim.cases import TARGET_CASES

MEASURE_LAYERS: tuple[str, ...] = ("conv1", "conv2", "conv3", "conv4", "head")
"""Where CKA is measured: each conv layer's output after its ReLU, and the head's (value,
advantage) outputs."""

PAPER_ORDER: dict[str, float] = {"case1": 3.5, "case2": 3.5, "case3": 2.0, "case4": 1.0}
"""§5.1-5.2's ranking of the cases by similarity to the base case, as ranks (high = similar):
cases 1 and 2 "approximately equivalent" and high, case 3 lower, case 4 lowest."""

SHARED_INIT_SEED = 0
"""The baseline seed whose untrained initialisation is the base network's own: base seed 0 (=
``shipcolav.study.grid_plan.BASE_SEED``) and every case's baseline seed 0 start from the same
weights (``transfer.build_network`` seeds the initialisation with the run's seed). Their similarity
is partly that shared start, so the measures compare the base network with the other nine seeds
only (every pair here then starts from two different initialisations, as the ceiling and the
floor do); seed 0 is reported apart (``LayerCKA.shared_init``)."""

MEASURES = paths.PAPER_DATA / "similarity" / "measures.json"


# --- The stored measures (data/similarity/measures.json) ----------------------------------------


class MeasuresError(ValueError):
    """measures.json is missing, unreadable or lacks what a measure needs (the message says)."""


@dataclass(frozen=True)
class CaseMeasures:
    """What ``shipcolav.study.probing.measure`` stored for one target case."""

    case: str
    n_frames: int
    sources: tuple[str, ...]
    """Per probe frame: "greedy seed=S" (stored greedy episode of baseline seed S), "zero-shot"
    (the base network's own greedy episode in the case) or "random E" (random episode E)."""
    actions: Mapping[str, np.ndarray]
    """Network id -> its greedy action on every probe frame, shape ``(n_frames,)``."""
    networks: tuple[str, ...]
    """The ids indexing ``cka``'s rows and columns."""
    cka: Mapping[str, np.ndarray]
    """Layer of ``MEASURE_LAYERS`` -> linear CKA of every pair of ``networks``, shape
    ``(n_networks, n_networks)``."""
    zero_shot: Mapping[str, Any]
    """The base network's greedy episode: outcome, return, decisions."""
    random_return: float
    """Mean return of the uniform random policy (``random_episodes`` episodes)."""
    scripted_return: float
    """Return of the better scripted policy (``scripted_policy``)."""
    scripted_policy: str
    scripted: Mapping[str, Any]
    """Both scripted policies: name -> outcome, return, decisions."""

    def pair(self, layer: str, a: str, b: str) -> float:
        """CKA of networks ``a`` and ``b`` at ``layer``."""
        i, j = self.networks.index(a), self.networks.index(b)
        return float(self.cka[layer][i, j])


@dataclass(frozen=True)
class Measures:
    """``measures.json`` as read: per case, and which baseline seeds are in."""

    cases: Mapping[str, CaseMeasures]
    seeds: Mapping[str, tuple[int, ...]]
    """Case -> the baseline seeds whose network was regenerated and verified, and measured."""
    missing: Mapping[str, tuple[int, ...]]
    """Case -> the baseline seeds not (yet) measured; empty tuples when complete."""
    expected_seeds: tuple[int, ...]
    ceiling_seed: int
    floor_pairs: tuple[tuple[int, int], ...]
    probe: Mapping[str, Any]
    """How the probe sets were made (random episodes, seed, frame hashes)."""
    regenerated: Mapping[str, Any]
    """``regenerated.json``'s entries of the networks measured: every check."""

    @property
    def complete(self) -> bool:
        return not any(self.missing.values())

    def missing_runs(self) -> list[str]:
        """``results.run_label`` of the baseline run of every expected seed not measured."""
        return [results.run_label(case, "baseline", BASELINE_LEVEL, s)
                for case, seeds in self.missing.items() for s in seeds]


def baseline_id(case: str, seed: int) -> str:
    """The network id of a case's baseline run: ``"{case}/baseline/seed={seed}"``."""
    return f"{case}/baseline/seed={seed}"


def init_id(seed: int) -> str:
    """The network id of an untrained initialisation (``transfer.build_network`` with ``seed``):
    ``"init/seed={seed}"``, the starting point of the baselines of that seed."""
    return f"init/seed={seed}"


BASE_ID = "base"
CEILING_ID = "base/seed=1"


PROBE_SUBSETS: tuple[str, ...] = ("greedy", "random")
"""The parts of the probe sets CKA is also stored on (``shipcolav.study.probing.PROBE_SUBSETS``)."""


def read_measures_json(path: Path, how: str) -> Any:
    """A measures file's JSON; a ``MeasuresError`` naming it when it is missing (saying ``how``
    it is made) or unreadable."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MeasuresError(f"{path} does not exist: run {how}") from None
    except (OSError, ValueError) as exc:
        raise MeasuresError(f"{path} is not readable JSON ({exc})") from None


def read_measures(path: str | os.PathLike = MEASURES, strict: bool = False,
                  subset: str | None = None) -> Measures:
    """Read ``measures.json``.

    Args:
        path: the file ``shipcolav.study.probing measure`` wrote.
        strict: refuse (``MeasuresError`` naming them) when any expected baseline seed is missing.
        subset: None: CKA on the whole probe set; one of ``PROBE_SUBSETS``: CKA on that part of
            it only (every other measure is the same).

    Raises:
        MeasuresError: missing or unreadable file, or (strict) missing seeds.
    """
    path = Path(path)
    data = read_measures_json(path, "`python -m shipcolav.study.probing regenerate` and then "
                                    "`... measure`")
    try:
        cases = {}
        for case, c in data["cases"].items():
            cases[case] = CaseMeasures(
                case=case, n_frames=int(c["n_frames"]), sources=tuple(c["sources"]),
                actions={k: np.asarray(v, dtype=int) for k, v in c["actions"].items()},
                networks=tuple(c["networks"]),
                cka={layer: np.asarray(m, dtype=float) for layer, m in
                     (c["cka"] if subset is None else c["cka_subsets"][subset]).items()},
                zero_shot=c["zero_shot"], random_return=float(c["random"]["mean"]),
                scripted_return=float(c["scripted"][c["scripted_best"]]["return"]),
                scripted_policy=c["scripted_best"], scripted=c["scripted"],
            )
        measures = Measures(
            cases=cases,
            seeds={k: tuple(v) for k, v in data["seeds"].items()},
            missing={k: tuple(v) for k, v in data["missing"].items()},
            expected_seeds=tuple(data["expected_seeds"]), ceiling_seed=int(data["ceiling_seed"]),
            floor_pairs=tuple(tuple(p) for p in data["floor_pairs"]), probe=data["probe"],
            regenerated=data["regenerated"],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise MeasuresError(f"{path} lacks {exc} (rewrite it with "
                            "`python -m shipcolav.study.probing "
                            "measure`)") from None
    absent = [c for c in TARGET_CASES if c not in measures.cases]
    if absent:
        raise MeasuresError(f"{path} has no measures of {', '.join(absent)}")
    if strict and not measures.complete:
        raise MeasuresError(f"{path}: {len(measures.missing_runs())} baseline network(s) not "
                            "measured (not yet regenerated and verified): "
                            + ", ".join(measures.missing_runs()))
    return measures


# --- Behavioural similarity ---------------------------------------------------------------------


def normalised(score: np.ndarray | float, random_return: float,
               scripted_return: float) -> np.ndarray:
    """``(score - random) / (scripted - random)``: 0 at the random policy, 1 at the scripted one.

    Args:
        score: any shape; returns (or per-run statistics of returns) of one case.
    """
    return (np.asarray(score, dtype=float) - random_return) / (scripted_return - random_return)


def agreement(actions_a: np.ndarray, actions_b: np.ndarray,
              mask: np.ndarray | None = None) -> float:
    """Fraction of probe frames on which two greedy policies choose the same action.

    Args:
        actions_a, actions_b: shape ``(n_frames,)``.
        mask: optional boolean ``(n_frames,)``: the frames counted.
    """
    a, b = np.asarray(actions_a), np.asarray(actions_b)
    if a.shape != b.shape:
        raise ValueError(f"two action vectors of one length are needed, got {a.shape}, {b.shape}")
    same = a == b
    if mask is not None:
        same = same[np.asarray(mask, dtype=bool)]
    return float(same.mean()) if same.size else math.nan


@dataclass(frozen=True)
class Behaviour:
    """Behavioural similarity of the base network to one case."""

    case: str
    zero_shot_outcome: str
    zero_shot_return: float
    zero_shot_normalised: float
    random_return: float
    scripted_return: float
    scripted_policy: str
    agreement_base: Estimate
    """Base network vs each baseline seed but ``SHARED_INIT_SEED``, over every probe frame."""
    agreement_base_greedy: Estimate
    """The same over the frames along the baselines' stored greedy episodes only."""
    agreement_within: Estimate
    """Baseline seed vs baseline seed (every pair; a range): how much two from-scratch solutions
    agree."""
    agreement_init: Estimate
    """Untrained initialisation vs each baseline seed of another seed (a range): the chance
    level."""


def compared_seeds(m: Measures, case: str) -> tuple[int, ...]:
    """The measured baseline seeds of ``case`` compared with the base network: all but
    ``SHARED_INIT_SEED``."""
    return tuple(s for s in m.seeds[case] if s != SHARED_INIT_SEED)


def behaviour(m: Measures, case: str) -> Behaviour:
    """The behavioural measures of ``case`` (see ``Behaviour``)."""
    c = m.cases[case]
    seeds = m.seeds[case]
    compared = compared_seeds(m, case)
    base = c.actions[BASE_ID]
    greedy = np.array([s.startswith("greedy") for s in c.sources])
    baselines = {s: c.actions[baseline_id(case, s)] for s in seeds}
    within = [agreement(baselines[s], baselines[t]) for i, s in enumerate(seeds)
              for t in seeds[i + 1:]]
    chance = [agreement(c.actions[init_id(s)], baselines[t]) for s in m.expected_seeds
              for t in seeds if s != t]
    ret = float(c.zero_shot["return"])
    return Behaviour(
        case=case, zero_shot_outcome=str(c.zero_shot["outcome"]), zero_shot_return=ret,
        zero_shot_normalised=float(normalised(ret, c.random_return, c.scripted_return)),
        random_return=c.random_return, scripted_return=c.scripted_return,
        scripted_policy=c.scripted_policy,
        agreement_base=Estimate.of([agreement(base, baselines[s]) for s in compared]),
        agreement_base_greedy=Estimate.of([agreement(base, baselines[s], greedy)
                                           for s in compared]),
        agreement_within=Estimate.range_of(within),
        agreement_init=Estimate.range_of(chance),
    )


# --- Representational similarity ----------------------------------------------------------------


@dataclass(frozen=True)
class LayerCKA:
    """CKA at one layer in one case: base vs baselines, with ceiling, floor and references."""

    case: str
    layer: str
    base: Estimate
    """CKA(base network, baseline seed s), over the measured seeds but ``SHARED_INIT_SEED``."""
    per_seed: Mapping[int, float]
    """Every measured seed, ``SHARED_INIT_SEED`` included."""
    shared_init: float
    """CKA(base network, baseline seed ``SHARED_INIT_SEED``): the pair with one initialisation
    (NaN when that seed is not measured)."""
    ceiling: float
    """CKA(base seed 0, base seed 1)."""
    floor: Estimate
    """CKA(init a, init b) over ``Measures.floor_pairs``."""
    within: Estimate
    """CKA(baseline seed s, baseline seed t), every pair (a range): two from-scratch networks of
    the case."""
    base_init: Estimate
    """CKA(base network, init s), s not ``SHARED_INIT_SEED``: the base against untrained
    networks."""

    @property
    def relative(self) -> float:
        """Where the base-vs-baseline CKA lies between floor (0) and ceiling (1)."""
        return (self.base.value - self.floor.value) / (self.ceiling - self.floor.value)


def layer_cka(m: Measures, case: str, layer: str) -> LayerCKA:
    """The representational measures of ``case`` at ``layer`` (see ``LayerCKA``)."""
    c = m.cases[case]
    seeds = m.seeds[case]
    per_seed = {s: c.pair(layer, BASE_ID, baseline_id(case, s)) for s in seeds}
    within = [c.pair(layer, baseline_id(case, s), baseline_id(case, t))
              for i, s in enumerate(seeds) for t in seeds[i + 1:]]
    return LayerCKA(
        case=case, layer=layer,
        base=Estimate.of([per_seed[s] for s in compared_seeds(m, case)]), per_seed=per_seed,
        shared_init=per_seed.get(SHARED_INIT_SEED, math.nan),
        ceiling=c.pair(layer, BASE_ID, CEILING_ID),
        floor=Estimate.of([c.pair(layer, init_id(a), init_id(b)) for a, b in m.floor_pairs]),
        within=Estimate.range_of(within),
        base_init=Estimate.of([c.pair(layer, BASE_ID, init_id(s)) for s in m.expected_seeds
                               if s != SHARED_INIT_SEED]),
    )


def rank_against_paper(values: Mapping[str, float]) -> float:
    """Spearman's rho between a measured similarity per case and the paper's ranking
    (``PAPER_ORDER``); 1: the measure orders the cases as §5 says.

    Args:
        values: case -> similarity, for the four target cases.
    """
    cases = list(TARGET_CASES)
    return float(stats.spearmanr([PAPER_ORDER[c] for c in cases],
                                 [values[c] for c in cases]).statistic)


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rho of two sequences of one length (NaN when either is constant)."""
    return _rho(np.asarray(x, dtype=float), np.asarray(y, dtype=float))


def _rho(x: np.ndarray, y: np.ndarray) -> float:
    if np.all(x == x[0]) or np.all(y == y[0]):
        return math.nan
    return float(stats.spearmanr(x, y).statistic)
