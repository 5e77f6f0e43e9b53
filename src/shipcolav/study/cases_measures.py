"""A similarity study's measures, made from its networks: ``ROOT/similarity.json``.

Per situation (docs/record/imazu_study.md, "Measures"), as ``shipcolav.study.probing`` measures the
paper's cases but with the study's base network (``Spec.base``) and the situation's own baselines
(the study's seeds under ``ROOT/runs``):

* the probe set (``probing.probe_frames``: 400 distinct frames, from the stored greedy episodes of
  the situation's runs, baselines first, the base network's zero-shot episode, then random ones;
  a finished run without its greedy.json gets it first, as the grid writes it; where the
  situation has fewer distinct frames within ``probing.MAX_PROBE_EPISODES`` random episodes,
  every one found, and ``n_frames`` says how many);
* the base network's zero-shot greedy episode, in the study's precision (``bf16_weights`` for
  bf16: the arithmetic it was trained and acts in);
* the mean return of 200 uniform random episodes (``scripted.random_policy_returns``, seed 0) and
  the best return of the scripted policies (``scripted.FirstTurnThenLookahead`` after a full turn
  either way, and every manoeuvre of ``case_checks.ESCAPES``);
* per baseline seed: the action agreement (greedy actions in the study's precision) and the
  linear CKA per layer (``probing.network_grams``, activations in fp32, as the four-case
  study's) with the base network; each baseline's model.pt checked against its result.json's
  ``model_sha256``;
* the task descriptors (``cases_similarity.Descriptors``): an Imazu situation's from
  data/imazu.json, a generated file's from its ``[generator.checks]``, any other case's from
  ``case_checks.case_row`` run here.

A situation is measured once all of its runs are complete, so that its probe set is the
registered one (every run's greedy episode); before, it is listed as waiting (``partial``, for the
tests' smaller studies, measures what is there). Resumable: a situation whose stored entry covers
the same baseline runs (configuration hash and model sha256) is kept. A baseline without a
finished run or its model.pt is listed under ``missing`` and measured when it is there.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.analysis.cases_bootstrap import BASELINE
from shipcolav.analysis.cases_similarity import MEASURES_FILE, Descriptors
from shipcolav.runs import atomic, results, stored_paths
from shipcolav.study import probing
from shipcolav.study.cases_study import Spec


def _baselines(spec: Spec, case: str, out: Path) -> dict[int, dict[str, Any]]:
    """Seed -> its finished baseline run's identity and model path (those with a model.pt)."""
    found = {}
    for seed in spec.seeds:
        directory = results.run_dir(out, case, *BASELINE, seed)
        model = directory / results.MODEL_FILE
        if not results.is_complete(directory) or not model.exists():
            continue
        result = json.loads((directory / results.RESULT_FILE).read_text(encoding="utf-8"))
        sha = results.file_sha256(model)
        if result.get("model_sha256") not in (None, sha):
            raise ValueError(f"{model}: sha256 {sha[:12]} is not the run's model_sha256 "
                             f"{result['model_sha256'][:12]}")
        found[seed] = {"run": results.run_label(case, *BASELINE, seed),
                       "config_hash": result["config_hash"], "model_sha256": sha,
                       "model": model}
    return found


def _greedy(case: str, scenario: Any, method: str, level: str, seed: int, out: Path) -> bool:
    """Whether the run has a greedy.json, written here (as the grid writes one,
    ``grid.write_greedy``: derived from model.pt) for a finished run that lacks it."""
    from shipcolav.study import grid

    directory = results.run_dir(out, case, method, level, seed)
    if (directory / results.GREEDY_FILE).is_file():
        return True
    if not results.is_complete(directory) or not (directory / results.MODEL_FILE).exists():
        return False
    grid.write_greedy(directory, scenario)
    return True


def bf16_actions(q_network: Any, frames: np.ndarray) -> list[int]:
    """The greedy action of ``q_network`` in bf16 on each of ``frames`` ``(n, 84, 84, 3)``."""
    import torch

    from shipcolav.agent.bf16 import bf16_weights

    with torch.inference_mode():
        q = bf16_weights(q_network).forward(torch.from_numpy(np.ascontiguousarray(frames)))
    return [int(a) for a in q.argmax(dim=1)]


def zero_shot(q_network: Any, case: Any, precision: str = "bf16") -> dict[str, Any]:
    """The base network's greedy episode in ``case`` (seed 0), in ``precision``."""
    from shipcolav.agent.evaluate import greedy_policy
    from shipcolav.sim.env import ShipEnv
    from shipcolav.sim.rollout import Episode

    env = ShipEnv(case)
    policy = ((lambda obs: bf16_actions(q_network, obs[None])[0]) if precision == "bf16"
              else greedy_policy(q_network))
    episode = Episode(env, policy, seed=0).run()
    env.close()
    return {"outcome": episode.outcome, "return": episode.episode_return,
            "decisions": episode.decisions}


def references(case: Any) -> dict[str, Any]:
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


def descriptors(spec: Spec, case: str) -> Descriptors:
    """The situation's task descriptors: Imazu's from data/imazu.json (as registered), a
    generated file's from its recorded checks, any other case's from ``case_checks.case_row``."""
    from shipcolav.analysis import imazu_similarity
    from shipcolav.sim import case_checks, encounters

    scenario = encounters.resolve(spec.scenario(case))
    if isinstance(spec.scenario(case), str) and case in imazu_similarity.SITUATIONS:
        return imazu_similarity.read_descriptors()[case]
    checks = spec.checks.get(case) or case_checks.case_row(scenario)[0]
    row = {"escape": None, "escape_follows_rules": None, "every_sequence_fails": None, **checks}
    return Descriptors.of_row(row, ships=len(scenario.target_ships))


def measure_situation(spec: Spec, case: str, out: Path) -> dict[str, Any]:
    """Everything similarity.json holds for one situation (module docstring)."""
    from shipcolav.analysis.cka import cka_from_grams
    from shipcolav.analysis.similarity_measures import MEASURE_LAYERS

    scenario, precision = spec.scenario(case), spec.precision
    found = _baselines(spec, case, out)
    runs = [(m, lv, s) for m, lv in spec.lines for s in spec.seeds
            if _greedy(case, scenario, m, lv, s, out)]
    frames, sources = probing.probe_frames(scenario, out, base_model=spec.base, runs=runs,
                                           short_ok=True)
    base_net = probing.load_network(spec.base)
    base_grams, base_fp32, _ = probing.network_grams(base_net, frames)
    base_actions = np.array(bf16_actions(base_net, frames) if precision == "bf16" else base_fp32)
    baselines = {}
    for seed, b in found.items():
        net = probing.load_network(b["model"])
        grams, fp32, _ = probing.network_grams(net, frames)  # fp32: greedy actions on frames
        agree = base_actions == np.array(bf16_actions(net, frames) if precision == "bf16"
                                         else fp32)
        baselines[str(seed)] = {
            **{k: v for k, v in b.items() if k != "model"},
            "agreement": float(np.mean(agree)),
            "cka": {layer: round(cka_from_grams(base_grams[layer], grams[layer]), 10)
                    for layer in MEASURE_LAYERS}}
    counts: dict[str, int] = {}
    for s in sources:
        counts[s.split(" ")[0]] = counts.get(s.split(" ")[0], 0) + 1
    return {"probe": {"n_frames": len(sources), "sources": counts,
                      "frames_sha256": probing._frames_sha256(frames)},
            "zero_shot": zero_shot(base_net, scenario, precision), **references(scenario),
            "baselines": baselines,
            "missing": [s for s in spec.seeds if s not in found],
            "descriptors": descriptors(spec, case).__dict__}


def current(spec: Spec, entry: dict[str, Any] | None, case: str, out: Path) -> bool:
    """Whether the stored ``entry`` of ``case`` covers its finished baselines' networks."""
    if entry is None:
        return False
    have = {int(s): (b["config_hash"], b["model_sha256"]) for s, b in entry["baselines"].items()}
    found = {s: (b["config_hash"], b["model_sha256"])
             for s, b in _baselines(spec, case, out).items()}
    return all(have.get(s) == v for s, v in found.items()) and set(have) >= set(found)


def complete_runs(spec: Spec, case: str, out: Path) -> int:
    """How many of the situation's registered runs (lines x seeds) are complete."""
    return sum(results.is_complete(results.run_dir(out, case, m, lv, s))
               for m, lv in spec.lines for s in spec.seeds)


def measure(spec: Spec, out: Path, cases: list[str] | None = None, partial: bool = False
            ) -> Path:
    """Bring ``out/similarity.json`` up to date (module docstring); returns its path."""
    import torch

    torch.set_num_threads(1)
    path = out / MEASURES_FILE
    stored = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    situations = dict(stored.get("situations", {}))
    for case in cases or spec.names:
        if current(spec, situations.get(case), case, out):
            continue
        done, planned = complete_runs(spec, case, out), len(spec.lines) * len(spec.seeds)
        if done < planned and not partial:
            print(f"{case}: waiting, {done} of {planned} runs complete", flush=True)
            continue
        situations[case] = measure_situation(spec, case, out)
        print(f"{case}: baseline seeds {sorted(int(s) for s in situations[case]['baselines'])}"
              + (f", missing {situations[case]['missing']}" if situations[case]["missing"]
                 else ""), flush=True)
        atomic.write_json(path, {  # after every situation: an interruption loses one
            "what": f"shipcolav.study.cases_measures: the similarity measures of {spec.name} "
                    "(docs/record/imazu_study.md; read by shipcolav.analysis.cases_similarity)",
            "base": {"model": stored_paths.relative_path(spec.base, paths.PAPER_DATA),
                     "model_sha256": results.file_sha256(spec.base)},
            "precision": spec.precision,
            "expected_seeds": list(spec.seeds), "probe_size": probing.PROBE_SIZE,
            "situations": {c: situations[c] for c in spec.names if c in situations}})
    return path

