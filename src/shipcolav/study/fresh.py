"""The study from scratch (``bash run_all.sh --fresh DIR``): every stored results root of the
paper profile retrained into DIR with the command that made it, so that ``verify --against DIR``
can compare every stored run.

``plan`` lists one step per stored root, in the order their inputs need: the reference grid (its
own base network, ``DIR/base/model.pt``, not the committed one), each reading's grid (a reading
whose base is the reference's transfers from ``DIR/base``; the others train their own base), each
reading's 30-seed lines (``DIR/readings/NAME/extra_seeds``, the lines and seeds its stored
``extra_seeds.json`` records), the bf16 base runs (``DIR/bf16_base``), and the Imazu study and
its CPU check (``python -m shipcolav study similarity``, from the retrained bf16 reading's base
network). A step whose stored root is not in the clone is left out; a bf16 step on a CPU without
bf16 is skipped in one line (its stored runs then go unmatched in the comparison).

    python -m shipcolav.study.fresh --out DIR [--jobs N] [--dry-run]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from shipcolav import paths, readings
from shipcolav.sim import imazu


@dataclass(frozen=True)
class Step:
    """One retraining: the results root it rebuilds (relative to ``data/``) and the
    ``python -m shipcolav`` arguments that rebuild it."""

    root: str
    argv: tuple[str, ...]
    bf16: bool = False

    def line(self) -> str:
        return f"{self.root or '.'}: python -m shipcolav {' '.join(self.argv)}"


def _seed_range(seeds: list[int]) -> str:
    """FIRST-LAST of a contiguous list of seeds (a ValueError otherwise)."""
    if seeds != list(range(seeds[0], seeds[-1] + 1)):
        raise ValueError(f"the stored extra seeds {seeds} are not contiguous")
    return f"{seeds[0]}-{seeds[-1]}"


def plan(out: Path, data: Path = paths.PAPER_DATA, jobs: int | None = None) -> list[Step]:
    """Every step that rebuilds a stored results root of ``data`` into ``out`` (module
    docstring), in order."""
    job = () if jobs is None else ("--jobs", str(jobs))
    fresh_base = str(out / "base" / "model.pt")
    steps = [Step("", ("grid", "--profile", "paper", "--out", str(out), "--base", fresh_base,
                       *job))]
    for name in readings.names():
        root = readings.results_root(name, data)
        if name == readings.REFERENCE or not (root / "runs").is_dir():
            continue
        reading = readings.get_reading(name)
        base = ("--base", fresh_base) if reading.base == "reference" else ()
        in_bf16 = readings.apply(name, {}).get("precision") == "bf16"
        rel = f"readings/{name}"
        steps.append(Step(rel, ("grid", "--profile", "paper", "--reading", name, "--out",
                                str(out / rel), *base, *job), in_bf16))
        extra = root / "extra_seeds" / "extra_seeds.json"
        if extra.is_file():
            record = json.loads(extra.read_text(encoding="utf-8"))
            steps.append(Step(f"{rel}/extra_seeds", (
                "grid", "--profile", "paper", "--reading", name, "--out", str(out / rel),
                "--seeds", _seed_range(record["seeds"]), "--lines", *record["lines"], *job),
                in_bf16))
    if (data / "bf16_base" / "runs").is_dir():
        steps.append(Step("bf16_base", ("grid", "--profile", "paper", "--cases", "base",
                                        "--precision", "bf16", "--out", str(out / "bf16_base"),
                                        *job), True))
    bf16_base = str(out / "readings" / "bf16" / "base" / "model.pt")
    for rel, cases in (("imazu", tuple(imazu.CASES)), ("imazu/cpu_check", ("imazu-01",))):
        if (data / rel / "runs").is_dir():
            steps.append(Step(rel, ("study", "similarity", "--cases", *cases, "--seeds", "1-5",
                                    "--precision", "bf16", "--base", bf16_base, "--out",
                                    str(out / rel), *job), True))
    return steps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="the new results root")
    parser.add_argument("--jobs", type=int, default=None, help="runs at once")
    parser.add_argument("--dry-run", action="store_true", help="print the steps only")
    args = parser.parse_args(argv)
    from shipcolav.agent.bf16 import bf16_unavailable

    steps = plan(args.out.resolve(), jobs=args.jobs)
    if args.dry_run:
        for step in steps:
            print(step.line())
        return 0
    status, no_bf16 = 0, bf16_unavailable()
    for step in steps:
        if step.bf16 and no_bf16 is not None:
            print(f"== skipped {step.root}: its runs are bf16, and {no_bf16}", flush=True)
            continue
        print(f"== retraining {step.root or 'the reference grid'} into "
              f"{args.out / step.root}", flush=True)
        done = subprocess.run([sys.executable, "-m", "shipcolav", *step.argv], check=False)
        status = max(status, done.returncode)
    return status


if __name__ == "__main__":
    sys.exit(main())
