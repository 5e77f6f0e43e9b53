"""What ``shipcolav.analysis.similarity_measures`` reads, made from the runs.

Two steps, both resumable, both writing under ``data/similarity/``:

* ``regenerate``: the networks not committed (the target cases' baselines, base seed 1),
  trained again from their stored runs and verified against them (``shipcolav.study.regeneration``);
* ``measure`` (a minute or two): builds the probe set of every target case, runs every network
  on it, and writes ``measures.json`` (committed, small): the base network's zero-shot episode,
  the scripted and random reference returns, the greedy actions of every network on every probe
  frame, and the linear CKA per layer (``cka.linear_cka``) of every pair the measures use.

The probe set of a case (``probe_frames``): the frames the network sees at every decision of the
stored greedy episodes of that case's ten baseline runs (replayed,
``stored_rollout.recover_actions``), of the base network's own zero-shot episode in it, and of
``PROBE_RANDOM_EPISODES`` uniform random episodes (numpy ``default_rng(PROBE_SEED)``), duplicates
removed, in that order.

Run: ``python -m shipcolav.study.probing regenerate`` then ``python -m shipcolav.study.probing
measure`` (``nice -n 19``: it is meant to run beside other work). Its first step trains
(``shipcolav.study.regeneration`` imports ``shipcolav.agent.dqn``), so it sits with the grid;
``replication/`` reads only its files.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.architecture import BASELINE_LEVEL, CONFIGURATIONS
from shipcolav.runs import atomic, results
from shipcolav.sim.cases import BASE_CASE, TARGET_CASES
from shipcolav.study.regeneration import (
    BASELINE_SEEDS,
    CEILING_SEED,
    SIMILARITY,
    read_regenerated,
    regenerate,
    run_name,
    verified_model,
)

MEASURES_FILE = "measures.json"


PROBE_SIZE = 400
PROBE_SEED = 0
MAX_PROBE_EPISODES = 5000
"""Our choice: every probe set holds exactly 400 distinct frames (the same size in every case,
so the CKA of one case is comparable with another's); after the stored greedy episodes, uniform
random episodes (numpy ``default_rng(PROBE_SEED)``) fill it, at most ``MAX_PROBE_EPISODES``."""

RANDOM_EPISODES = 200
"""Episodes of the uniform random policy whose mean return normalises the scores (as the
learning curves' starting level, ``scripted.random_policy_returns``, seed 0)."""

SCRIPTED = {"turn right, then look ahead": 6, "turn left, then look ahead": 0}
"""The scripted policies (``scripted.FirstTurnThenLookahead`` with Table 1's a7 = 25 deg to
starboard or a1 = 25 deg to port first). The better of the two per case is the normalisation's
top: a policy that reads the true state and plans two decisions ahead on the true simulator, so
it stands for what the task allows; the better one, because which side is right depends on the
case (case 4 punishes the right turn)."""

FLOOR_PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (2, 3), (4, 5), (6, 7), (8, 9))

PROBE_SUBSETS = {"greedy": "greedy", "random": "random"}
"""CKA is also stored on two parts of each probe set (subset -> the source prefix of its
frames): the frames along stored greedy episodes and the random episodes' frames, since the
cases' probe sets mix the two in different proportions."""


def _frames_sha256(frames: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(frames).tobytes()).hexdigest()


def _episode_frames(env: Any, policy: Any) -> list[np.ndarray]:
    """The frames the network sees at every decision of one episode (``policy(obs)`` acts)."""
    from shipcolav.sim.rollout import Episode

    return [step.obs for step in Episode(env, policy, seed=0)]


def load_network(path: str | os.PathLike | None, seed: int | None = None) -> Any:
    """A ``QNetwork`` from a model.pt, or (``path`` None) the untrained initialisation of
    ``seed``, as ``transfer.build_network`` makes it for a baseline run of that seed."""
    from shipcolav.agent import transfer
    from shipcolav.agent.evaluate import load_q_network

    if path is None:
        return transfer.build_network("baseline", BASELINE_LEVEL, None, None, int(seed)).eval()
    return load_q_network(path)[0]


def probe_frames(case: Any, data: Path = paths.PAPER_DATA, base_model: Path | None = None,
                 size: int = PROBE_SIZE, runs: Sequence[tuple[str, str, int]] | None = None,
                 short_ok: bool = False) -> tuple[np.ndarray, list[str]]:
    """The probe set of ``case``: ``size`` distinct frames ``(size, 84, 84, 3)`` uint8 and, per
    frame, where it first came from, in this order:

    * "greedy {method}/layers={level}/seed={s}": the decisions of every stored greedy episode of
      the case (``greedy.json`` of each run of the grid, baselines first; replayed,
      ``stored_rollout.recover_actions``): the states the case's trained policies visit;
    * "zero-shot": the base network's own greedy episode in the case;
    * "random {e}": uniform random episodes, until ``size`` frames are found.

    ``runs``: the (method, level, seed) whose greedy episodes are read, in order (None: every
    configuration of the grid for ``BASELINE_SEEDS``; the Imazu study passes its own runs).
    ``short_ok``: return the frames found when fewer than ``size`` exist (a situation whose every
    episode collides within a decision or two), instead of raising. ``case``: a case's name, or a
    case file's checked description (``encounters.CaseSpec``), whose runs are stored by its name.

    Raises:
        RuntimeError: fewer than ``size`` distinct frames after ``MAX_PROBE_EPISODES`` random
            episodes.
    """
    from shipcolav.agent.evaluate import greedy_policy
    from shipcolav.runs import stored_rollout
    from shipcolav.sim.env import ACTIONS, ShipEnv

    env = ShipEnv(case)
    name = case if isinstance(case, str) else case.name
    seen: set[bytes] = set()
    frames: list[np.ndarray] = []
    sources: list[str] = []

    def add(episode: list[np.ndarray], source: str) -> None:
        for frame in episode:
            key = frame.tobytes()
            if key not in seen and len(frames) < size:
                seen.add(key)
                frames.append(frame)
                sources.append(source)

    if runs is None:
        runs = [(method, level, seed) for method, level in CONFIGURATIONS
                for seed in BASELINE_SEEDS]
    for method, level, seed in runs:
        directory = results.run_dir(data, name, method, level, seed)
        stored = stored_rollout.read_rollout(directory / results.GREEDY_FILE)
        actions = stored_rollout.recover_actions(stored, env)
        add(_episode_frames(env, stored_rollout.replay_policy(actions)),
            f"greedy {method}/layers={level}/seed={seed}")
    base = load_network(base_model or paths.BASE_CHECKPOINT)
    add(_episode_frames(env, greedy_policy(base)), "zero-shot")
    rng = np.random.default_rng(PROBE_SEED)
    for episode in range(MAX_PROBE_EPISODES):
        if len(frames) == size:
            break
        add(_episode_frames(env, lambda obs: int(rng.integers(len(ACTIONS)))), f"random {episode}")
    env.close()
    if len(frames) < size and not short_ok:
        raise RuntimeError(f"{name}: only {len(frames)} distinct frames after "
                           f"{MAX_PROBE_EPISODES} random episodes")
    return np.stack(frames), sources


def activations(q_network: Any, frames: np.ndarray) -> dict[str, np.ndarray]:
    """Per layer of ``similarity_measures.MEASURE_LAYERS``, the network's activations on ``frames``
    ``(n, 84, 84, 3)``: each conv layer's output after its ReLU, flattened ``(n, C * H * W)``, and
    the head's value and advantage outputs ``(n, 8)``; plus ``"q"``, the Q-values ``(n, 7)``."""
    import torch

    from shipcolav.agent.network import to_network_input

    trunk = q_network.conv_trunk
    out: dict[str, np.ndarray] = {}
    with torch.inference_mode():
        x = to_network_input(torch.from_numpy(np.ascontiguousarray(frames)))
        for name in ("conv1", "conv2", "conv3", "conv4"):
            x = trunk.relu(getattr(trunk, name)(x))
            out[name] = x.reshape(x.shape[0], -1).numpy().astype(np.float64)
        value, advantage = q_network.fc_value(x.flatten(1)), q_network.fc_advantage(x.flatten(1))
        out["head"] = torch.cat([value, advantage], dim=1).numpy().astype(np.float64)
        out["q"] = (value + advantage - advantage.mean(dim=1, keepdim=True)).numpy()
    return out


def network_grams(q_network: Any, frames: np.ndarray,
                  masks: dict[str, np.ndarray] | None = None
                  ) -> tuple[dict[str, np.ndarray], list[int], dict[str, dict[str, np.ndarray]]]:
    """Centred Gram matrices per measured layer (``cka.centered_gram``) on ``frames``,
    the greedy actions of ``q_network`` on them, and the Gram matrices on each subset of
    ``masks`` (name -> boolean ``(n_frames,)``; centred on the subset)."""
    from shipcolav.analysis import cka, similarity_measures

    acts = activations(q_network, frames)
    layers = similarity_measures.MEASURE_LAYERS
    grams = {layer: cka.centered_gram(acts[layer]) for layer in layers}
    subsets = {name: {layer: cka.centered_gram(acts[layer][mask]) for layer in layers}
               for name, mask in (masks or {}).items()}
    return grams, [int(a) for a in acts["q"].argmax(axis=1)], subsets


def case_networks(case: str, root: Path = SIMILARITY) -> tuple[dict[str, Any], list[int]]:
    """Network id -> (model path or None, init seed or None) of every network measured in
    ``case``, and the baseline seeds missing (no verified regenerated network)."""
    from shipcolav.analysis import similarity_measures

    nets: dict[str, Any] = {similarity_measures.BASE_ID: (paths.BASE_CHECKPOINT, None)}
    ceiling = verified_model(BASE_CASE, CEILING_SEED, root)
    if ceiling is None:
        raise RuntimeError(f"base seed {CEILING_SEED} has no verified network under {root}: "
                           "run `python -m shipcolav.study.probing regenerate` first")
    nets[similarity_measures.CEILING_ID] = (ceiling, None)
    missing = []
    for seed in BASELINE_SEEDS:
        model = verified_model(case, seed, root)
        if model is None:
            missing.append(seed)
        else:
            nets[similarity_measures.baseline_id(case, seed)] = (model, None)
    for seed in BASELINE_SEEDS:
        nets[similarity_measures.init_id(seed)] = (None, seed)
    return nets, missing


def measure_case(case: str, data: Path = paths.PAPER_DATA,
                 root: Path = SIMILARITY) -> tuple[dict[str, Any], list[int]]:
    """Everything ``measures.json`` holds for one case, and its missing baseline seeds."""
    from shipcolav.agent.evaluate import evaluate
    from shipcolav.analysis import similarity_measures
    from shipcolav.analysis.cka import cka_from_grams
    from shipcolav.sim import scripted

    frames, sources = probe_frames(case, data)
    masks = {subset: np.array([s.split(" ")[0] == prefix for s in sources])
             for subset, prefix in PROBE_SUBSETS.items()}
    nets, missing = case_networks(case, root)
    grams: dict[str, Any] = {}
    actions: dict[str, Any] = {}
    subset_grams: dict[str, Any] = {}
    for name, (path, seed) in nets.items():
        grams[name], actions[name], subset_grams[name] = network_grams(
            load_network(path, seed), frames, masks)
    ids = list(nets)

    def matrices(g: dict[str, dict[str, np.ndarray]]) -> dict[str, list[list[float]]]:
        return {layer: [[round(cka_from_grams(g[a][layer], g[b][layer]), 10)
                         for b in ids] for a in ids]
                for layer in similarity_measures.MEASURE_LAYERS}

    cka = matrices(grams)
    cka_subsets = {subset: matrices({n: subset_grams[n][subset] for n in ids})
                   for subset in masks}
    zero = evaluate(paths.BASE_CHECKPOINT, case, episodes=1)["rollouts"][0]
    randoms = scripted.random_policy_returns(case, RANDOM_EPISODES, seed=0)
    policies = {}
    for name, first in SCRIPTED.items():
        r = scripted.rollout(case, scripted.FirstTurnThenLookahead(first))
        policies[name] = {"first_action": first, "outcome": r["outcome"], "return": r["return"],
                          "decisions": r["decisions"]}
    best = max(policies, key=lambda k: policies[k]["return"])
    return {
        "n_frames": len(sources), "sources": sources, "frames_sha256": _frames_sha256(frames),
        "networks": ids, "actions": actions, "cka": cka, "cka_subsets": cka_subsets,
        "zero_shot": {k: zero[k] for k in ("outcome", "return", "decisions")},
        "random": {"mean": float(np.mean(randoms)), "std": float(np.std(randoms)),
                   "episodes": RANDOM_EPISODES, "seed": 0},
        "scripted": policies, "scripted_best": best,
    }, missing


def measure(data: Path = paths.PAPER_DATA, root: Path = SIMILARITY) -> Path:
    """Write ``measures.json`` (module docstring) from the verified networks under ``root``."""
    import torch

    torch.set_num_threads(1)
    record = read_regenerated(root)
    cases, seeds, missing = {}, {}, {}
    for case in TARGET_CASES:
        cases[case], missing[case] = measure_case(case, data, root)
        seeds[case] = [s for s in BASELINE_SEEDS if s not in missing[case]]
        print(f"{case}: {cases[case]['n_frames']} probe frames, baseline seeds {seeds[case]}"
              + (f", missing {missing[case]}" if missing[case] else ""), flush=True)
    used = [run_name(BASE_CASE, CEILING_SEED)] + [run_name(c, s) for c in TARGET_CASES
                                               for s in seeds[c]]
    out = Path(root) / MEASURES_FILE
    atomic.write_json(out, {
        "what": "shipcolav.study.probing measure: the case-pair similarity measures "
                "(shipcolav.analysis.similarity)",
        "probe": {"size": PROBE_SIZE, "seed": PROBE_SEED,
                  "greedy": "every stored greedy episode of the case, baselines first",
                  "frames_sha256": {c: cases[c]["frames_sha256"] for c in cases}},
        "expected_seeds": list(BASELINE_SEEDS), "ceiling_seed": CEILING_SEED,
        "floor_pairs": [list(p) for p in FLOOR_PAIRS],
        "seeds": seeds, "missing": missing,
        "regenerated": {k: record[k] for k in used},
        "cases": cases,
    })
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m shipcolav.study.probing",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("step", choices=("regenerate", "measure"))
    args = parser.parse_args(argv)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    if args.step == "regenerate":
        record = regenerate()
        bad = [k for k, v in record.items() if not v["verified"]]
        print(f"{len(record) - len(bad)} verified, {len(bad)} differ: {bad}")
        return 1 if bad else 0
    print(f"wrote {measure()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
