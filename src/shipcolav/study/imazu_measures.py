"""The Imazu study's similarity measures, made from its networks: ``data/imazu/similarity.json``.

Per situation (docs/imazu_study.md, "Measures"), as ``shipcolav.study.probing`` measures the
paper's cases but with the study's base network (``imazu_study.BASE``, the ``bf16`` reading's) and
the situation's own baselines (seeds 1-5 under ``data/imazu/runs``):

* the probe set (``probing.probe_frames``: 400 distinct frames, from the stored greedy episodes of
  the situation's runs, baselines first, the base network's zero-shot episode, then random ones;
  a finished run without its greedy.json gets it first, as the grid writes it; where the
  situation has fewer distinct frames within ``probing.MAX_PROBE_EPISODES`` random episodes,
  every one found, and ``n_frames`` says how many);
* the base network's zero-shot greedy episode, in bf16 (``bf16_weights``: the arithmetic
  it was trained and acts in);
* the mean return of 200 uniform random episodes (``scripted.random_policy_returns``, seed 0) and
  the best return of the scripted policies (``scripted.FirstTurnThenLookahead`` after a full turn
  either way, and every manoeuvre of ``case_checks.ESCAPES``);
* per baseline seed: the action agreement (greedy actions in bf16) and the linear CKA per layer
  (``probing.network_grams``, activations in fp32, as the four-case study's) with the base
  network; each baseline's model.pt checked against its result.json's ``model_sha256``;
* the task descriptors (``imazu_similarity.Descriptors``, from data/imazu.json).

A situation is measured once all 30 of its runs are complete, so that its probe set is the
registered one (every run's greedy episode); before, it is listed as waiting (``partial``, for the
tests' smaller studies, measures what is there). Resumable: a situation whose stored entry covers
the same baseline runs (configuration hash and model sha256) is kept; ``SITUATION ...`` measures
only those. A baseline without a finished run or
its model.pt is listed under ``missing`` and measured when it is there.

    python -m shipcolav.study.imazu_measures [--out data/imazu] [SITUATION ...]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.analysis import imazu_similarity as imazu
from shipcolav.runs import atomic, results, stored_paths
from shipcolav.study import probing
from shipcolav.study.imazu_study import BASE, LINES, OUT


def _baselines(case: str, out: Path) -> dict[int, dict[str, Any]]:
    """Seed -> its finished baseline run's identity and model path (those with a model.pt)."""
    found = {}
    for seed in imazu.SEEDS:
        directory = results.run_dir(out, case, *imazu.BASELINE, seed)
        model = directory / results.MODEL_FILE
        if not results.is_complete(directory) or not model.exists():
            continue
        result = json.loads((directory / results.RESULT_FILE).read_text(encoding="utf-8"))
        sha = results.file_sha256(model)
        if result.get("model_sha256") not in (None, sha):
            raise ValueError(f"{model}: sha256 {sha[:12]} is not the run's model_sha256 "
                             f"{result['model_sha256'][:12]}")
        found[seed] = {"run": results.run_label(case, *imazu.BASELINE, seed),
                       "config_hash": result["config_hash"], "model_sha256": sha,
                       "model": model}
    return found


def _greedy(case: str, method: str, level: str, seed: int, out: Path) -> bool:
    """Whether the run has a greedy.json, written here (as the grid writes one,
    ``grid.write_greedy``: derived from model.pt) for a finished run that lacks it."""
    from shipcolav.study import grid

    directory = results.run_dir(out, case, method, level, seed)
    if (directory / results.GREEDY_FILE).is_file():
        return True
    if not results.is_complete(directory) or not (directory / results.MODEL_FILE).exists():
        return False
    grid.write_greedy(directory, case)
    return True


def bf16_actions(q_network: Any, frames: np.ndarray) -> list[int]:
    """The greedy action of ``q_network`` in bf16 on each of ``frames`` ``(n, 84, 84, 3)``."""
    import torch

    from shipcolav.agent.bf16 import bf16_weights

    with torch.inference_mode():
        q = bf16_weights(q_network).forward(torch.from_numpy(np.ascontiguousarray(frames)))
    return [int(a) for a in q.argmax(dim=1)]


def zero_shot(q_network: Any, case: str) -> dict[str, Any]:
    """The base network's greedy episode in ``case`` (seed 0), in bf16."""
    from shipcolav.sim.env import ShipEnv
    from shipcolav.sim.rollout import Episode

    env = ShipEnv(case)
    episode = Episode(env, lambda obs: bf16_actions(q_network, obs[None])[0], seed=0).run()
    env.close()
    return {"outcome": episode.outcome, "return": episode.episode_return,
            "decisions": episode.decisions}


def references(case: str) -> dict[str, Any]:
    """The random policy's mean return and every scripted policy's return in ``case``."""
    from shipcolav.sim import case_checks, scripted

    randoms = scripted.random_policy_returns(case, probing.RANDOM_EPISODES, seed=0)
    policies: dict[str, Any] = {}
    made = [(name, lambda f=first: scripted.FirstTurnThenLookahead(f))
            for name, first in probing.SCRIPTED.items()] + list(case_checks.ESCAPES)
    for name, make in made:
        r = scripted.rollout(case, make())
        policies[name] = {"outcome": r["outcome"], "return": r["return"],
                          "decisions": r["decisions"]}
    return {"random": {"mean": float(np.mean(randoms)), "std": float(np.std(randoms)),
                       "episodes": probing.RANDOM_EPISODES, "seed": 0},
            "scripted": policies,
            "scripted_best": max(policies, key=lambda k: policies[k]["return"])}


def measure_situation(case: str, out: Path, base: Path, row: dict[str, Any]) -> dict[str, Any]:
    """Everything similarity.json holds for one situation (module docstring)."""
    from shipcolav.analysis.cka import cka_from_grams
    from shipcolav.analysis.similarity_measures import MEASURE_LAYERS

    found = _baselines(case, out)
    runs = [(m, lv, s) for m, lv in LINES for s in imazu.SEEDS if _greedy(case, m, lv, s, out)]
    frames, sources = probing.probe_frames(case, out, base_model=base, runs=runs, short_ok=True)
    base_net = probing.load_network(base)
    base_grams, _, _ = probing.network_grams(base_net, frames)
    base_actions = np.array(bf16_actions(base_net, frames))
    baselines = {}
    for seed, b in found.items():
        net = probing.load_network(b["model"])
        grams, _, _ = probing.network_grams(net, frames)
        baselines[str(seed)] = {
            **{k: v for k, v in b.items() if k != "model"},
            "agreement": float(np.mean(base_actions == np.array(bf16_actions(net, frames)))),
            "cka": {layer: round(cka_from_grams(base_grams[layer], grams[layer]), 10)
                    for layer in MEASURE_LAYERS}}
    counts: dict[str, int] = {}
    for s in sources:
        counts[s.split(" ")[0]] = counts.get(s.split(" ")[0], 0) + 1
    return {"probe": {"n_frames": len(sources), "sources": counts,
                      "frames_sha256": probing._frames_sha256(frames)},
            "zero_shot": zero_shot(base_net, case), **references(case),
            "baselines": baselines,
            "missing": [s for s in imazu.SEEDS if s not in found],
            "descriptors": imazu.Descriptors.of_row(row).__dict__}


def _current(entry: dict[str, Any] | None, case: str, out: Path) -> bool:
    if entry is None:
        return False
    have = {int(s): (b["config_hash"], b["model_sha256"]) for s, b in entry["baselines"].items()}
    found = {s: (b["config_hash"], b["model_sha256"]) for s, b in _baselines(case, out).items()}
    return all(have.get(s) == v for s, v in found.items()) and set(have) >= set(found)


def complete_runs(case: str, out: Path) -> int:
    """How many of the situation's registered runs (``LINES`` x seeds) are complete."""
    return sum(results.is_complete(results.run_dir(out, case, m, lv, s))
               for m, lv in LINES for s in imazu.SEEDS)


def measure(out: Path = OUT, base: Path = BASE, cases: list[str] | None = None,
            partial: bool = False) -> Path:
    """Bring ``out/similarity.json`` up to date (module docstring); returns its path."""
    import torch

    torch.set_num_threads(1)
    path = out / imazu.MEASURES_FILE
    stored = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    situations = dict(stored.get("situations", {}))
    rows = {r["case"]: r for r in json.loads((paths.PAPER_DATA / "imazu.json").read_text(
        encoding="utf-8"))}
    for case in cases or imazu.SITUATIONS:
        if _current(situations.get(case), case, out):
            continue
        done, planned = complete_runs(case, out), len(LINES) * len(imazu.SEEDS)
        if done < planned and not partial:
            print(f"{case}: waiting, {done} of {planned} runs complete", flush=True)
            continue
        situations[case] = measure_situation(case, out, base, rows[case])
        print(f"{case}: baseline seeds {sorted(int(s) for s in situations[case]['baselines'])}"
              + (f", missing {situations[case]['missing']}" if situations[case]["missing"]
                 else ""), flush=True)
        atomic.write_json(path, {  # after every situation: an interruption loses one
            "what": "shipcolav.study.imazu_measures: the Imazu study's similarity measures "
                    "(docs/imazu_study.md; read by shipcolav.analysis.imazu_similarity)",
            "base": {"model": stored_paths.relative_path(base, paths.PAPER_DATA),
                     "model_sha256": results.file_sha256(base)},
            "expected_seeds": list(imazu.SEEDS), "probe_size": probing.PROBE_SIZE,
            "situations": {c: situations[c] for c in imazu.SITUATIONS if c in situations}})
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m shipcolav.study.imazu_measures",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"the study's root (default {OUT})")
    parser.add_argument("situations", nargs="*", choices=[[], *imazu.SITUATIONS], default=[],
                        metavar="SITUATION", help="only these (default: every situation)")
    args = parser.parse_args(argv)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    try:
        print(f"up to date: {measure(args.out, BASE, list(args.situations) or None)}")
    except (ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
