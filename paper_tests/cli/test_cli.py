"""``python -m shipcolav``: wrong flags fail with one line and status 2 before writing anything;
a tiny train -> evaluate -> transfer round trip works end to end on the real environment."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import shipcolav
from shipcolav import cli
from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.network import layer_parameters
from shipcolav.agent.transfer import build_network
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim.config import constants_table

SRC = Path(shipcolav.__file__).resolve().parents[1]
TINY = ["--episodes", "2", "--learning-starts", "4", "--batch-size", "4", "--no-progress"]


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "error:" in line]


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> tuple[Path, str]:
    cfg = DQNConfig(episodes=3)
    path = tmp_path_factory.mktemp("ckpt") / "model.pt"
    net = build_network("baseline", None, None, None, seed=0)
    write_checkpoint(path, net.state_dict(), cfg.to_dict(), config_hash(cfg))
    truncated = path.with_name("truncated.pt")
    truncated.write_bytes(path.read_bytes()[:1000])
    return path, config_hash(cfg)


def bad_train_argvs(ckpt: Path) -> list[tuple[list[str], str]]:
    cut = str(ckpt.with_name("truncated.pt"))
    return [
        (["--bogus"], "--bogus"),
        (["--case", "case9"], "case9"),
        (["--episodes", "0"], "'0'"),
        (["--episodes", "ten"], "'ten'"),
        (["--seed", "-1"], "'-1'"),
        (["--method", "finetune", "--layers", "2"], "--from-checkpoint"),
        (["--from-checkpoint", str(ckpt)], "--from-checkpoint"),
        (["--layers", "2"], "--layers 2"),
        (["--method", "finetune", "--from-checkpoint", str(ckpt)], "--layers"),
        (["--method", "finetune", "--layers", "5", "--from-checkpoint", str(ckpt)], "'5'"),
        (["--method", "feature-extraction", "--layers", "4+2fc", "--from-checkpoint", str(ckpt)],
         "4+2fc"),
        (["--method", "finetune", "--layers", "2", "--from-checkpoint", cut], "truncated"),
        (["--method", "finetune", "--layers", "2", "--from-checkpoint", str(ckpt) + ".absent"],
         "does not exist"),
        (["--method", "finetune", "--layers", "2", "--from-checkpoint", str(ckpt),
          "--base-config-hash", "0123456789ab"], "0123456789ab"),
        (["--learning-rate", "-1"], "learning_rate"),
        (["--gamma", "2"], "gamma"),
    ]


def test_bad_train_flags_fail_with_one_line_and_write_nothing(tmp_path, capsys, checkpoint):
    out = tmp_path / "out"
    for extra, named in bad_train_argvs(checkpoint[0]):
        code, stdout, stderr = run_cli(["train", "--out", str(out), *extra], capsys)
        assert code == 2, (extra, stderr)
        lines = error_lines(stderr)
        assert len(lines) == 1 and named in lines[0], (extra, stderr)
        assert "Traceback" not in stderr
        assert not out.exists(), extra


def test_bad_evaluate_flags_fail_with_one_line_and_write_nothing(tmp_path, capsys, checkpoint):
    model, _ = checkpoint
    out = tmp_path / "eval" / "e.json"
    cases = [
        (["--model", f"{model}.absent", "--case", "base", "--episodes", "1"], "does not exist"),
        (["--model", str(model.with_name("truncated.pt")), "--case", "base", "--episodes", "1"],
         "truncated"),
        (["--model", str(model), "--case", "case7", "--episodes", "1"], "case7"),
        (["--model", str(model), "--case", "base", "--episodes", "-2"], "'-2'"),
        (["--model", str(model), "--case", "base"], "--episodes"),
    ]
    for extra, named in cases:
        code, _, stderr = run_cli(["evaluate", "--out", str(out), *extra], capsys)
        assert code == 2, (extra, stderr)
        lines = error_lines(stderr)
        assert len(lines) == 1 and named in lines[0], (extra, stderr)
        assert not out.parent.exists(), extra


def test_help_documents_every_flag(capsys):
    code, stdout, _ = run_cli(["train", "--help"], capsys)
    assert code == 0
    for f in dataclasses.fields(DQNConfig):
        if f.name not in ("method", "level", "checkpoint", "case_spec"):  # case_spec: --case
            assert "--" + f.name.replace("_", "-") in stdout, f.name
    for flag in ("--out", "--from-checkpoint", "--method", "--layers",
                 "anchor: docs/guide/decisions.md#dqn"):
        assert flag in stdout
    code, stdout, _ = run_cli(["--help"], capsys)
    assert all(c in stdout for c in ("train", "evaluate", "constants", "grid"))


def test_constants_prints_the_table(capsys):
    code, stdout, _ = run_cli(["constants"], capsys)
    assert code == 0 and stdout.strip() == constants_table().strip()


def test_train_evaluate_transfer_end_to_end(tmp_path, capsys):
    out = tmp_path / "data"
    env = {**os.environ, "PYTHONPATH": str(SRC), "SDL_VIDEODRIVER": "dummy", "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "shipcolav", "train", "--case", "base", "--seed", "0",
         "--out", str(out), *TINY],
        capture_output=True, text=True, env=env, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    base_dir = results.run_dir(out, "base", "baseline", "0", 0)
    assert done.stdout.strip() == str(base_dir)
    base = results.load_run(base_dir)
    assert base.result["episodes"] == 2
    assert set(base.curve["outcome"]) <= {"goal", "collision", "timeout", "off_chart"}

    model = base_dir / results.MODEL_FILE
    evaluation = tmp_path / "eval.json"
    code, _, stderr = run_cli(["evaluate", "--model", str(model), "--case", "case2",
                               "--episodes", "1", "--out", str(evaluation)], capsys)
    assert code == 0, stderr
    summary = json.loads(evaluation.read_text())
    rollout = summary["rollouts"][0]
    assert sum(summary["outcomes"].values()) == 1
    assert len(rollout["own_ship"]) == rollout["decisions"] + 1  # start + after each decision
    assert len(rollout["target_ships"]) == 2  # case 2: two target ships
    assert summary["model_config_hash"] == base.config_hash

    code, stdout, stderr = run_cli(
        ["train", "--case", "case1", "--seed", "1", "--out", str(out), "--from-checkpoint",
         str(model), "--method", "feature-extraction", "--layers", "3", *TINY], capsys)
    assert code == 0, stderr
    fe_dir = results.run_dir(out, "case1", "feature_extraction", "3", 1)
    fe = results.load_run(fe_dir)
    assert fe.config["base_config_hash"] == base.config_hash
    base_sd = torch.load(model, weights_only=True)["state_dict"]
    fe_sd = torch.load(fe_dir / results.MODEL_FILE, weights_only=True)["state_dict"]
    frozen = layer_parameters(build_network("baseline", None, None, None, 0), "3")
    for name in fe_sd:
        assert torch.equal(fe_sd[name], base_sd[name]) == (name in frozen), name
