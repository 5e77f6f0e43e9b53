"""Check us, do not trust us: stored runs retrained and compared byte for byte.

``python -m shipcolav verify`` retrains a random sample of the stored runs (numpy
``default_rng(--seed)`` over every complete run of every results root, ``RESULTS_ROOTS``:
``data/runs/``, ``data/readings/*/runs/``, the 30-seed lines' ``data/readings/*/extra_seeds/runs``,
``data/bf16_base/runs``, the Imazu study's ``data/imazu/runs/`` and its CPU check's, the population
study's ``data/population/runs/`` and its other CPU kinds' check runs; the base runs
and every reading included; a root's ``base/`` is a copy of its base seed 0 and is not drawn twice;
``--reading`` keeps one reading's) from their config.json, in a
temporary folder, never over the stored run, and compares curve.csv and the greedy episode
(greedy.json, made as the grid makes it: ``grid.write_greedy``) byte for byte with the stored
ones. One line per run: ``same``, ``differs (first differing episode K)`` (or ``differs
(greedy.json)``) or ``cannot repeat here: <reason>``; then ``N of M the same``. With ``--against
DIR`` nothing is retrained: the complete runs of another results root (a retrain of the study
from scratch, ``bash run_all.sh --fresh DIR``) are compared with the stored runs of the same name.

What cannot repeat bit for bit on this machine is named with the reason and is not a pass:

* a library version other than the one the run's config.json records (torch, numpy, gymnasium,
  pygame: their kernels and the renderer make the bits);
* a bf16 run on a CPU without the bf16 kernels it was made with. The runs stored before this check
  existed record no CPU (config.json's ``cpu``, ``provenance.cpu_info``, since). Every stored bf16
  run was made on the project's Intel Xeon with AMX-BF16 (docs/guide/decisions.md#the-machines: the
  bf16 readings came after the move from the AMD EPYC), so such a run needs AMX-BF16 here: oneDNN's
  AVX512-BF16 kernels sum in another order and round otherwise. A run that records its CPU needs
  the bf16 instructions that CPU had (AMX-BF16, else AVX512-BF16);
* an fp32 run made on another CPU kind, unless this CPU's fp32 kernels are known to repeat the
  committed runs (``fp32_repeats_here``): it has no golden replay of its own
  (``shipcolav.study.golden``; an AMD EPYC of family 26 has) and is the Intel Xeon with AMX-BF16
  on which they repeat. A CPU of any other kind (an AVX2-only EPYC, say) is not known to repeat
  them, so such a run is not retrained to be called "differs". A run that records the machine
  kind it was made on (config.json's ``machine``, ``provenance.machine_kind``) repeats where this
  machine is of that kind;
* a transfer run whose base checkpoint is not here. The checkpoint is named relative to the
  run's results root (``stored_paths.relative_path``) with its sha256
  (``results.CHECKPOINT_SHA256``); a base run committed without its model.pt (the ``per-seed``
  reading's) is retrained first, and its network must have that sha256 (else the transfer run
  differs).

With ``--against DIR``, a run whose config.json records another machine kind than the stored
run of its name records is "cannot repeat here: made on <kind>, stored on <kind>"; a run either
side without a ``machine`` record is of unknown kind and compared byte for byte.

Where no run of the sample can repeat here, a last line says so and names the checks that answer
on any CPU: ``--lines N`` (``shipcolav.study.verify_lines``: N lines' seeds retrained and
compared by distribution) and ``--claim ID`` (``shipcolav.study.verify_claim``: the runs one
claim reads retrained, and its verdict recomputed).

Exit status: 0 when every run is the same, 1 when any differs, 3 when none differs but some could
not be repeated here, 2 for bad input (one ``error:`` line). ``--lines`` and ``--claim`` give their
own (their modules' docstrings).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths, readings
from shipcolav.options import non_negative_int, option, positive_int, switch
from shipcolav.runs import provenance, results, stored_paths
from shipcolav.study.repeatable import (  # noqa: F401 (verify.repeat_obstacle and the rest)
    ASSUMED_BF16_FLAG,
    BF16_FLAGS,
    LIBRARIES,
    _record,
    fp32_repeats_here,
    machine_label,
    repeat_obstacle,
)

SAME, DIFFERS, CANNOT = "same", "differs", "cannot repeat here"


class CannotRepeat(Exception):
    """A run this machine cannot retrain bit for bit; the message says why."""


class Differs(Exception):
    """A run that differs before its training starts: its configuration hash, or its base
    network; the message says which."""


@dataclass(frozen=True)
class Outcome:
    """What one run's check found: ``status`` (SAME, DIFFERS or CANNOT) and its detail."""

    label: str
    status: str
    detail: str = ""

    def line(self) -> str:
        if self.status == CANNOT:
            return f"{self.label}: {CANNOT}: {self.detail}"
        return f"{self.label}: {self.status}" + (f" ({self.detail})" if self.detail else "")


def cpu_flags() -> set[str]:
    """The instruction-set flags of this machine's CPU that ``provenance.cpu_info`` records."""
    return set(provenance.cpu_info()["flags"])


RESULTS_ROOTS = ("", "readings/*", "readings/*/extra_seeds", "bf16_base", "imazu",
                 "imazu/cpu_check", "population", "population/other_kinds/*")
"""The results roots under ``data/`` (globs; "" is ``data/`` itself, the reference) whose
``runs/`` verify draws from."""


def results_roots(data: Path, reading: str | None = None) -> list[Path]:
    """The results roots of ``RESULTS_ROOTS`` under ``data`` that hold a ``runs/`` folder
    (``reading``: that reading's own, with its extra seeds; ``reference``: ``data/`` alone)."""
    if reading is None:
        patterns = RESULTS_ROOTS
    elif reading == readings.REFERENCE:
        patterns = ("",)
    else:
        own = readings.results_root(reading, Path()).as_posix()
        patterns = (own, f"{own}/extra_seeds")
    found = [data] if "" in patterns and (data / "runs").is_dir() else []
    found += sorted(p.parent for pattern in patterns if pattern
                    for p in data.glob(f"{pattern}/runs") if p.is_dir())
    return found


def stored_runs(data: Path, reading: str | None = None) -> list[Path]:
    """Every complete run (result.json present) under the ``runs/`` of ``results_roots`` (the
    reference, every reading and its extra seeds, ``bf16_base``, the Imazu study and its CPU
    check; ``reading``: that reading's only, ``reference`` = ``data/runs``), sorted by name."""
    return sorted(p.parent for root in results_roots(data, reading)
                  for p in (root / "runs").glob(f"*/*/layers=*/seed=*/{results.RESULT_FILE}"))


def _label(run: Path, data: Path) -> str:
    return run.relative_to(data).as_posix()


def curve_difference(stored: bytes, new: bytes) -> str | None:
    """Where two curve.csv texts first differ ("first differing episode K", the row of episode
    K; "curve.csv header"); None when they are the same bytes."""
    if stored == new:
        return None
    old_lines, new_lines = stored.split(b"\n"), new.split(b"\n")
    for i in range(max(len(old_lines), len(new_lines))):
        if old_lines[i:i + 1] != new_lines[i:i + 1]:
            return "curve.csv header" if i == 0 else f"first differing episode {i - 1}"
    return "curve.csv"  # unreachable: different bytes differ in some line


def compare(stored: Path, new: Path, label: str) -> Outcome:
    """The check of ``new`` (a run directory) against the stored run ``stored``: curve.csv, then
    greedy.json, byte for byte."""
    where = curve_difference((stored / results.CURVE_FILE).read_bytes(),
                             (new / results.CURVE_FILE).read_bytes())
    if where is not None:
        return Outcome(label, DIFFERS, where)
    if (stored / results.GREEDY_FILE).is_file():
        if (stored / results.GREEDY_FILE).read_bytes() != (new / results.GREEDY_FILE).read_bytes():
            return Outcome(label, DIFFERS, "greedy.json")
        return Outcome(label, SAME)
    return Outcome(label, SAME, "curve.csv; no greedy.json is stored")


class Retrainer:
    """Retrains stored runs into ``work`` (a temporary folder), base runs a transfer needs once."""

    def __init__(self, work: Path, flags: set[str], bitwise: bool = True) -> None:
        """``bitwise`` False (the checks by distribution): retrain whatever this CPU can train,
        whether or not it can repeat the run bit for bit, and write no greedy.json."""
        self.work = work
        self.flags = flags
        self.bitwise = bitwise
        self.fp32_repeats = fp32_repeats_here(flags)
        self._bases: dict[Path, Path] = {}

    def checkpoint(self, stored: Path, record: dict[str, Any]) -> str:
        """The base checkpoint a stored transfer run names, as a file here (module docstring)."""
        root = stored_paths.results_root_of(stored)
        path = stored_paths.resolve_path(record["config"]["checkpoint"], root)
        sha = record.get(results.CHECKPOINT_SHA256)
        if path.is_file():
            if sha is not None and results.file_sha256(path) != sha:
                raise CannotRepeat(f"its base checkpoint {_shown(path)} is not the one it names "
                                   f"(sha256 {sha[:12]}...)")
            return str(path)
        base = path.parent
        if path.name != results.MODEL_FILE or not (base / results.RESULT_FILE).is_file():
            raise CannotRepeat(f"its base checkpoint {_shown(path)} is not here")
        if base not in self._bases:  # a stored base run without its model.pt: retrain it
            self._bases[base] = self.retrain(base)
        model = self._bases[base] / results.MODEL_FILE
        if sha is not None and results.file_sha256(model) != sha:
            raise Differs(f"its base run {_shown(base)}, retrained, gives another model.pt")
        return str(model)

    def retrain(self, stored: Path) -> Path:
        """Retrain the stored run ``stored`` from its config.json; the new run's directory."""
        from shipcolav.agent import dqn
        from shipcolav.runs.run_config import DQNConfig, config_hash
        from shipcolav.study import grid

        record = _record(stored)
        obstacle = repeat_obstacle(record, self.flags, self.fp32_repeats) if self.bitwise else None
        if obstacle is not None:
            raise CannotRepeat(obstacle)
        config = dict(record["config"])
        if config.get("checkpoint") is not None:
            config["checkpoint"] = self.checkpoint(stored, record)
        try:
            cfg = DQNConfig.from_dict(config)
        except (TypeError, ValueError) as exc:
            raise CannotRepeat(f"this version cannot read its configuration ({exc})") from None
        if config_hash(cfg) != record["config_hash"]:
            raise Differs(f"configuration hash {config_hash(cfg)} under this code, "
                          f"{record['config_hash']} stored")
        out = self.work / str(len(list(self.work.iterdir())))
        run = dqn.train(cfg, out, progress=False)
        if self.bitwise:
            grid.write_greedy(run, cfg.case)
        return run


def _shown(path: Path) -> str:
    try:
        return path.relative_to(paths.REPO_ROOT).as_posix()
    except ValueError:
        return str(path)


def check_retrained(stored: Path, data: Path, retrainer: Retrainer) -> Outcome:
    """Retrain ``stored`` and compare it (``compare``); a run that cannot repeat says why."""
    label = _label(stored, data)
    try:
        new = retrainer.retrain(stored)
    except CannotRepeat as exc:
        return Outcome(label, CANNOT, str(exc))
    except Differs as exc:
        return Outcome(label, DIFFERS, str(exc))
    return compare(stored, new, label)


def check_against(run: Path, against: Path, data: Path) -> Outcome:
    """Compare ``run`` (a run of the results root ``against``) with the stored run of its name."""
    label = _label(run, against)
    stored = data / label
    if not (stored / results.RESULT_FILE).is_file():
        return Outcome(label, CANNOT, f"no stored run of that name under {_shown(data)}")
    made, kept = _record(run).get("machine"), _record(stored).get("machine")
    if made is not None and kept is not None and made != kept:
        return Outcome(label, CANNOT, f"made on {machine_label(made)}, stored on "
                                      f"{machine_label(kept)}")
    return compare(stored, run, label)


def summary(outcomes: list[Outcome]) -> str:
    """``N of M the same`` with the counts of the others."""
    count = {s: sum(o.status == s for o in outcomes) for s in (SAME, DIFFERS, CANNOT)}
    return (f"{count[SAME]} of {len(outcomes)} the same; {count[DIFFERS]} differ; "
            f"{count[CANNOT]} cannot repeat here")


def exit_status(outcomes: list[Outcome]) -> int:
    """0 all the same, 1 any differs, 3 none differs but some could not be repeated here."""
    if any(o.status == DIFFERS for o in outcomes):
        return 1
    return 3 if any(o.status == CANNOT for o in outcomes) else 0


def choose(runs: list[Path], sample: int | None, seed: int) -> list[Path]:
    """``sample`` of ``runs`` drawn by ``numpy.random.default_rng(seed)`` without replacement,
    in their sorted order; every run when ``sample`` is None."""
    if sample is None or sample >= len(runs):
        return list(runs)
    picked = np.random.default_rng(seed).choice(len(runs), size=sample, replace=False)
    return [runs[i] for i in sorted(int(i) for i in picked)]


@dataclass(frozen=True, kw_only=True)
class VerifyArgs:
    """Retrain a random sample of the stored runs (base runs and every reading included) in a
    temporary folder and compare curve.csv and greedy.json byte for byte with the stored ones: one
    line per run (same / differs / cannot repeat here), then a summary. Exit status 0: all the
    same; 1: any differs; 3: none differs, some cannot repeat here. On a CPU that cannot repeat
    them, --lines N and --claim ID check by distribution: exit status 0 unless a line differs
    (--lines) or the claim's verdict changes (--claim)."""

    sample: int | None = option(None, "retrain N runs drawn at random (default: 5; with "
                                "--against: all)", parse=positive_int, metavar="N",
                                one_of="how many")
    all: bool = switch("every stored run (days: 2,400 runs of 25-450 s each on one core)",
                       one_of="how many")
    seed: int = option(0, "seed of numpy.random.default_rng drawing the sample (default: 0)",
                       parse=non_negative_int, metavar="S")
    reading: str | None = option(None, "only this reading's runs (reference: data/runs; "
                                 "default: every reading's and the reference's)", metavar="NAME")
    data: Path = option(paths.PAPER_DATA, "the stored results root (default: the repository's "
                        "data/)", metavar="DIR")
    against: Path | None = option(None, "retrain nothing: compare the runs of results root DIR "
                                  "with the stored runs of the same name", metavar="DIR")
    lines: int | None = option(None, "check by distribution on any CPU: retrain every seed of N "
                               "lines drawn at random that this CPU can train, and test them "
                               "against the stored seeds (shipcolav.study.verify_lines)",
                               parse=positive_int, metavar="N", one_of="how many")
    claim: str | None = option(None, "retrain the runs claim ID reads (claims version 2, as "
                               "5.1.1-c) and recompute its verdict beside the stored one",
                               metavar="ID", one_of="how many")
    jobs: int | None = option(None, "runs trained at once by --lines and --claim (default: the "
                              "number of cores)", parse=positive_int, metavar="J")
    long: bool = switch("let --claim or --lines run when projected beyond an hour")


def _runs_of(root: Path, reading: str | None, flag: str) -> list[Path]:
    if not root.is_dir():
        raise ValueError(f"{flag} {root} is not a directory")
    runs = stored_runs(root, reading)
    if not runs:
        where = ("" if reading is None else f"{readings.results_root(reading, Path()).as_posix()}/")
        raise ValueError(f"{flag} {root} holds no complete run (no {where}runs/.../result.json)")
    return runs


def run(args: VerifyArgs) -> int:
    """``python -m shipcolav verify``: check, print a line per run and the summary; the exit
    status of ``exit_status``. Bad input raises ValueError (the CLI prints it, exit 2)."""
    if args.reading is not None:
        readings.get_reading(args.reading)  # a ValueError naming the known ones
    if (args.lines is not None or args.claim is not None) and args.against is not None:
        raise ValueError("--lines and --claim retrain here; --against retrains nothing")
    if args.lines is not None:
        from shipcolav.study import verify_lines
        return verify_lines.run(args)
    if args.claim is not None:
        from shipcolav.study import verify_claim
        return verify_claim.run(args)
    stored = _runs_of(args.data, args.reading, "--data")
    sample = None if args.all else args.sample
    outcomes: list[Outcome] = []
    took = ""
    if args.against is not None:
        chosen = choose(_runs_of(args.against, args.reading, "--against"), sample, args.seed)
        print(f"comparing {len(chosen)} runs of {args.against} with those stored in {args.data}",
              flush=True)
        outcomes = [check_against(r, args.against, args.data) for r in chosen]
        for outcome in outcomes:
            print(outcome.line(), flush=True)
    else:
        chosen = choose(stored, 5 if sample is None and not args.all else sample, args.seed)
        print(f"retraining {len(chosen)} of the {len(stored)} stored runs under {args.data} "
              f"(numpy default_rng({args.seed}))", flush=True)
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="shipcolav-verify-") as work:
            retrainer = Retrainer(Path(work), cpu_flags())
            for run_dir in chosen:
                outcomes.append(check_retrained(run_dir, args.data, retrainer))
                print(outcomes[-1].line(), flush=True)
        took = f" ({time.perf_counter() - start:.0f} s)"
    print(summary(outcomes) + took, flush=True)
    if args.against is None and outcomes and all(o.status == CANNOT for o in outcomes):
        print(f"none of these {len(outcomes)} runs can repeat bit for bit on this CPU "
              f"({machine_label(provenance.machine_kind())}); check by distribution instead: "
              "verify --lines 2 (every seed of 2 lines retrained and tested against the stored "
              "ones) or verify --claim ID (one claim's runs retrained, its verdict recomputed)",
              flush=True)
    return exit_status(outcomes)
