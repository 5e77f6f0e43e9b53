"""``verify --claim ID``: the runs one claim reads retrained here, and its verdict recomputed.

A claim (claims version 2, ``paper_claims.CLAIMS_V2``, the version of data/claims_v2.csv and of
the robustness rule) reads the lines its checks name (``claims.required_lines``); under a reading
(``--reading``, default the reference) each line's runs are those ``load.load_reading`` loads: the
reading's own for the cases it retrains, the reference's for the others (``claim_runs``). Every
one of them is retrained in a temporary folder, transfer runs from the stored base network they
started from (``verify_lines.retrain_all``: ``verify.Retrainer`` with ``bitwise=False``, joblib,
one torch thread each), and the claim's checks are measured on the retrained curves by the same
code as on the stored ones (``claims.evaluate_check``, ``study_statistics.combine``). Each check
is printed with its estimate (a difference of means, or Spearman's rho), its CI and p-value and
its verdict, stored and here; then the claim's verdict, stored and here.

Before training it prints how many runs that is and the projected time (``projection``): the
time per decision measured on this CPU by a calibration run (the claim's first run's
configuration for ``CALIBRATION_EPISODES`` episodes with learning from decision
``batch_size``, so every decision pays a gradient step, as nearly all of a stored run's do) times
the runs' stored decision counts (result.json's ``decisions``), divided by the runs trained at
once. The calibration runs alone, so on cores shared with other work the projection is a lower
bound (measured on a 2-core AVX2 EPYC at load 5-7: 191 ms per decision calibrated, 320-385 ms per
decision in each of 2 jobs). It refuses (an ``error:`` line, exit status 2) when that exceeds
``LONG_S`` unless ``--long`` is given. Exit status 0 when the verdict made here is the stored one,
1 when it is another.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from shipcolav.analysis import claims, load, paper_claims, study_statistics
from shipcolav.analysis.claims import CheckResult, Claim, Line
from shipcolav.runs import results
from shipcolav.study import verify_lines

LONG_S = 3600.0
"""Beyond this projection (seconds) ``--claim`` asks for ``--long``."""
CALIBRATION_EPISODES = 12


def find_claim(claim_id: str) -> Claim:
    """The claim of version 2 with id ``claim_id``; ValueError naming some known ids."""
    for claim in paper_claims.CLAIMS_V2:
        if claim.id == claim_id:
            return claim
    known = ", ".join(c.id for c in paper_claims.CLAIMS_V2[:4])
    raise ValueError(f"unknown claim {claim_id!r} (claims version 2 has "
                     f"{len(paper_claims.CLAIMS_V2)}: {known}, ...)")


def claim_runs(loaded: load.Study, claim: Claim) -> dict[Line, tuple[Path, ...]]:
    """Each line ``claim`` reads -> its runs' directories in ``loaded``, in seed order."""
    return {line: tuple(run.path for run in loaded.runs[(line.case, line.method, line.level)])
            for line in claims.required_lines([claim])}


def per_decision_here(run: Path) -> float:
    """Seconds per decision of a short run of ``run``'s configuration trained here (module
    docstring), the base network from the stored one."""
    import torch

    from shipcolav.agent import dqn
    from shipcolav.runs.run_config import DQNConfig
    from shipcolav.study import verify

    torch.set_num_threads(1)
    record = json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory(prefix="shipcolav-verify-calibrate-") as work:
        config = dict(record["config"])
        if config.get("checkpoint") is not None:
            config["checkpoint"] = verify.Retrainer(Path(work), set(), bitwise=False
                                                    ).checkpoint(run, record)
        config.update(episodes=CALIBRATION_EPISODES, learning_starts=config["batch_size"],
                      torch_threads=1)
        made = dqn.train(DQNConfig.from_dict(config), Path(work) / "run", progress=False)
        result = json.loads((made / results.RESULT_FILE).read_text(encoding="utf-8"))
    return result["wall_time_s"] / max(1, result["decisions"])


def projection(runs: Sequence[Path], jobs: int, per_decision: float) -> float:
    """Projected seconds to retrain ``runs`` ``jobs`` at once at ``per_decision`` seconds each."""
    return per_decision * verify_lines.stored_decisions(runs) / max(1, min(jobs, len(runs)))


def _measured(result: CheckResult) -> str:
    if result.result is None:
        return result.verdict
    estimate = (result.result.rho if isinstance(result.result, study_statistics.Trend)
                else result.result.estimate)
    low, high = result.ci
    return (f"{result.verdict} (estimate {estimate:+.3g}, CI [{low:+.3g}, {high:+.3g}], "
            f"p {result.p_value:.3g})")


def evaluate_here(claim: Claim, curves: Mapping[Line, np.ndarray]) -> list[CheckResult]:
    """``claim``'s checks measured on ``curves`` (line -> rewards, ``(n_seeds, n_episodes)``)."""
    def per_seed(line: Line, statistic: str) -> np.ndarray:
        return study_statistics.STATISTICS[statistic](curves[line])
    return [claims.evaluate_check(check, per_seed) for check in claim.checks]


def run(args) -> int:
    """``verify --claim ID`` (module docstring)."""
    from shipcolav.study import verify

    claim = find_claim(args.claim)
    reading = args.reading or "reference"
    loaded = load.load_reading(reading, reference_root=args.data)
    by_line = claim_runs(loaded, claim)
    runs = [run for line_runs in by_line.values() for run in line_runs]
    precisions = {verify._record(r)["config"].get("precision", "fp32") for r in runs}
    if "bf16" in precisions:
        from shipcolav.agent.bf16 import bf16_unavailable

        if (missing := bf16_unavailable()) is not None:
            raise ValueError(f"claim {claim.id} under reading {reading} reads bf16 runs: "
                             f"{missing}")
    jobs = verify_lines.default_jobs(args.jobs)
    per_decision = per_decision_here(runs[0])
    projected = projection(runs, jobs, per_decision)
    print(f"claim {claim.id} (reading {reading}) reads {len(by_line)} lines, {len(runs)} runs "
          f"({verify_lines.stored_decisions(runs):,} stored decisions): projected "
          f"{projected / 60:.1f} min on this CPU at {jobs} at once ({per_decision * 1000:.1f} ms "
          "per decision measured here)", flush=True)
    if projected > LONG_S and not args.long:
        raise ValueError(f"claim {claim.id} is projected at {projected / 3600:.1f} h on this CPU; "
                         "add --long to retrain it anyway")
    start = time.perf_counter()
    made = verify_lines.retrain_all(runs, jobs)
    took = time.perf_counter() - start
    failed = [m for m in made if isinstance(m, str)]
    if failed:
        print(f"claim {claim.id}: {len(failed)} runs not retrained as stored, first: {failed[0]}")
        return 1
    curves, at = {}, 0
    for line, line_runs in by_line.items():
        curves[line] = np.stack(made[at:at + len(line_runs)])
        at += len(line_runs)
    stored = claims.evaluate(loaded, [claim])[0]
    here = evaluate_here(claim, curves)
    for i, (kept, new) in enumerate(zip(stored.checks, here, strict=True), 1):
        print(f"check {i} ({kept.check.statistic}): {kept.check.description}: stored "
              f"{_measured(kept)}; here {_measured(new)}", flush=True)
    verdict = study_statistics.combine(c.verdict for c in here)
    print(f"claim {claim.id}: stored {stored.verdict}, here {verdict} ({len(runs)} runs "
          f"retrained in {took:.0f} s)", flush=True)
    return 0 if verdict == stored.verdict else 1
