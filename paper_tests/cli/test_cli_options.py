"""Each command's options are declared once (``shipcolav.cli.COMMANDS``: a dataclass per command,
after CleanRL's ``Args``): its parser is built from the declaration, parsed flags come back as the
declaration, ``grid`` is parsed by the same parser as every other command, and ``train`` prepares
its run's configuration once before handing it to the learner.
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

import shipcolav
from shipcolav import cli
from shipcolav.agent import checkpoint as checkpoint_module
from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.transfer import build_network
from shipcolav.design import options
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.study import grid_command, verify

PACKAGE = Path(shipcolav.__file__).resolve().parent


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

    import argparse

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
