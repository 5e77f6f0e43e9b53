"""``python -m shipcolav grid``: the grid's options, declared once (``GridArgs``, from which the
command line builds the command's parser: ``shipcolav.options``), and the command
(``run``): the grid of ``shipcolav.study.grid.run_grid``, or with ``--seeds`` and ``--lines``
more seeds of a finished grid's lines (``run_extra_seeds``). ``--set FIELD=VALUE`` explores a grid
of other ``DQNConfig`` settings without registering a reading (``parse_settings``), into a scratch
``--out`` only, never into the stored study under data/.
"""

from __future__ import annotations

import dataclasses
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import readings
from shipcolav.options import OptionError, option
from shipcolav.runs.run_config import PRECISIONS, DQNConfig
from shipcolav.sim.cases import TARGET_CASES
from shipcolav.study.grid import reading_profile, run_extra_seeds, run_grid
from shipcolav.study.grid_backend import BACKENDS
from shipcolav.study.grid_plan import (
    PROFILES,
    base_checkpoint,
    base_runs,
    expected_runs,
    make_config,
    parse_line,
    parse_seeds,
)


@dataclass(frozen=True, kw_only=True)
class GridArgs:
    """Run every (case, method, layers, seed) of a profile plus the base runs; complete runs with
    the expected configuration hash are skipped (resumable)."""

    profile: str = option("paper", "paper: 10 seeds, the whole study; quick: minutes; smoke: CI",
                          choices=sorted(PROFILES))
    jobs: int | None = option(None, "runs at once (default: one per CPU core)")
    out: str | None = option(None, "results root (default: data/ for paper, data/quick for "
                             "quick)")
    backend: str = option("loky", "loky: processes on this machine; dask: a distributed cluster",
                          choices=BACKENDS)
    scheduler: str | None = option(None, "dask scheduler address tcp://HOST:PORT (default: a "
                                   "LocalCluster)")
    cases: tuple[str, ...] | None = option(None, "only these cases (base = the base runs only)",
                                           metavar="CASE")
    reading: str = option("reference", "the reading of the paper to run "
                          "(shipcolav.readings; default: reference); its runs go to "
                          "data/readings/NAME, and only the cases it can change are trained",
                          metavar="NAME")
    base: str | None = option(None, "base network to transfer from (default: the committed "
                              "data/base/model.pt, else the grid's own base run of seed 0)")
    precision: str = option("fp32", "every run's DQNConfig.precision: fp32 (the reference) or "
                            "bf16 (needs --out; transfers then start from the grid's own bf16 "
                            "base run unless --base names another)", choices=PRECISIONS)
    seeds: str | None = option(None, "train these seeds beyond the grid's own (e.g. 10-29) of "
                               "the --lines of the finished grid at --out, into OUT/extra_seeds; "
                               "the grid's runs and grid.json are left as they are",
                               metavar="FIRST-LAST")
    lines: tuple[str, ...] | None = option(None, "with --seeds: the lines to extend, e.g. "
                                           "case1:finetune:3 case1:baseline:0",
                                           metavar="CASE:METHOD:LEVEL")
    set: tuple[str, ...] | None = option(None, "explore: set these DQNConfig fields in every run "
                                         "(e.g. learning_rate=0.001 double_dqn=true), each "
                                         "checked as train checks its flag; needs an --out "
                                         "outside data/, the stored study",
                                         metavar="FIELD=VALUE")


GRID_FIELDS = {"case": "--cases", "method": "its configurations", "level": "its configurations",
               "seed": "the profile", "checkpoint": "--base", "base_config_hash": "--base",
               "reading": "--reading", "case_spec": "--cases", "precision": "--precision"}
"""The ``DQNConfig`` fields the grid sets itself, each with what sets it: not for ``--set``."""


def _setting(name: str, text: str) -> Any:
    """``text`` as the value of ``DQNConfig``'s field ``name``, of its type (``none`` for a field
    that may be None, ``true``/``false`` for a switch) and among its choices; a ValueError naming
    both otherwise. Ranges and combinations are ``DQNConfig``'s to check."""
    hint = typing.get_type_hints(DQNConfig)[name]
    kinds = [k for k in typing.get_args(hint) if k is not type(None)] or [hint]
    if len(kinds) < len(typing.get_args(hint)) and text.lower() == "none":
        return None
    kind, words = kinds[0], {bool: "true or false", int: "an integer", float: "a number"}
    try:
        value = ({"true": True, "false": False}[text.lower()] if kind is bool
                 else kind(text) if kind in (int, float) else text)
    except (KeyError, ValueError):
        raise ValueError(f"--set {name}={text}: {name} takes {words[kind]}") from None
    choices = {f.name: f.metadata.get("choices") for f in dataclasses.fields(DQNConfig)}[name]
    if choices is not None and value not in choices:
        raise ValueError(f"--set {name}={text}: {name} is one of {', '.join(choices)}")
    return value


def parse_settings(items: tuple[str, ...]) -> dict[str, Any]:
    """``("learning_rate=0.001", ...)`` -> {field: value} of ``DQNConfig``; a ValueError in one
    line naming the item for text that is not FIELD=VALUE, an unknown field, one given twice, a
    field the grid sets itself (``GRID_FIELDS``) or a value of the wrong type."""
    fields = [f.name for f in dataclasses.fields(DQNConfig)]
    settings: dict[str, Any] = {}
    for item in items:
        name, equals, text = item.partition("=")
        if not equals or not name:
            raise ValueError(f"--set {item!r} is not FIELD=VALUE")
        if name not in fields:
            raise ValueError(f"--set {name}: DQNConfig has no field {name!r} (python -m "
                             "shipcolav train --help lists them)")
        if name in settings:
            raise ValueError(f"--set {name}: given twice")
        if name in GRID_FIELDS:
            raise ValueError(f"--set {name}: the grid sets {name} itself (by {GRID_FIELDS[name]})")
        settings[name] = _setting(name, text)
    return settings


def _settings(args: GridArgs, out: Path) -> dict[str, Any]:
    """The ``--set`` of ``args``, checked: every value as ``DQNConfig`` checks it in a base run
    and a transfer run of the grid, and ``out`` a scratch root, neither data/ nor inside it. A
    ValueError in one line (exit 2) otherwise, before anything is written."""
    from shipcolav import paths

    if not args.set:
        return {}
    settings = parse_settings(args.set)
    if args.out is None:
        raise ValueError(f"--set explores: it needs --out DIR, a scratch root outside "
                         f"{paths.PAPER_DATA} (the stored study)")
    if out.resolve().is_relative_to(paths.PAPER_DATA.resolve()):
        raise ValueError(f"--set explores: --out {args.out} is inside {paths.PAPER_DATA}, the "
                         "stored study; give a scratch root outside it")
    profile = dataclasses.replace(reading_profile(args.profile, args.reading, settings),
                                  precision=args.precision)
    for spec in (base_runs(profile)[0], expected_runs(profile, TARGET_CASES[:1])[0]):
        try:
            make_config(spec, profile, base_checkpoint(out))
        except ValueError as exc:
            raise ValueError(f"--set: {exc}") from None
    return settings


def _checked(args: GridArgs) -> Path:
    """The results root ``args`` write to; an ``OptionError`` for a combination that cannot work
    and a ValueError for an unknown reading, before anything is read or written."""
    from shipcolav import paths

    if (args.seeds is None) != (args.lines is None):
        raise OptionError("--seeds and --lines go together")
    if args.seeds is not None and (args.cases or args.precision != "fp32" or args.set):
        raise OptionError("--seeds extends a grid's lines as the grid configured them: leave out "
                          "--cases, --precision and --set")
    if args.jobs is not None and args.jobs < 1:
        raise OptionError(f"--jobs must be a positive integer, got {args.jobs}")
    readings.get_reading(args.reading)  # a ValueError naming the known ones
    fp32_home = (paths.profile_data(args.profile) if args.reading == readings.REFERENCE
                 else paths.reading_data(args.reading, args.profile))
    if args.precision != "fp32" and (args.out is None or Path(args.out).resolve()
                                     == fp32_home.resolve()):
        raise OptionError(f"--precision {args.precision} needs an --out of its own: {fp32_home} "
                          "holds the fp32 runs, which it would retrain")
    return Path(args.out) if args.out else fp32_home


def run(args: GridArgs) -> int:
    """Run the grid ``args`` describe and print its summary; exit status 1 when a run failed.
    Bad input raises ``OptionError`` or ValueError (the command line prints it, exit 2)."""
    from shipcolav.analysis import power

    out = _checked(args)
    settings = _settings(args, out)
    base = args.base
    if args.precision != "fp32" and base is None:
        base = str(base_checkpoint(out))
    try:
        if args.seeds is not None:
            summary = run_extra_seeds(args.profile, out, [parse_line(x) for x in args.lines],
                                      parse_seeds(args.seeds), args.reading, args.jobs,
                                      args.backend, args.scheduler, base=base)
            out = power.extra_root(out)  # where run_extra_seeds wrote
        else:
            summary = run_grid(args.profile, out, args.jobs, args.backend, args.scheduler,
                               args.cases, base=base, precision=args.precision,
                               reading=args.reading, settings=settings)
    except RuntimeError as exc:  # the grid's runs on disk cannot go on (publish_base, base curves)
        raise ValueError(str(exc)) from None
    counts = summary["counts"]
    print(f"grid {args.profile} -> {out}: {counts['done']} done, {counts['skipped']} skipped, "
          f"{counts['failed']} failed in {summary['wall_seconds']:.0f} s")
    for report in summary["runs"]:
        if "rerun" in report:
            print(f"  rerun {report['run']}: {report['rerun']}", file=sys.stderr)
        if report["status"] == "failed":
            print(f"  FAILED {report['run']}: {report['error']}", file=sys.stderr)
    return 1 if counts["failed"] else 0
