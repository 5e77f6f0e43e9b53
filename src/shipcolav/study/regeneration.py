"""The similarity measures' networks, regenerated from the stored runs.

Only the base network (``data/base/model.pt``, base seed 0) is committed; the target cases'
from-scratch baselines and base seed 1 (the ceiling of the representational measure) are not.
``regenerate`` (``python -m shipcolav.study.probing regenerate``; expensive: ~41 runs of 1-4 min on
one core) trains each missing network again, deterministically, from its stored run's config.json,
into ``data/similarity/runs/{case}/baseline/layers=0/seed={s}/model.pt`` (git-ignored, like every
run's model.pt), checks it against what the grid stored (curve.csv byte for byte, the greedy
episode, and model.pt's sha256 equal to the ``model_sha256`` in the stored result.json; the
golden replay, ``paper_tests/study/test_golden.py``, proves the same for base seed 0), appends the
check to ``regenerated.json`` (committed), and removes the regenerated run's other files.
Resumable. A network that does not match is recorded as not verified, and ``verified_model``
never returns it. This module trains (it imports ``shipcolav.agent.dqn``), so it sits with the grid.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.architecture import BASELINE_LEVEL
from shipcolav.runs import atomic, results
from shipcolav.sim.cases import BASE_CASE, TARGET_CASES

SIMILARITY = paths.PAPER_DATA / "similarity"
"""data/similarity/: the regenerated networks (ignored), regenerated.json and measures.json."""

REGENERATED_FILE = "regenerated.json"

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
    from shipcolav.agent import dqn
    from shipcolav.runs.run_config import DQNConfig, config_hash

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
    to 2 after training (once, FREEZE.json; the re-keying is in the git history), which rewrote
    config.json and result.json but not the uncommitted model.pt files: so the regenerated
    checkpoint is written once more, same tensors and configuration, with the run's version-1
    hash (``config_hash_v1``), as it was written at training time, and that file's sha256 must
    equal the stored one. The base runs' result.json predates ``model_sha256``: for them the curve
    and the greedy episode are the check.
    """
    import tempfile

    import torch

    from shipcolav.agent.checkpoint import write_checkpoint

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
    from shipcolav.agent.evaluate import greedy_episode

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
        atomic.write_json(root / REGENERATED_FILE, dict(sorted(record.items())))
        print(f"{run_name(case, seed)}: {'verified' if entry['verified'] else 'DIFFERS'} "
              f"({entry['seconds']:.0f} s)", flush=True)
    return read_regenerated(root)
