"""Command line: ``python -m shipcolav {train, evaluate, watch, constants, cases, verify, grid}``.

Each command's options are declared once, as a dataclass whose fields carry type, default and help
(``TrainArgs``, ``EvaluateArgs``, ``WatchArgs``; ``verify.VerifyArgs``, ``grid_command.GridArgs``),
from which the parser is built (``shipcolav.options``, after CleanRL's ``Args``); the
hyperparameter flags of ``train`` are ``DQNConfig``'s own fields, with their help texts.

Every value is checked before anything is written; a wrong flag or value prints one line
(``error: ...``, or argparse's own message for flags) and exits with status 2, without a
traceback. Torch is imported only by the commands that need it.

Examples::

    python -m shipcolav train --case base --seed 0 --episodes 200 --out data
    python -m shipcolav train --case case1 --seed 3 --episodes 200 --out data \\
        --from-checkpoint data/base/model.pt --method finetune --layers 3
    python -m shipcolav evaluate --model data/base/model.pt --case base --episodes 1 --out e.json
    python -m shipcolav watch --rollout data/base/greedy.json          # in a window
    python -m shipcolav watch --rollout data/base/greedy.json --save base.gif
    python -m shipcolav constants
    python -m shipcolav verify --sample 5          # retrain 5 stored runs, compare byte for byte
    python -m shipcolav verify --lines 2           # any CPU: 2 lines' seeds retrained, tested
    python -m shipcolav verify --claim 5.1.1-e.case2   # any CPU: one claim's runs, its verdict
    python -m shipcolav cases generate --n 5 --seed 1 --out my_cases   # docs/guide/cases.md
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import options, readings
from shipcolav.architecture import TRANSFER_LEVELS
from shipcolav.options import REQUIRED, non_negative_int, option, positive_int, switch
from shipcolav.report import generated_set
from shipcolav.runs.run_config import DQNConfig
from shipcolav.sim import cases
from shipcolav.study import grid_command, similarity_study, verify

_METHOD_FLAGS = {"finetune": "finetune", "feature-extraction": "feature_extraction"}
_RUN_FIELDS = ("case", "method", "level", "seed", "episodes", "checkpoint", "base_config_hash",
               "reading", "case_spec")
"""DQNConfig fields set by the run flags; every other field is a hyperparameter flag."""
_CONFIG = {f.name: f for f in dataclasses.fields(DQNConfig)}


class UsageError(ValueError):
    """A combination of flags that cannot work (exit status 2)."""


def _reading(text: str) -> str:
    """A ``parse`` function: a reading's name (shipcolav.readings), refused naming the
    known ones."""
    try:
        readings.get_reading(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _case(text: str) -> str:
    """An argparse type: a built-in case's name or a case file (read and checked now, so a bad
    one fails in one line before anything runs); the text itself is kept."""
    from shipcolav.cases import case_files
    from shipcolav.sim.encounters import CaseError

    try:
        case_files.case_argument(text)
    except CaseError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _run_flag(name: str, **kwargs: Any) -> Any:
    """The option of the run field ``name`` of ``DQNConfig``: its default and help text."""
    return option(_CONFIG[name].default, _CONFIG[name].metadata["help"], show_default=True,
                  **kwargs)


@dataclass(frozen=True, kw_only=True)
class TrainArgs:
    """Train one run; it is stored under OUT/runs/{case}/{method}/layers={L}/seed={S}
    (config.json, curve.csv, model.pt, then result.json as the completion marker)."""

    case: str = option(cases.BASE_CASE, "a built-in case (python -m shipcolav cases) or a case "
                       "file FILE.toml (docs/guide/cases.md); default: base", metavar="CASE")
    seed: int = _run_flag("seed", parse=non_negative_int)
    episodes: int = _run_flag("episodes", parse=positive_int)
    out: Path = option(REQUIRED, "results root: the run directory is created under it",
                       metavar="DIR")
    from_checkpoint: Path | None = option(None, "base network model.pt to transfer from (needs "
                                          "--method and --layers)", metavar="PATH")
    method: str | None = option(None, "transfer method (§3.3, Fig. 3); without it: the baseline "
                                "(random init)", choices=("baseline", *_METHOD_FLAGS))
    layers: str | None = option(None, "transfer level: the first 1-4 conv layers, or 4+2fc = the "
                                "whole network", choices=tuple(TRANSFER_LEVELS))
    base_config_hash: str | None = _run_flag("base_config_hash", metavar="HASH")
    reading: str = option(readings.REFERENCE, "the reading of the paper "
                          "(shipcolav.readings): reference (default) or a named set of "
                          "changes to it, whose DQN settings become the defaults", parse=_reading,
                          metavar="NAME")
    no_progress: bool = switch("no progress bar")
    hyperparameters: Mapping[str, Any] = options.options_of(
        DQNConfig, "hyperparameters (DQNConfig; each says where its value comes from)",
        skip=_RUN_FIELDS)

    def config(self) -> DQNConfig:
        """The run these flags describe, prepared once and checked by ``DQNConfig``: the
        reading's settings (``Reading.apply``) where no flag sets them. Nothing is read or
        written; ``dqn.train`` checks the base checkpoint before it writes."""
        from shipcolav.cases import case_files
        from shipcolav.sim import encounters

        if self.method in (None, "baseline"):
            if self.from_checkpoint is not None:
                raise UsageError("--from-checkpoint needs --method finetune or feature-extraction")
            if self.layers is not None:
                raise UsageError(
                    f"--layers {self.layers} needs --method finetune or feature-extraction")
            method, level, checkpoint = "baseline", "0", None
        else:
            if self.from_checkpoint is None:
                raise UsageError(f"--method {self.method} needs --from-checkpoint PATH")
            if self.layers is None:
                raise UsageError(f"--method {self.method} needs --layers (1, 2, 3, 4 or 4+2fc)")
            method, level = _METHOD_FLAGS[self.method], self.layers
            checkpoint = str(self.from_checkpoint)
        settings = {**self.hyperparameters, "episodes": self.episodes}
        given = [name for name, value in settings.items() if value != _CONFIG[name].default]
        case, case_spec = encounters.config_case(case_files.case_argument(self.case))
        return DQNConfig(case=case, case_spec=case_spec, method=method, level=level,
                         seed=self.seed, checkpoint=checkpoint,
                         base_config_hash=self.base_config_hash,
                         **readings.apply(self.reading, settings, keep=given))


@dataclass(frozen=True, kw_only=True)
class EvaluateArgs:
    """Roll out a trained network's greedy policy and store its paths and outcomes (a JSON
    file)."""

    model: Path = option(REQUIRED, "a run's model.pt (format shipcolav-qnet-v1)", metavar="PATH")
    case: str = option(REQUIRED, "a built-in case (python -m shipcolav cases) or a case file "
                       "FILE.toml (docs/guide/cases.md)", parse=_case, metavar="CASE")
    episodes: int = option(REQUIRED, "number of greedy episodes", parse=positive_int,
                           metavar="K")
    seed: int = option(0, "seed of the first reset", parse=non_negative_int)
    reading: str = option(readings.REFERENCE, "the reading whose simulator the episodes run in "
                          "(shipcolav.readings)", parse=_reading, metavar="NAME")
    out: Path = option(REQUIRED, "JSON file to write (atomically)", metavar="FILE")


@dataclass(frozen=True, kw_only=True)
class WatchArgs:
    """Play one episode, every simulation step, in the gameplay window with an overlay (time,
    decision, action, reward terms, encounters): from a network's greedy policy, or from a stored
    rollout (a run's greedy.json, replayed through the environment and checked against its stored
    return). Keys: space pauses, the right arrow steps one simulation step, q quits."""

    model: Path | None = option(None, "a run's model.pt: play its greedy policy", metavar="PATH",
                                one_of="source", one_required=True)
    rollout: Path | None = option(None, "a run's greedy.json: replay it (no weights needed)",
                                  metavar="PATH", one_of="source")
    case: str | None = option(None, "a built-in case or a case file FILE.toml; default: the one "
                              "the model or the run was trained in", parse=_case, metavar="CASE")
    reading: str | None = option(None, "the reading whose simulator plays the episode "
                                 "(shipcolav.readings); default: the one the model or the "
                                 "run was trained in", parse=_reading, metavar="NAME")
    fps: float = option(10.0, "simulation steps (20 s each) per second (default: 10)",
                        parse=options.positive_float)
    save: Path | None = option(None, "write the episode to FILE (.gif or .mp4) instead of "
                               "opening a window", metavar="FILE")
    no_progress: bool = switch("no progress bar while saving")


COMMANDS: dict[str, tuple[type | None, str]] = {
    "train": (TrainArgs, "train one run (baseline, or a transfer from a base checkpoint)"),
    "evaluate": (EvaluateArgs, "roll out a trained network's greedy policy and store paths and "
                 "outcomes"),
    "watch": (WatchArgs, "play one episode in the gameplay window (Fig. 5), or save it as "
              "GIF/MP4"),
    "constants": (None, "print the table of every model constant (Markdown)"),
    "cases": (None, "list the built-in cases (the paper's five, Imazu's 22), one a line; a case "
              "of one's own is a TOML file (docs/guide/cases.md)"),
    "verify": (verify.VerifyArgs, "retrain stored runs from their config.json and compare them "
               "byte for byte"),
    "grid": (grid_command.GridArgs, "run the whole study (see python -m shipcolav grid --help)"),
    **similarity_study.COMMANDS}
"""Every command: its options (None: it takes none) and its line of ``--help``."""

SUBCOMMANDS: dict[str, dict[str, tuple[type, str]]] = {
    "cases": {"generate": (generated_set.GenerateArgs, "write N generated encounter situations "
                           "(case files with their checks, a table and a figure) from a seed")},
    **similarity_study.SUBCOMMANDS}
"""Commands that also take a subcommand (``cases generate``): its options and its line of help;
it runs as ``_RUNS["cases generate"]``."""


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m shipcolav`` argument parser, built from ``COMMANDS``."""
    parser = argparse.ArgumentParser(
        prog="python -m shipcolav",
        description="Transfer RL for ship collision avoidance (Wang & Jin 2024), replicated.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (declared, help) in COMMANDS.items():
        command = sub.add_parser(name, help=help, description=declared and declared.__doc__)
        if declared is not None:
            options.add_options(command, declared)
        if name in SUBCOMMANDS:
            subcommands = command.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND")
            for sub_name, (sub_declared, sub_help) in SUBCOMMANDS[name].items():
                options.add_options(subcommands.add_parser(
                    sub_name, help=sub_help, description=sub_declared.__doc__), sub_declared)
    return parser


def parse(argv: list[str], parser: argparse.ArgumentParser | None = None) -> tuple[str, Any]:
    """The command ``argv`` names and its options, as the command's dataclass (None for a
    command without options); argparse exits with status 2 on a bad flag."""
    namespace = (parser or build_parser()).parse_args(argv)
    subcommand = getattr(namespace, f"{namespace.command}_command", None)
    if subcommand is not None:
        return (f"{namespace.command} {subcommand}", options.read_options(
            SUBCOMMANDS[namespace.command][subcommand][0], namespace))
    declared = COMMANDS[namespace.command][0]
    return namespace.command, None if declared is None else options.read_options(declared,
                                                                                 namespace)


def _check_out_dir(path: Path) -> None:
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"--out {path}: {parent} is not a directory")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise UsageError(f"--out {path}: {parent} is not writable")
            return


def _train(args: TrainArgs) -> int:
    cfg = args.config()
    _check_out_dir(args.out)
    import torch

    from shipcolav.agent.dqn import train

    torch.set_num_threads(1)
    print(train(cfg, args.out, progress=not args.no_progress))
    return 0


def _evaluate(args: EvaluateArgs) -> int:
    import torch

    from shipcolav.agent.checkpoint import load_checkpoint
    from shipcolav.agent.evaluate import evaluate
    from shipcolav.runs.atomic import write_json

    torch.set_num_threads(1)
    load_checkpoint(args.model)
    if args.out.is_dir():
        raise UsageError(f"--out {args.out} is a directory, expected a file name")
    _check_out_dir(args.out.parent)
    from shipcolav.cases import case_files

    summary = evaluate(args.model, case_files.case_argument(args.case), args.episodes, args.seed,
                       reading=args.reading)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, summary)
    print(f"{args.out}: {summary['outcomes']}")
    return 0


def _constants(_: None) -> int:
    from shipcolav.sim.config import constants_table

    print(constants_table())
    return 0


def _cases(_: None) -> int:
    print(_cases_listing())
    return 0


def _greedy_policy(model: Path) -> tuple[Any, dict[str, Any]]:
    """The greedy policy of a checkpoint, as ``shipcolav.agent.evaluate`` runs it, and the
    configuration it was trained with."""
    import torch

    from shipcolav.agent.evaluate import greedy_policy, load_q_network

    torch.set_num_threads(1)
    q_network, checkpoint = load_q_network(model)
    return greedy_policy(q_network), checkpoint["config"]


def _watch(args: WatchArgs) -> int:
    from shipcolav import readings
    from shipcolav.cases import case_files
    from shipcolav.report import watch
    from shipcolav.runs import stored_rollout
    from shipcolav.sim import rollout
    from shipcolav.sim.encounters import CaseSpec, resolve
    from shipcolav.sim.env import ShipEnv

    if args.save is not None:
        if args.save.suffix.lower() not in watch.FORMATS:
            raise UsageError(f"--save {args.save}: write a .gif or an .mp4")
        if args.save.is_dir():
            raise UsageError(f"--save {args.save} is a directory, expected a file name")
        _check_out_dir(args.save.parent)
    if args.model is not None:
        policy, trained = _greedy_policy(args.model)
        case = (case_files.case_argument(args.case) if args.case is not None
                else trained.get("case", cases.BASE_CASE))
        if args.case is None and trained.get("case_spec") is not None:  # a case file's run
            case = CaseSpec.from_json(trained["case_spec"], f"{args.model}'s case_spec")
        reading = args.reading or trained.get("reading", "reference")
        moments = list(rollout.play(ShipEnv(case, **readings.env_kwargs(reading)), policy))
        source, label = args.model, f"greedy policy of {args.model}"
        check = "greedy policy"
    else:
        stored = stored_rollout.read_rollout(args.rollout, args.case, args.reading)
        moments = stored_rollout.replay(stored)
        case, reading = stored.case, stored.reading
        source, label = args.rollout, f"replay of {args.rollout}"
        check = "replayed: the stored outcome and return, reproduced"
    scenario = resolve(case)
    case = scenario.name
    last = moments[-1]
    plural = "" if last.decision == 1 else "s"
    where = case if reading == "reference" else f"{case} (reading {reading})"
    print(f"{source} in {where}: {last.outcome}, return {last.reward:.1f}, {last.decision} "
          f"decision{plural}, {last.step} simulation steps ({check})")
    if reading != "reference":
        label = f"{label} (reading {reading})"
    make_frame = watch.FrameMaker(scenario, label)
    if args.save is not None:
        count = watch.save(moments, make_frame, args.save, fps=args.fps,
                           progress=not args.no_progress, total=len(moments))
        width, height = make_frame.size
        print(f"wrote {args.save}: {count} frames of {width} x {height} px at {args.fps:g} fps, "
              f"{args.save.stat().st_size / 1024:.0f} KiB")
        return 0
    import pygame

    try:
        watch.show(moments, make_frame, fps=args.fps, title=f"shipcolav watch: {case}")
    except pygame.error as exc:
        raise UsageError(f"cannot open the gameplay window ({exc}); on a machine without a "
                         "display, use --save FILE.gif") from None
    return 0


def _cases_listing() -> str:
    """``python -m shipcolav cases``: per built-in case its name, Gymnasium id, target ships and
    description, one line each."""
    import shipcolav
    from shipcolav.sim import encounters

    ids = {**shipcolav.ENV_IDS, **shipcolav.IMAZU_ENV_IDS}
    lines = []
    for name in encounters.builtin_names():
        case = encounters.builtin_case(name)
        n = len(case.target_ships)
        lines.append(f"{name:<9} {ids[name]:<24} {n} target ship{'' if n == 1 else 's'}  "
                     f"{case.description}")
    return "\n".join(lines)


_RUNS = {"train": _train, "evaluate": _evaluate, "watch": _watch, "constants": _constants,
         "cases": _cases, "verify": verify.run, "grid": grid_command.run,
         "cases generate": generated_set.run, **similarity_study.RUNS}
"""What each command does with its options."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m shipcolav``; returns the exit status."""
    parser = build_parser()
    command, args = parse(sys.argv[1:] if argv is None else list(argv), parser)
    try:
        return _RUNS[command](args)
    except options.OptionError as exc:  # in argparse's words, after the command's usage
        commands = next(action for action in parser._actions if action.dest == "command")
        commands.choices[command].error(str(exc))
    # CheckpointError, IncompleteRunError and UsageError are ValueErrors; OSError: a disk that
    # fills up or a file that cannot be written while the command runs.
    except (ValueError, OSError) as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"error: {message}", file=sys.stderr)
        return 2
    raise AssertionError("argparse's error() exits")
