"""The similarity study over Imazu's 22 situations (docs/record/imazu_study.md): its runs,
resumably, as one instance of the study over a case set (``shipcolav.study.cases_study``).

What it runs is registered in docs/record/imazu_study.md (committed before any run): from the
``bf16`` reading's base network (``BASE``, seed 0, bf16), per situation ``imazu-01`` ...
``imazu-22`` the six ``LINES`` for seeds 1-5, at the reference's schedule in bf16: 660 runs into
``data/imazu/`` (``runs/{case}/{method}/layers={L}/seed={S}``, as the grid stores its runs).

Resumable, in parallel, a failure reported (``cases_study.run``); ``python -m shipcolav study
similarity --cases imazu-01 ... imazu-22 --seeds 1-5 --precision bf16 --out data/imazu`` runs the
same 660 runs (``similarity_study``). ``cpu_check`` is the registered CPU check
(docs/record/imazu_study_cpu.md): imazu-01's 30 runs of the registered profile, the same
configurations, into ``data/imazu/cpu_check/`` (its default out), to be trained on another CPU
than the study's first. ``tiny`` is a profile for the tests (two
situations, two lines, one seed, two episodes).

    python -m shipcolav.study.imazu_study --profile registered --jobs 2     # the study (hours)
    python -m shipcolav.study.imazu_study --profile cpu_check --jobs 2      # the CPU check
    python -m shipcolav.study.imazu_study --profile tiny --out /tmp/imazu   # seconds
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.analysis import cases_bootstrap, imazu_similarity
from shipcolav.runs import results
from shipcolav.sim import imazu
from shipcolav.study import cases_study

BASE = paths.PAPER_DATA / "readings" / "bf16" / "base" / results.MODEL_FILE
"""The study's base network: the ``bf16`` reading's (base case, seed 0, bf16)."""

OUT = paths.PAPER_DATA / "imazu"

LINES: tuple[tuple[str, str], ...] = cases_bootstrap.LINES
"""(method, level): the baseline, finetuning 1 conv (the shallow control), the deep lines."""


@dataclass(frozen=True)
class Profile:
    """How much of the study to run: situations, lines, seeds, episodes per run, and the
    decisions before the first gradient step (None: the reference's 300)."""

    name: str
    cases: tuple[str, ...]
    lines: tuple[tuple[str, str], ...]
    seeds: tuple[int, ...]
    episodes: int
    learning_starts: int | None = None


PROFILES = {
    "registered": Profile("registered", tuple(imazu.CASES), LINES, (1, 2, 3, 4, 5), 400),
    "cpu_check": Profile("cpu_check", ("imazu-01",), LINES, (1, 2, 3, 4, 5), 400),
    "tiny": Profile("tiny", ("imazu-01", "imazu-19"), (LINES[0], LINES[2]), (1,), 2,
                    learning_starts=4),
}


def spec(profile: Profile, base: Path = BASE) -> cases_study.Spec:
    """The profile as a study over its situations (in bf16, from ``base``)."""
    grid = imazu_similarity.GRID
    return cases_study.Spec(grid.profile or "imazu", profile.cases, profile.seeds, "bf16", base,
                            profile.episodes, profile.learning_starts, profile.lines,
                            doc=grid.source)


def planned(profile: Profile, base: Path = BASE) -> list[Any]:
    """Every run's ``DQNConfig`` (the ``bf16`` reading's settings), situation by situation."""
    return cases_study.planned(spec(profile, base))


def prepared_plan(profile: Profile, base: Path = BASE) -> list[Any]:
    """``planned``'s configurations as they are trained and hashed (``cases_study``)."""
    return cases_study.prepared_plan(spec(profile, base))


def run(profile: Profile, out: Path = OUT, jobs: int = 1, base: Path = BASE) -> dict[str, str]:
    """Train every run of ``profile`` not yet complete under ``out``; returns label -> status
    (``done`` when skipped, ``trained``, or ``failed: ...``)."""
    return cases_study.run(spec(profile, base), out, jobs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", choices=sorted(PROFILES), required=True)
    parser.add_argument("--out", type=Path, default=None,
                        help=f"results root (default {OUT}; {OUT / 'cpu_check'} for cpu_check)")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (default 1)")
    args = parser.parse_args(argv)
    try:
        out = args.out or (OUT / "cpu_check" if args.profile == "cpu_check" else OUT)
        status = run(PROFILES[args.profile], out, args.jobs)
    except ValueError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for label, outcome in status.items():
        print(f"{label}: {outcome}")
    failed = sum(s.startswith("failed") for s in status.values())
    print(f"{len(status)} runs: {len(status) - failed} complete, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
