"""Run directories, the stable curve format, atomic writing and completeness checks."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.runs import atomic, results
from shipcolav.runs.results import IncompleteRunError, is_complete, load_run, run_dir

ROWS = [
    {"episode": i, "reward": 0.1 * i - 1000.0 / 3, "decisions": 10 + i, "sim_steps": 90 + i,
     "outcome": ("goal", "collision", "timeout")[i % 3], "colreg_reward": -5.0 * i,
     "colreg_penalties": i, "epsilon": 1.0 - 0.095 * i}
    for i in range(10)
]


def write_run(path: Path, rows=ROWS, config_hash="abcdef012345", episodes=None) -> Path:
    """A complete run as train() leaves it (model.pt holds a tiny tensor dict)."""
    import torch

    path.mkdir(parents=True, exist_ok=True)
    config = {"case": "base", "episodes": len(rows) if episodes is None else episodes}
    results.write_config(path / results.CONFIG_FILE, config, config_hash)
    results.write_curve(path / results.CURVE_FILE, rows)
    write_checkpoint(path / results.MODEL_FILE, {"w": torch.zeros(2)}, config, config_hash)
    atomic.write_json(path / results.RESULT_FILE, results.summarize(rows, 1.5, config_hash))
    return path


def test_run_directories_are_named_by_what_made_them():
    assert run_dir("data", "case2", "feature_extraction", "3", 7) == Path(
        "data/runs/case2/feature_extraction/layers=3/seed=7"
    )
    assert run_dir("d", "base", "baseline", None, 0) == Path("d/runs/base/baseline/layers=0/seed=0")
    assert run_dir("d", "case1", "finetune", "4+2fc", 9).name == "seed=9"
    with pytest.raises(ValueError, match="'2'"):
        run_dir("d", "base", "baseline", "2", 0)
    with pytest.raises(ValueError, match="'..'"):
        run_dir("d", "..", "baseline", "0", 0)


def test_curve_round_trips_exactly(tmp_path):
    results.write_curve(tmp_path / "curve.csv", ROWS)
    header = (tmp_path / "curve.csv").read_text().splitlines()[0]
    assert header == ",".join(results.CURVE_COLUMNS)
    curve = results.read_curve(tmp_path / "curve.csv")
    for column in results.CURVE_COLUMNS:
        assert curve[column].tolist() == [r[column] for r in ROWS], column
    assert curve["episode"].dtype == np.int64 and curve["reward"].dtype == np.float64


def test_a_complete_run_loads(tmp_path):
    run = load_run(write_run(tmp_path / "run"))
    assert run.config_hash == "abcdef012345"
    assert run.result["episodes"] == 10 and len(run.curve["reward"]) == 10
    last_fifth = [r["reward"] for r in ROWS[8:]]
    assert run.result["final_mean_reward"] == pytest.approx(np.mean(last_fifth))
    assert run.result["outcomes"] == {"goal": 4, "collision": 3, "timeout": 3}
    assert run.config == {"case": "base", "episodes": 10}
    assert run.provenance["shipcolav_version"] and "torch" in run.provenance["versions"]
    assert set(run.provenance) >= {"git_commit", "git_dirty"}
    assert is_complete(tmp_path / "run") and is_complete(tmp_path / "run", "abcdef012345")
    assert not is_complete(tmp_path / "run", "000000000000")


def test_a_crash_before_the_rename_leaves_nothing_that_looks_complete(tmp_path, monkeypatch):
    run = write_run(tmp_path / "run")
    (run / results.RESULT_FILE).unlink()
    old_curve = (run / results.CURVE_FILE).read_bytes()

    def crash(src, dst):
        raise OSError("simulated crash before rename")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="simulated"):
        atomic.write_json(run / results.RESULT_FILE, {"episodes": 10})
    with pytest.raises(OSError, match="simulated"):
        results.write_curve(run / results.CURVE_FILE, ROWS[:3])
    monkeypatch.undo()
    assert not (run / results.RESULT_FILE).exists()
    assert (run / results.CURVE_FILE).read_bytes() == old_curve  # the old file, whole
    assert not list(run.glob("*.tmp"))
    assert not is_complete(run)


def test_a_leftover_tmp_file_is_not_a_result(tmp_path):
    """A process killed between write and rename leaves only ``result.json.tmp``."""
    run = write_run(tmp_path / "run")
    (run / results.RESULT_FILE).rename(run / (results.RESULT_FILE + ".tmp"))
    with pytest.raises(IncompleteRunError, match="did not finish"):
        load_run(run)


@pytest.mark.parametrize("damage", ["empty", "no_result", "no_curve", "corrupt_model",
                                    "short_curve", "hash_mismatch", "bad_json"])
def test_load_run_refuses_an_incomplete_directory(tmp_path, damage):
    run = write_run(tmp_path / "run")
    if damage == "empty":
        for f in run.iterdir():
            f.unlink()
    elif damage == "no_result":
        (run / results.RESULT_FILE).unlink()
    elif damage == "no_curve":
        (run / results.CURVE_FILE).unlink()
    elif damage == "corrupt_model":
        result = json.loads((run / results.RESULT_FILE).read_text())
        result["model_sha256"] = results.file_sha256(run / results.MODEL_FILE)
        atomic.write_json(run / results.RESULT_FILE, result)
        data = (run / results.MODEL_FILE).read_bytes()
        (run / results.MODEL_FILE).write_bytes(data[: len(data) // 2])
    elif damage == "short_curve":
        results.write_curve(run / results.CURVE_FILE, ROWS[:7])
    elif damage == "hash_mismatch":
        config = json.loads((run / results.CONFIG_FILE).read_text())
        config["config_hash"] = "999999999999"
        atomic.write_json(run / results.CONFIG_FILE, config)
    elif damage == "bad_json":
        (run / results.RESULT_FILE).write_text('{"episodes": 1')
    with pytest.raises(IncompleteRunError, match=str(run)):
        load_run(run)
    assert not is_complete(run)


def test_summary_uses_the_last_fifth_of_the_episodes():
    rows = [dict(ROWS[0], reward=float(i)) for i in range(10)]
    assert results.summarize(rows, 0.0, "h")["final_mean_reward"] == 8.5
    assert results.summarize(rows[:3], 0.0, "h")["final_mean_reward"] == 2.0  # at least one


def test_a_run_without_model_pt_still_reads(tmp_path):
    """Only data/base/model.pt is committed; a grid run's curve, config and result suffice."""
    run = write_run(tmp_path / "run")
    (run / results.MODEL_FILE).unlink()
    assert load_run(run).result["episodes"] == len(ROWS)
    assert is_complete(run)
