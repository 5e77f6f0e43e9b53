"""``python -m shipcolav``, its command line read by one parser and refused in one line.

Each command's options are declared once (``shipcolav.cli.COMMANDS``: a dataclass per command,
after CleanRL's ``Args``): its parser is built from the declaration, parsed flags come back as the
declaration, ``grid`` is parsed by the same parser as every other command, and ``train`` prepares
its run's configuration once before handing it to the learner. Every bad command line (flags,
values, checkpoints missing, truncated, foreign or stale, an output directory under a file or
read-only) fails with one ``error:`` line naming the bad value, exit status 2, no traceback and
nothing written, in process and through the real entry point. A tiny train -> evaluate ->
transfer round trip works end to end on the real environment.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import shipcolav
from _checkpoints import STALE_HASH, broken_checkpoints
from _grid_runs import subprocess_env
from shipcolav import cli, options
from shipcolav.agent import checkpoint as checkpoint_module
from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.network import layer_parameters
from shipcolav.agent.transfer import build_network
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim.config import constants_table
from shipcolav.study import grid_command, verify

PACKAGE = Path(shipcolav.__file__).resolve().parent
SRC = PACKAGE.parent
TINY = ["--episodes", "2", "--learning-starts", "4", "--batch-size", "4", "--no-progress"]


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """The exit status, stdout and stderr of ``python -m shipcolav ARGV``, run in process."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --- One parser, built from each command's declaration -------------------------------------------

def _subparser(command: str):
    commands = next(a for a in cli.build_parser()._actions if a.dest == "command")
    return commands.choices[command]


def _declared_flags(declared: type) -> set[str]:
    flags = set()
    for f in dataclasses.fields(declared):
        inner = f.metadata.get("options_of")
        names = ([g.name for g in dataclasses.fields(inner) if g.name not in f.metadata["skip"]]
                 if inner else [f.name])
        flags |= {"--" + name.replace("_", "-") for name in names}
    return flags


@pytest.mark.parametrize("command", sorted(cli.COMMANDS))
def test_every_command_s_flags_are_its_declaration(command: str) -> None:
    declared = cli.COMMANDS[command][0]
    found = {s for a in _subparser(command)._actions for s in a.option_strings[:1]
             if s != "-h"}  # a --flag/--no-flag setting by its first name
    assert found == (set() if declared is None else _declared_flags(declared))


def test_the_declarations_are_the_ones_the_commands_run() -> None:
    assert cli.COMMANDS["grid"][0] is grid_command.GridArgs
    assert cli.COMMANDS["verify"][0] is verify.VerifyArgs
    hyper = {f.name for f in dataclasses.fields(DQNConfig)} - set(cli._RUN_FIELDS)
    train = cli.parse(["train", "--out", "x"])[1]
    assert set(train.hyperparameters) == hyper  # every other DQNConfig field is a flag
    assert train.hyperparameters == {f.name: f.default for f in dataclasses.fields(DQNConfig)
                                     if f.name in hyper}


def test_flags_come_back_as_the_declaration_typed_by_it() -> None:
    command, args = cli.parse(["train", "--out", "runs", "--seed", "3", "--gamma", "0.9",
                               "--no-fused-adam", "--double-dqn", "--exploration-decisions", "7",
                               "--from-checkpoint", "b.pt", "--no-progress"])
    assert command == "train" and isinstance(args, cli.TrainArgs)
    assert (args.out, args.seed, args.from_checkpoint, args.no_progress) == (
        Path("runs"), 3, Path("b.pt"), True)
    hyper = args.hyperparameters
    assert (hyper["gamma"], hyper["fused_adam"], hyper["double_dqn"]) == (0.9, False, True)
    assert hyper["exploration_decisions"] == 7 and isinstance(hyper["exploration_decisions"], int)
    command, args = cli.parse(["grid", "--profile", "smoke", "--cases", "base", "case1",
                               "--jobs", "2"])
    assert args == grid_command.GridArgs(profile="smoke", cases=("base", "case1"), jobs=2)
    assert cli.parse(["verify", "--all"])[1] == verify.VerifyArgs(all=True)
    assert cli.parse(["constants"]) == ("constants", None)
    assert cli.parse(["watch", "--rollout", "g.json", "--fps", "2.5"])[1] == cli.WatchArgs(
        rollout=Path("g.json"), fps=2.5)


def test_no_command_declares_a_flag_outside_its_declaration() -> None:
    """One parser (``cli.build_parser``), built by ``options.add_options``: the command modules
    add no argument themselves."""
    for name in ("cli.py", "study/grid_command.py", "study/grid.py", "study/verify.py"):
        tree = ast.parse((PACKAGE / name).read_text(encoding="utf-8"))
        calls = [n.func.attr for n in ast.walk(tree) if isinstance(n, ast.Call)
                 and isinstance(n.func, ast.Attribute)]
        assert not {"add_argument", "add_mutually_exclusive_group",
                    "add_argument_group"} & set(calls), name
        parsers = calls.count("ArgumentParser")
        assert parsers == (1 if name == "cli.py" else 0), name


def test_a_combination_the_grid_refuses_reads_as_argparse_s(tmp_path, capsys) -> None:
    for argv, named in ((["--seeds", "10-12"], "--seeds and --lines go together"),
                        (["--jobs", "0"], "--jobs must be a positive integer, got 0")):
        with pytest.raises(SystemExit) as exc:
            cli.main(["grid", "--profile", "smoke", "--out", str(tmp_path / "out"), *argv])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and err.startswith("usage: python -m shipcolav grid ")
        assert err.splitlines()[-1] == f"python -m shipcolav grid: error: {named}"
    assert not (tmp_path / "out").exists()
    with pytest.raises(options.OptionError, match="go together"):
        grid_command.run(grid_command.GridArgs(lines=("case1:finetune:3",)))


def test_an_option_declaration_builds_what_it_says() -> None:
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Args:
        """A command."""

        count: int = options.option(options.REQUIRED, "how many", parse=options.positive_int)
        names: tuple[str, ...] | None = options.option(None, "which", choices=("a", "b"))
        rate: float = options.option(0.5, "how fast (50 %)", show_default=True)
        loud: bool = options.switch("say it")

    parser = options.add_options(argparse.ArgumentParser(prog="p"), Args)
    args = options.read_options(Args, parser.parse_args(["--count", "2", "--names", "b", "a"]))
    assert args == Args(count=2, names=("b", "a"))
    assert "how fast (50 %) (default: 0.5)" in " ".join(parser.format_help().split())
    for bad in (["--names", "a"], ["--count", "0"], ["--count", "1", "--names", "c"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)


# --- One configuration, prepared once -------------------------------------------------------------


@pytest.fixture()
def counted(monkeypatch, tmp_path):
    """``dqn.train`` replaced by a recorder; counts of DQNConfig checks and base checkpoint reads
    up to it."""
    counts = {"configs": 0, "checkpoint reads": 0}
    handed = []
    post_init, load = DQNConfig.__post_init__, checkpoint_module.load_checkpoint

    def counting_post_init(self):
        counts["configs"] += 1
        post_init(self)

    def counting_load(*args, **kwargs):
        counts["checkpoint reads"] += 1
        return load(*args, **kwargs)

    from shipcolav.agent import dqn

    monkeypatch.setattr(DQNConfig, "__post_init__", counting_post_init)
    monkeypatch.setattr(checkpoint_module, "load_checkpoint", counting_load)
    monkeypatch.setattr(dqn, "train", lambda cfg, out, progress: handed.append(cfg) or out)
    return counts, handed


def test_train_prepares_the_configuration_once_and_hands_it_down(tmp_path, counted) -> None:
    counts, handed = counted
    assert cli.main(["train", "--out", str(tmp_path), "--episodes", "3", "--reading",
                     "exploit-early", "--no-progress"]) == 0
    assert counts == {"configs": 1, "checkpoint reads": 0}
    (cfg,) = handed
    assert (cfg.episodes, cfg.exploration_fraction, cfg.reading) == (3, 0.1, "exploit-early")
    base = tmp_path / "base.pt"
    base_cfg = DQNConfig(episodes=3)
    write_checkpoint(base, build_network("baseline", None, None, None, seed=0).state_dict(),
                     base_cfg.to_dict(), config_hash(base_cfg))
    counts.update(configs=0)
    assert cli.main(["train", "--out", str(tmp_path), "--case", "case1", "--method", "finetune",
                     "--layers", "3", "--from-checkpoint", str(base), "--no-progress"]) == 0
    assert counts == {"configs": 1, "checkpoint reads": 0}  # the learner reads the base network
    assert handed[-1].checkpoint == str(base) and handed[-1].base_config_hash is None


# --- Bad command lines ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, Path]:
    """A good base checkpoint and its broken variants: missing, truncated, foreign, stale."""
    return broken_checkpoints(tmp_path_factory.mktemp("checkpoints"))


# (command, flags, text the one error line must name); {name} is a path of ``checkpoints``.
BAD_COMMAND_LINES = [
    ("grid", ["--profile", "bogus"], "bogus"),
    ("grid", ["--backend", "spark"], "spark"),
    ("grid", ["--cases", "base", "case9"], "case9"),
    ("grid", ["--jobs", "0"], "got 0"),
    ("grid", ["--jobs", "-2"], "got -2"),
    ("grid", ["--jobs", "two"], "'two'"),
    ("grid", ["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
    ("grid", ["--base", "{missing}"], "does not exist"),
    ("grid", ["--base", "{truncated}"], "truncated"),
    ("grid", ["--base", "{foreign}"], "not a shipcolav checkpoint"),
    ("grid", ["--base", "{text}"], "not a shipcolav checkpoint"),
    ("grid", ["--base", "{stale}"], STALE_HASH),
    ("grid", ["--out", "{file}/sub", "--cases", "base"], "a_file"),
    ("grid", ["--out", "{file}", "--cases", "base"], "a_file is a file"),
    ("train", ["--bogus"], "--bogus"),
    ("train", ["--case", "case9"], "case9"),
    ("train", ["--method", "bogus"], "bogus"),
    ("train", ["--method", "baseline", "--layers", "2"], "--layers 2"),
    ("train", ["--layers", "2"], "--layers 2"),  # baseline is the default method
    ("train", ["--method", "finetune", "--layers", "2"], "--from-checkpoint"),
    ("train", ["--from-checkpoint", "{good}"], "--from-checkpoint"),
    ("train", ["--method", "finetune", "--from-checkpoint", "{good}"], "--layers"),
    ("train", ["--method", "feature-extraction", "--layers", "4+2fc", "--from-checkpoint",
               "{good}"], "4+2fc"),
    ("train", ["--method", "finetune", "--layers", "5", "--from-checkpoint", "{good}"], "'5'"),
    ("train", ["--episodes", "0"], "'0'"),
    ("train", ["--episodes", "-4"], "'-4'"),
    ("train", ["--episodes", "ten"], "'ten'"),
    ("train", ["--seed", "-1"], "'-1'"),
    ("train", ["--learning-rate", "-1"], "learning_rate"),
    ("train", ["--gamma", "2"], "gamma"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{missing}"],
     "does not exist"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{truncated}"],
     "truncated"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{foreign}"],
     "not a shipcolav checkpoint"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{stale}"],
     STALE_HASH),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{good}",
               "--base-config-hash", STALE_HASH], STALE_HASH),
    ("train", ["--out", "{file}/sub"], "a_file is not a directory"),
    ("evaluate", ["--model", "{text}", "--case", "base", "--episodes", "1"],
     "not a shipcolav checkpoint"),
    ("evaluate", ["--model", "{missing}", "--case", "base", "--episodes", "1"], "does not exist"),
    ("evaluate", ["--model", "{truncated}", "--case", "base", "--episodes", "1"], "truncated"),
    ("evaluate", ["--model", "{good}", "--case", "case7", "--episodes", "1"], "case7"),
    ("evaluate", ["--model", "{good}", "--case", "base", "--episodes", "-2"], "'-2'"),
    ("evaluate", ["--model", "{good}", "--case", "base"], "--episodes"),
]


def _argv(command: str, flags: list[str], checkpoints: dict[str, Path], out: Path) -> list[str]:
    flags = [f.format(**checkpoints) for f in flags]
    defaults = {"grid": ["--profile", "smoke", "--out", str(out), "--jobs", "1"],
                "train": ["--out", str(out), "--episodes", "2"],
                "evaluate": ["--out", str(out / "e.json")]}[command]
    # Later flags win with argparse: the case's own --out, --jobs or --profile replaces the default.
    return [command, *defaults, *flags]


def _one_line_refusal(code: int, stderr: str, named: str, out: Path) -> list[str]:
    """What is wrong with a refusal: exit status 2, one error line naming ``named``, no
    traceback, nothing written. Empty when it is right."""
    lines = [line for line in stderr.splitlines() if "error:" in line]
    return [problem for problem, bad in (
        (f"exit status {code}", code != 2),
        ("a traceback", "Traceback" in stderr),
        (f"error lines {lines} do not name {named!r} once",
         len(lines) != 1 or named not in lines[0]),
        (f"{out} was written", out.exists()),
    ) if bad]


IDS = [f"{c}{''.join(f[:2])}" for c, f, _ in BAD_COMMAND_LINES]


@pytest.mark.parametrize("command, flags, named", BAD_COMMAND_LINES, ids=IDS)
def test_a_bad_command_line_fails_in_one_line_and_writes_nothing(tmp_path, capsys, checkpoints,
                                                                 command, flags, named):
    out = tmp_path / "out"
    try:
        code = cli.main(_argv(command, flags, checkpoints, out))
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert _one_line_refusal(code, capsys.readouterr().err, named, out) == []


@pytest.mark.slow
def test_every_bad_command_line_fails_the_same_as_python_m_shipcolav(tmp_path, checkpoints):
    """The same refusals through the real entry point, all started at once (each one is mostly
    interpreter and torch start-up)."""
    started = []
    for i, (command, flags, named) in enumerate(BAD_COMMAND_LINES):
        out = tmp_path / f"out{i}"
        argv = [sys.executable, "-m", "shipcolav", *_argv(command, flags, checkpoints, out)]
        process = subprocess.Popen(argv, env=subprocess_env(), stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        started.append((IDS[i], process, named, out))
    problems = {}
    for name, process, named, out in started:
        _, stderr = process.communicate(timeout=600)
        found = _one_line_refusal(process.returncode, stderr, named, out)
        if found:
            problems[name] = (found, stderr[-500:])
    assert problems == {}


@contextlib.contextmanager
def _read_only_directory(path: Path):
    """``path`` as a directory nobody can write into, root included: ``chmod 500`` for a normal
    user; for root (who ignores permission bits) the immutable attribute (``chattr +i``), or else
    a read-only tmpfs mounted there. Fails, naming what was tried, when none works."""
    path.mkdir()
    if os.geteuid() != 0:
        path.chmod(0o500)
        try:
            yield path
        finally:
            path.chmod(0o700)
        return
    tried = []
    for lock, unlock in ((["chattr", "+i", str(path)], ["chattr", "-i", str(path)]),
                         (["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(path)],
                          ["umount", str(path)])):
        try:
            done = subprocess.run(lock, capture_output=True, text=True, timeout=30, check=False)
        except FileNotFoundError as exc:
            tried.append(f"{lock[0]}: {exc}")
            continue
        if done.returncode == 0:
            try:
                yield path
            finally:
                subprocess.run(unlock, capture_output=True, timeout=30, check=False)
            return
        tried.append(f"{' '.join(lock[:2])}: {done.stderr.strip()}")
    pytest.fail("cannot make a directory read-only for root here: " + "; ".join(tried))


@pytest.mark.parametrize("entry", ["in_process",
                                   pytest.param("python_m_shipcolav", marks=pytest.mark.slow)])
def test_a_read_only_output_directory_is_refused_in_one_line(tmp_path, capsys, entry):
    with _read_only_directory(tmp_path / "read_only") as read_only:
        probe = read_only / "probe"
        with pytest.raises(OSError):
            probe.mkdir()  # the mechanism works: nothing can be created there
        for command, extra in (("grid", ["--profile", "smoke", "--cases", "base"]),
                               ("train", ["--episodes", "2"])):
            for out in (read_only, read_only / "sub"):
                argv = [command, "--out", str(out), *extra]
                if entry == "in_process":
                    code, _, stderr = run_cli(argv, capsys)
                else:
                    done = subprocess.run([sys.executable, "-m", "shipcolav", *argv],
                                          env=subprocess_env(), capture_output=True, text=True,
                                          timeout=300, check=False)
                    code, stderr = done.returncode, done.stderr
                assert code == 2, (command, out, stderr)
                assert "Traceback" not in stderr
                lines = [line for line in stderr.splitlines() if "error:" in line]
                assert len(lines) == 1 and str(read_only) in lines[0], stderr
        assert list(read_only.iterdir()) == []


# --- Help, constants and a round trip -------------------------------------------------------------


def test_help_documents_every_flag_and_command(capsys):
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


@pytest.mark.slow  # trains two runs
@pytest.mark.parametrize("entry", ["in_process", "python_m_shipcolav"])
def test_a_tiny_train_evaluate_transfer_round_trip_works_end_to_end(tmp_path, capsys, entry):
    """The base run is trained in this process or through ``python -m shipcolav`` (slow); it
    prints its run directory, and the evaluation and the transfer start from its network."""
    out = tmp_path / "data"
    argv = ["train", "--case", "base", "--seed", "0", "--out", str(out), *TINY]
    if entry == "in_process":
        code, stdout, stderr = run_cli(argv, capsys)
    else:
        env = {**os.environ, "PYTHONPATH": str(SRC), "SDL_VIDEODRIVER": "dummy",
               "OMP_NUM_THREADS": "1"}
        done = subprocess.run([sys.executable, "-m", "shipcolav", *argv], capture_output=True,
                              text=True, env=env, timeout=300, check=False)
        code, stdout, stderr = done.returncode, done.stdout, done.stderr
    assert code == 0, stderr
    base_dir = results.run_dir(out, "base", "baseline", "0", 0)
    assert stdout.strip() == str(base_dir)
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
