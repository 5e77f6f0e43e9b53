"""Check us, do not trust us: stored runs retrained and compared byte for byte.

``python -m shipcolav verify`` retrains a random sample of the stored runs (numpy
``default_rng(--seed)`` over every complete run of ``data/runs/``, ``data/readings/*/runs/``
and ``data/imazu/runs/`` (the Imazu study), the base runs and every reading included;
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
  run was made on the project's Intel Xeon with AMX-BF16 (docs/decisions.md#the-machines: the
  bf16 readings came after the move from the AMD EPYC), so such a run needs AMX-BF16 here: oneDNN's
  AVX512-BF16 kernels sum in another order and round otherwise. A run that records its CPU needs
  the bf16 instructions that CPU had (AMX-BF16, else AVX512-BF16);
* an fp32 run made on another CPU, where this CPU's fp32 kernels do not repeat the committed runs
  either: where it has its own golden replay (``shipcolav.study.golden``; an AMD EPYC of family
  26). Elsewhere fp32 runs are retrained on any CPU, and a difference is reported as one;
* a transfer run whose base checkpoint is not here. The checkpoint is named relative to the
  run's results root (``stored_paths.relative_path``) with its sha256
  (``results.CHECKPOINT_SHA256``); a base run committed without its model.pt (the ``per-seed``
  reading's) is retrained first, and its network must have that sha256 (else the transfer run
  differs).

Exit status: 0 when every run is the same, 1 when any differs, 3 when none differs but some could
not be repeated here, 2 for bad input (one ``error:`` line).
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.design import readings
from shipcolav.design.options import non_negative_int, option, positive_int, switch
from shipcolav.runs import provenance, results, stored_paths
from shipcolav.study import golden, imazu_study

SAME, DIFFERS, CANNOT = "same", "differs", "cannot repeat here"
LIBRARIES = ("torch", "numpy", "gymnasium", "pygame")
"""The libraries whose versions must be the run's (config.json's ``versions``)."""

BF16_FLAGS = provenance.BF16_INSTRUCTIONS
ASSUMED_BF16_FLAG = "amx_bf16"
"""The bf16 instructions of a stored bf16 run that records no CPU (module docstring)."""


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


def stored_runs(data: Path, reading: str | None = None) -> list[Path]:
    """Every complete run (result.json present) under ``data/runs``, ``data/readings/*/runs``,
    ``data/imazu/runs`` and ``data/imazu/cpu_check/runs`` (``reading``: that reading's only,
    ``reference`` = ``data/runs``), sorted by name."""
    if reading is None:
        imazu = data / imazu_study.OUT.name
        roots = [data, *sorted(p.parent for p in (data / "readings").glob("*/runs")),
                 imazu, imazu / "cpu_check"]
    else:
        roots = [readings.results_root(reading, data)]
    return sorted(p.parent for root in roots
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


def repeat_obstacle(record: dict[str, Any], flags: set[str], fp32_repeats: bool = True
                    ) -> str | None:
    """Why the run of config.json ``record`` cannot repeat bit for bit here; None if it can.
    ``fp32_repeats`` False: this CPU's fp32 kernels do not repeat the committed runs (it has its
    own golden replay, ``golden.recorded``), so an fp32 run made on another CPU cannot either."""
    from importlib import metadata

    for lib in LIBRARIES:
        made = (record.get("versions") or {}).get(lib)
        try:
            here = metadata.version(lib)
        except metadata.PackageNotFoundError:
            here = None
        if made is not None and made != here:
            return f"trained with {lib} {made}, this is {lib} {here}"
    cpu = record.get("cpu")
    if record["config"].get("precision", "fp32") != "bf16":
        if fp32_repeats or cpu == provenance.cpu_info():
            return None
        return (f"fp32 run made on {provenance.cpu_label(cpu)}; this CPU's fp32 kernels sum "
                "otherwise than the committed runs' (its own golden replay is in "
                f"{golden.FILE.name})")
    if cpu is None:
        needed, source = ASSUMED_BF16_FLAG, "made on the project's AMX-BF16 Xeon (not recorded)"
    else:
        needed = provenance.bf16_kernels(cpu) or ASSUMED_BF16_FLAG
        source = f"made on {cpu.get('model') or 'a CPU'} with {BF16_FLAGS[needed]}"
    if needed in flags:
        return None
    has = [BF16_FLAGS[f] for f in BF16_FLAGS if f in flags]
    return (f"bf16 run {source} needs {BF16_FLAGS[needed]}; this CPU has "
            + (f"{' and '.join(has)} only (other kernels, other rounding)" if has else
               "neither AMX-BF16 nor AVX512-BF16"))


class Retrainer:
    """Retrains stored runs into ``work`` (a temporary folder), base runs a transfer needs once."""

    def __init__(self, work: Path, flags: set[str]) -> None:
        self.work = work
        self.flags = flags
        self.fp32_repeats = golden.recorded("fp32") is None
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

        record = json.loads((stored / results.CONFIG_FILE).read_text(encoding="utf-8"))
        obstacle = repeat_obstacle(record, self.flags, self.fp32_repeats)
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
    same; 1: any differs; 3: none differs, some cannot repeat here."""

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
    return exit_status(outcomes)
