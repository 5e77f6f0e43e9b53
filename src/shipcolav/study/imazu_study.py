"""The similarity study over Imazu's 22 situations (docs/imazu_study.md): its runs, resumably.

What it runs is registered in docs/imazu_study.md (committed before any run): from the ``bf16``
reading's base network (``BASE``, seed 0, bf16), per situation ``imazu-01`` ... ``imazu-22`` the
six ``LINES`` for seeds 1-5, at the reference's schedule in bf16: 660 runs into ``data/imazu/``
(``runs/{case}/{method}/layers={L}/seed={S}``, as the grid stores its runs).

Resumable as the grid is: a run whose ``result.json`` exists with the configuration hash expected
is skipped; any other run directory is retrained. Runs go out in parallel on joblib's ``loky``
(one run per core, one torch thread each); a failed run is reported and does not stop the others.
``cpu_check`` is the registered CPU check (docs/imazu_study_cpu.md): imazu-01's 30 runs of the
registered profile, the same configurations, into ``data/imazu/cpu_check/`` (its default out), to
be trained on another CPU than the study's first. ``tiny`` is a profile for the tests (two
situations, two lines, one seed, two episodes).

    python -m shipcolav.study.imazu_study --profile registered --jobs 2     # the study (hours)
    python -m shipcolav.study.imazu_study --profile cpu_check --jobs 2      # the CPU check
    python -m shipcolav.study.imazu_study --profile tiny --out /tmp/imazu   # seconds
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.runs import results
from shipcolav.sim import imazu

BASE = paths.PAPER_DATA / "readings" / "bf16" / "base" / results.MODEL_FILE
"""The study's base network: the ``bf16`` reading's (base case, seed 0, bf16)."""

OUT = paths.PAPER_DATA / "imazu"

LINES: tuple[tuple[str, str], ...] = (
    ("baseline", "0"), ("finetune", "1"), ("finetune", "3"), ("finetune", "4+2fc"),
    ("feature_extraction", "3"), ("feature_extraction", "4"))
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


def planned(profile: Profile, base: Path = BASE) -> list[Any]:
    """Every run's ``DQNConfig`` (the ``bf16`` reading's settings), situation by situation."""
    from shipcolav.runs.run_config import DQNConfig

    schedule: dict[str, Any] = {"episodes": profile.episodes, "reading": "bf16",
                                "precision": "bf16"}
    if profile.learning_starts is not None:
        schedule["learning_starts"] = profile.learning_starts
    return [DQNConfig(case=case, method=method, level=level, seed=seed,
                      checkpoint=None if method == "baseline" else str(base), **schedule)
            for case in profile.cases for method, level in profile.lines
            for seed in profile.seeds]


def _done(run_path: Path, expected: str) -> bool:
    try:
        stored = json.loads((run_path / results.RESULT_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return stored.get("config_hash") == expected


def _train_one(cfg: Any, out: Path) -> tuple[str, str]:
    from shipcolav.agent.dqn import train

    label = results.run_label(cfg.case, cfg.method, cfg.level, cfg.seed)
    try:
        train(cfg, out, progress=False)
    except Exception as exc:  # reported, the others go on  # noqa: BLE001
        return label, f"failed: {type(exc).__name__}: {exc}"
    return label, "trained"


def prepared_plan(profile: Profile, base: Path = BASE) -> list[Any]:
    """``planned``'s configurations as they are trained and hashed: each transfer run carrying
    the base network's configuration hash (read from the checkpoint once; ``train`` checks it
    again against the checkpoint)."""
    from shipcolav.agent.checkpoint import prepare_config

    plan, base_hash = [], None
    for cfg in planned(profile, base):
        if cfg.checkpoint is not None and base_hash is None:
            base_hash = prepare_config(cfg).base_config_hash
        plan.append(cfg if cfg.checkpoint is None
                    else dataclasses.replace(cfg, base_config_hash=base_hash))
    return plan


def run(profile: Profile, out: Path = OUT, jobs: int = 1, base: Path = BASE) -> dict[str, str]:
    """Train every run of ``profile`` not yet complete under ``out``; returns label -> status
    (``done`` when skipped, ``trained``, or ``failed: ...``)."""
    from joblib import Parallel, delayed

    from shipcolav.runs.run_config import config_hash

    status, todo = {}, []
    for cfg in prepared_plan(profile, base):
        run_path = results.run_dir(out, cfg.case, cfg.method, cfg.level, cfg.seed)
        if _done(run_path, config_hash(cfg)):
            status[results.run_label(cfg.case, cfg.method, cfg.level, cfg.seed)] = "done"
        else:
            todo.append(cfg)
    out.mkdir(parents=True, exist_ok=True)
    for label, outcome in Parallel(n_jobs=jobs, backend="loky")(
            delayed(_train_one)(cfg, out) for cfg in todo):
        status[label] = outcome
    return status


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
