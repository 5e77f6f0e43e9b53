"""What the similarity measures (``shipcolav.similarity_measures``, issue 15) read, made from
the runs.

Only the base network (``data/base/model.pt``, base seed 0) is committed; the target cases'
from-scratch baselines and base seed 1 (the ceiling of the representational measure) are not.
They are regenerated here, deterministically, from each stored run's config.json, and each is
checked against what the grid stored: curve.csv byte for byte, and model.pt's sha256 equal to the
``model_sha256`` in the stored result.json (the golden replay, ``paper_tests/test_golden.py``,
proves the same for base seed 0). A network that does not match is recorded as not verified and
is never used.

Two steps, both resumable, both writing under ``data/similarity/``:

* ``regenerate`` (expensive: ~41 runs of 1-4 min on one core): trains each missing network into
  ``data/similarity/runs/{case}/baseline/layers=0/seed={s}/model.pt`` (git-ignored, like every
  run's model.pt), appends its check to ``regenerated.json`` (committed), and removes the
  regenerated run's other files (they equal the stored ones, or the check says where not).
* ``measure`` (a minute or two): builds the probe set of every target case, runs every network
  on it, and writes ``measures.json`` (committed, small): the base network's zero-shot episode,
  the scripted and random reference returns, the greedy actions of every network on every probe
  frame, and the linear CKA per layer (``cka.linear_cka``) of every pair the measures use.

The probe set of a case (``probe_frames``): the frames the network sees at every decision of the
stored greedy episodes of that case's ten baseline runs (replayed, ``rollout.recover_actions``),
of the base network's own zero-shot episode in it, and of ``PROBE_RANDOM_EPISODES`` uniform random
episodes (numpy ``default_rng(PROBE_SEED)``), duplicates removed, in that order.

Run: ``python -m shipcolav.probing regenerate`` then ``python -m shipcolav.probing measure``
(``nice -n 19``: it is meant to run beside other work). This module trains (it imports
``shipcolav.dqn``), so it sits with the grid; ``replication/`` reads only its files.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths, results
from shipcolav.architecture import BASELINE_LEVEL, CONFIGURATIONS
from shipcolav.cases import BASE_CASE, TARGET_CASES

SIMILARITY = paths.PAPER_DATA / "similarity"
"""data/similarity/: the regenerated networks (ignored), regenerated.json and measures.json."""

REGENERATED_FILE = "regenerated.json"
MEASURES_FILE = "measures.json"

BASELINE_SEEDS: tuple[int, ...] = tuple(range(10))
CEILING_SEED = 1
"""The second base-case seed: CKA(base seed 0, base seed 1) is the representational ceiling."""

REGENERATION_ORDER: tuple[tuple[str, int], ...] = ((BASE_CASE, CEILING_SEED),) + tuple(
    (case, seed) for seed in BASELINE_SEEDS for case in TARGET_CASES
)
"""Seed-major, so an interrupted regeneration leaves every case with about as many seeds."""


def run_name(case: str, seed: int) -> str:
    """The key of ``regenerated.json``: the baseline run's ``results.run_label``."""
    return results.run_label(case, "baseline", BASELINE_LEVEL, seed)


def read_regenerated(root: Path = SIMILARITY) -> dict[str, dict[str, Any]]:
    """``regenerated.json``: run name -> its check (empty when none has been regenerated)."""
    path = Path(root) / REGENERATED_FILE
    if not path.is_file():
        return {}
    return json.loads(path.read_text(encoding="utf-8"))


def regenerated_model(case: str, seed: int, root: Path = SIMILARITY) -> Path:
    """Where the regenerated network of a baseline run lies (git-ignored)."""
    return results.run_dir(root, case, "baseline", "0", seed) / results.MODEL_FILE


def verified_model(case: str, seed: int, root: Path = SIMILARITY) -> Path | None:
    """The regenerated model.pt of (case, seed) if its check passed and the file on disk still
    has the checked sha256, else None."""
    entry = read_regenerated(root).get(run_name(case, seed))
    path = regenerated_model(case, seed, root)
    if not entry or not entry.get("verified") or not path.is_file():
        return None
    return path if results.file_sha256(path) == entry["model_sha256"] else None


def regenerate_one(case: str, seed: int, data: Path = paths.PAPER_DATA,
                   root: Path = SIMILARITY) -> dict[str, Any]:
    """Retrain one stored baseline run from its config.json and check it (module docstring).

    A regenerated run already complete under ``root`` (result.json of the same configuration
    hash: a check interrupted after training) is checked without training it again.

    Returns:
        Its entry of ``regenerated.json``: verified, curve_identical, model_sha256,
        stored_model_sha256 (None where the stored result.json predates that field: the base
        runs), greedy_identical, config_hash, seconds.
    """
    from shipcolav import dqn
    from shipcolav.run_config import DQNConfig, config_hash

    stored = results.run_dir(data, case, "baseline", "0", seed)
    config = json.loads((stored / results.CONFIG_FILE).read_text(encoding="utf-8"))
    stored_result = json.loads((stored / results.RESULT_FILE).read_text(encoding="utf-8"))
    cfg = DQNConfig.from_dict(config["config"])
    if config_hash(cfg) != config["config_hash"]:
        raise RuntimeError(f"{stored}: the code's configuration hash {config_hash(cfg)} is "
                           f"not the stored {config['config_hash']}: it cannot be regenerated")
    run = results.run_dir(root, case, "baseline", "0", seed)
    if not results.is_complete(run, config["config_hash"]):
        run = dqn.train(cfg, root, progress=False)
    seconds = json.loads((run / results.RESULT_FILE).read_text(encoding="utf-8"))["wall_time_s"]
    curve_identical = ((run / results.CURVE_FILE).read_bytes()
                       == (stored / results.CURVE_FILE).read_bytes())
    sha = results.file_sha256(run / results.MODEL_FILE)
    stored_sha = stored_result.get("model_sha256")
    greedy_identical = _greedy_identical(run / results.MODEL_FILE, case,
                                         stored / results.GREEDY_FILE)
    entry = {"curve_identical": curve_identical, "greedy_identical": greedy_identical,
             "model_sha256": sha, "stored_model_sha256": stored_sha,
             "config_hash": config["config_hash"],
             "config_hash_v1": config.get("config_hash_v1"), "seconds": round(float(seconds), 1)}
    entry.update(_model_check(run / results.MODEL_FILE, entry))
    for name in (results.CONFIG_FILE, results.CURVE_FILE, results.RESULT_FILE):
        (run / name).unlink(missing_ok=True)  # equal to the stored files, or the entry says not
    return entry


def _model_check(model: Path, entry: dict[str, Any]) -> dict[str, Any]:
    """Whether the regenerated network is the stored run's, bit for bit: ``verified`` and the
    sha256 it was checked by.

    The stored result.json's ``model_sha256`` is the hash of model.pt as the grid wrote it, and a
    checkpoint carries the run's configuration hash. The runs were re-keyed from hash version 1
    to 2 after training (``rekey.rekey``, FREEZE.json), which rewrote config.json and
    result.json but not the uncommitted model.pt files: so the regenerated checkpoint is written
    once more, same tensors and configuration, with the run's version-1 hash
    (``config_hash_v1``), as it was written at training time, and that file's sha256 must equal
    the stored one. The base runs' result.json predates ``model_sha256``: for them the curve
    and the greedy episode are the check.
    """
    import tempfile

    import torch

    from shipcolav.checkpoint import write_checkpoint

    if entry["stored_model_sha256"] is None:
        return {"verified": bool(entry["curve_identical"] and entry["greedy_identical"]),
                "model_sha256_as_trained": None}
    checkpoint = torch.load(model, map_location="cpu", weights_only=True)
    with tempfile.TemporaryDirectory() as tmp:
        as_trained = Path(tmp) / results.MODEL_FILE
        write_checkpoint(as_trained, checkpoint["state_dict"], checkpoint["config"],
                         entry["config_hash_v1"] or checkpoint["config_hash"])
        sha = results.file_sha256(as_trained)
    return {"verified": bool(entry["curve_identical"] and entry["greedy_identical"]
                             and sha == entry["stored_model_sha256"]),
            "model_sha256_as_trained": sha}


def _greedy_identical(model: Path, case: str, stored: Path) -> bool:
    """Whether the network's greedy episode is the stored one: outcome, return and the own
    ship's path, exactly."""
    from shipcolav.evaluate import greedy_episode

    ours, kept = greedy_episode(model, case), results.read_greedy(stored)
    return bool(ours.outcome == kept.outcome and ours.episode_return == kept.episode_return
                and np.array_equal(ours.own_path, kept.own_path))


def regenerate(order: Sequence[tuple[str, int]] = REGENERATION_ORDER,
               data: Path = paths.PAPER_DATA, root: Path = SIMILARITY) -> dict[str, Any]:
    """Regenerate every run of ``order`` that has no verified network yet; each entry is written
    to ``regenerated.json`` as soon as its run ends, so an interruption loses one run."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    for case, seed in order:
        record = read_regenerated(root)
        entry = record.get(run_name(case, seed))
        model = regenerated_model(case, seed, root)
        if entry and model.is_file() and results.file_sha256(model) == entry["model_sha256"]:
            if "model_sha256_as_trained" in entry:
                continue  # checked already (verified or not: a second try would train the same)
            # An entry of an older check: redo the model check.
            stored = json.loads((results.run_dir(data, case, "baseline", "0", seed)
                                 / results.CONFIG_FILE).read_text(encoding="utf-8"))
            entry["config_hash_v1"] = stored.get("config_hash_v1")
            entry.update(_model_check(model, entry))
        else:
            entry = regenerate_one(case, seed, data, root)
        record = read_regenerated(root)
        record[run_name(case, seed)] = entry
        results.write_json(root / REGENERATED_FILE, dict(sorted(record.items())))
        print(f"{run_name(case, seed)}: {'verified' if entry['verified'] else 'DIFFERS'} "
              f"({entry['seconds']:.0f} s)", flush=True)
    return read_regenerated(root)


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
    from shipcolav.rollout import Episode

    return [step.obs for step in Episode(env, policy, seed=0)]


def load_network(path: str | os.PathLike | None, seed: int | None = None) -> Any:
    """A ``QNetwork`` from a model.pt, or (``path`` None) the untrained initialisation of
    ``seed``, as ``transfer.build_network`` makes it for a baseline run of that seed."""
    from shipcolav import transfer
    from shipcolav.evaluate import load_q_network

    if path is None:
        return transfer.build_network("baseline", BASELINE_LEVEL, None, None, int(seed)).eval()
    return load_q_network(path)[0]


def probe_frames(case: str, data: Path = paths.PAPER_DATA, base_model: Path | None = None,
                 size: int = PROBE_SIZE) -> tuple[np.ndarray, list[str]]:
    """The probe set of ``case``: ``size`` distinct frames ``(size, 84, 84, 3)`` uint8 and, per
    frame, where it first came from, in this order:

    * "greedy {method}/layers={level}/seed={s}": the decisions of every stored greedy episode of
      the case (``greedy.json`` of each run of the grid, baselines first; replayed,
      ``rollout.recover_actions``): the states the case's trained policies visit;
    * "zero-shot": the base network's own greedy episode in the case;
    * "random {e}": uniform random episodes, until ``size`` frames are found.

    Raises:
        RuntimeError: fewer than ``size`` distinct frames after ``MAX_PROBE_EPISODES`` random
            episodes.
    """
    from shipcolav import rollout
    from shipcolav.env import ACTIONS, ShipEnv
    from shipcolav.evaluate import greedy_policy

    env = ShipEnv(case)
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

    for method, level in CONFIGURATIONS:
        for seed in BASELINE_SEEDS:
            directory = results.run_dir(data, case, method, level, seed)
            stored = rollout.read_rollout(directory / results.GREEDY_FILE)
            actions = rollout.recover_actions(stored, env)
            add(_episode_frames(env, rollout.replay_policy(actions)),
                f"greedy {method}/layers={level}/seed={seed}")
    base = load_network(base_model or paths.BASE_CHECKPOINT)
    add(_episode_frames(env, greedy_policy(base)), "zero-shot")
    rng = np.random.default_rng(PROBE_SEED)
    for episode in range(MAX_PROBE_EPISODES):
        if len(frames) == size:
            break
        add(_episode_frames(env, lambda obs: int(rng.integers(len(ACTIONS)))), f"random {episode}")
    env.close()
    if len(frames) < size:
        raise RuntimeError(f"{case}: only {len(frames)} distinct frames after "
                           f"{MAX_PROBE_EPISODES} random episodes")
    return np.stack(frames), sources


def activations(q_network: Any, frames: np.ndarray) -> dict[str, np.ndarray]:
    """Per layer of ``similarity_measures.MEASURE_LAYERS``, the network's activations on ``frames``
    ``(n, 84, 84, 3)``: each conv layer's output after its ReLU, flattened ``(n, C * H * W)``, and
    the head's value and advantage outputs ``(n, 8)``; plus ``"q"``, the Q-values ``(n, 7)``."""
    import torch

    from shipcolav.network import to_network_input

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
    from shipcolav import cka, similarity_measures

    acts = activations(q_network, frames)
    layers = similarity_measures.MEASURE_LAYERS
    grams = {layer: cka.centered_gram(acts[layer]) for layer in layers}
    subsets = {name: {layer: cka.centered_gram(acts[layer][mask]) for layer in layers}
               for name, mask in (masks or {}).items()}
    return grams, [int(a) for a in acts["q"].argmax(axis=1)], subsets


def case_networks(case: str, root: Path = SIMILARITY) -> tuple[dict[str, Any], list[int]]:
    """Network id -> (model path or None, init seed or None) of every network measured in
    ``case``, and the baseline seeds missing (no verified regenerated network)."""
    from shipcolav import similarity_measures

    nets: dict[str, Any] = {similarity_measures.BASE_ID: (paths.BASE_CHECKPOINT, None)}
    ceiling = verified_model(BASE_CASE, CEILING_SEED, root)
    if ceiling is None:
        raise RuntimeError(f"base seed {CEILING_SEED} has no verified network under {root}: "
                           "run `python -m shipcolav.probing regenerate` first")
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
    from shipcolav import scripted, similarity_measures
    from shipcolav.cka import cka_from_grams
    from shipcolav.evaluate import evaluate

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
    results.write_json(out, {
        "what": "shipcolav.probing measure: issue 15's similarity measures (shipcolav.similarity)",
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
    parser = argparse.ArgumentParser(prog="python -m shipcolav.probing",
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
