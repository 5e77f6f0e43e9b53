"""``verify --lines N``: stored lines retrained here and tested seed by seed, by distribution.

Bit for bit, a run repeats only on kernels that sum and round as those that made it
(``shipcolav.study.verify``); elsewhere the honest check is a statistical one. ``verify --lines N
[--reading R] [--seed S] [--jobs J]`` draws N lines (results root, case, method, level: every seed
of one configuration, ``stored_lines``) by ``numpy.random.default_rng(S)`` among those this CPU can
train (``trainable``: an fp32 line anywhere, a bf16 line only where ``bf16.bf16_unavailable`` is
None), retrains every stored seed of each in a temporary folder, transfer runs from the stored base
network their runs started from (``verify.Retrainer``, ``bitwise=False``: no repeat rule, no
greedy.json), J runs at once by joblib (default: the number of cores), one torch thread each.

Per line and per statistic, the package's own per-seed statistics (``study_statistics.auc``, the
mean reward over all episodes; ``study_statistics.final_mean``, over the last 20 %, as
``result.json``'s ``final_mean_reward``), here against stored (``compare_seeds``):

* a test for a difference: the **paired** t-test by seed (``scipy.stats.ttest_rel``). A seed
  fixes the network's initial weights, the replay's draws, epsilon's draws and the episodes'
  start; retrained on another CPU the same seed starts from the same network and the same first
  episode, and only the kernels' rounding separates the two runs, so the pair shares the seed's
  luck and the paired test removes that seed-to-seed spread (Welch would leave it in);
* TOST for equivalence within ``study_statistics.EQUIVALENCE_MARGIN`` (±100 reward units, the
  margin the bf16 criterion registered, docs/guide/performance.md), paired likewise
  (``statsmodels.stats.weightstats.ttost_paired``);
* Benjamini-Hochberg (``statsmodels.stats.multitest.multipletests``, ``fdr_bh``) over every
  p-value that enters, both tests of both statistics of every line drawn (``adjust``); a q below
  ``ALPHA`` rejects;
* the minimal detectable difference: the paired difference the t-test detects with power
  ``POWER`` at ``ALPHA`` from the SD of the per-seed differences and n
  (``statsmodels.stats.power.TTestPower``, the noncentral t).

A statistic is *equivalent* where TOST rejects (whether or not the t-test does: a difference inside
the registered margin is the margin's business), *differs* where the t-test rejects and TOST does
not, *not decided* otherwise. A line is equivalent where both statistics are, differs where
either does, else not decided; a line whose runs cannot be retrained (``verify.Differs``: another
configuration hash or base network) differs. One output line per line, then a summary. Exit status
0 unless a line differs (1); bad input (N < 1, an unknown reading, no line this CPU can train) is
one ``error:`` line, exit status 2.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from shipcolav.analysis.study_statistics import ALPHA, EQUIVALENCE_MARGIN, auc, final_mean
from shipcolav.runs import results

POWER = 0.8
"""The power at which ``minimal_detectable_difference`` is given."""
STATISTICS = (("AUC", auc), ("last-20 %", final_mean))
"""The per-seed statistics compared, by the names the output gives them."""
EQUIVALENT, DIFFERS, UNDECIDED = "equivalent", "differs", "not decided"


@dataclass(frozen=True)
class StoredLine:
    """Every stored seed of one configuration of one results root."""

    root: str
    """The results root relative to ``data/`` ("" for the reference)."""
    case: str
    method: str
    level: str
    runs: tuple[Path, ...]
    precision: str

    @property
    def label(self) -> str:
        return (f"{self.root}/" if self.root else "") + (
            f"runs/{self.case}/{self.method}/layers={self.level}")


def stored_lines(data: Path, reading: str | None = None) -> list[StoredLine]:
    """The lines of ``verify.stored_runs(data, reading)``: its runs grouped by configuration
    folder, seeds in increasing order, sorted by label."""
    from shipcolav.study import verify

    groups: dict[Path, list[Path]] = {}
    for run in verify.stored_runs(data, reading):
        groups.setdefault(run.parent, []).append(run)
    out = []
    for folder, runs in groups.items():
        runs.sort(key=lambda r: int(r.name.removeprefix("seed=")))
        root = folder.parent.parent.parent.parent.relative_to(data).as_posix()
        precision = verify._record(runs[0])["config"].get("precision", "fp32")
        out.append(StoredLine("" if root == "." else root, folder.parent.parent.name,
                              folder.parent.name, folder.name.removeprefix("layers="),
                              tuple(runs), precision))
    return sorted(out, key=lambda line: line.label)


def trainable(line: StoredLine, bf16_missing: str | None) -> bool:
    """Whether this CPU can train ``line``: fp32 always, bf16 where ``bf16_missing`` (the reason
    of ``bf16.bf16_unavailable``) is None."""
    return line.precision != "bf16" or bf16_missing is None


def draw(lines: Sequence[StoredLine], n: int, seed: int, bf16_missing: str | None
         ) -> list[StoredLine]:
    """``n`` of the trainable ``lines`` (all, if fewer) drawn by ``default_rng(seed)`` without
    replacement, in label order. Raises ValueError when none is trainable."""
    pool = [line for line in lines if trainable(line, bf16_missing)]
    if not pool:
        raise ValueError(f"no line of the {len(lines)} stored can be trained on this CPU "
                         f"({bf16_missing}; every one is bf16)")
    picked = np.random.default_rng(seed).choice(len(pool), size=min(n, len(pool)), replace=False)
    return [pool[i] for i in sorted(int(i) for i in picked)]


# --- The statistics ------------------------------------------------------------------------------


def minimal_detectable_difference(sd: float, n: int, alpha: float = ALPHA,
                                  power: float = POWER) -> float:
    """The smallest mean paired difference a two-sided paired t-test of ``n`` pairs whose
    differences have SD ``sd`` detects with ``power`` at ``alpha`` (statsmodels' TTestPower,
    solved for the standardised effect, times ``sd``); NaN for fewer than two pairs."""
    from statsmodels.stats.power import TTestPower

    if n < 2 or not math.isfinite(sd):
        return math.nan
    if sd == 0.0:
        return 0.0
    effect = TTestPower().solve_power(effect_size=None, nobs=n, alpha=alpha, power=power,
                                      alternative="two-sided")
    return float(effect) * sd


@dataclass(frozen=True)
class Comparison:
    """One statistic of one line, here against stored, seed by seed; ``q_*`` are the p-values
    after Benjamini-Hochberg (``adjust``), equal to the raw ones before."""

    statistic: str
    stored: tuple[float, ...]
    here: tuple[float, ...]
    p_difference: float
    p_equivalence: float
    mdd: float
    q_difference: float = math.nan
    q_equivalence: float = math.nan

    @property
    def mean_stored(self) -> float:
        return float(np.mean(self.stored))

    @property
    def mean_here(self) -> float:
        return float(np.mean(self.here))

    @property
    def verdict(self) -> str:
        """EQUIVALENT, DIFFERS or UNDECIDED from the adjusted p-values (module docstring)."""
        if self.q_equivalence < ALPHA:
            return EQUIVALENT
        return DIFFERS if self.q_difference < ALPHA else UNDECIDED


def compare_seeds(statistic: str, stored: Sequence[float], here: Sequence[float],
                  margin: float = EQUIVALENCE_MARGIN) -> Comparison:
    """The paired t-test and the paired TOST within ±``margin`` of ``here`` - ``stored`` (one
    value per seed, the same seeds in the same order), and the minimal detectable difference."""
    from scipy import stats
    from statsmodels.stats.weightstats import ttost_paired

    a, b = np.asarray(here, dtype=float), np.asarray(stored, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples need one value per seed each, got {a.shape}, {b.shape}")
    diff = a - b
    sd = float(np.std(diff, ddof=1)) if len(diff) > 1 else math.nan
    if len(diff) < 2:
        p_diff = p_eq = math.nan
    elif sd == 0.0:  # every pair differs by the same amount: no spread to test against
        p_diff = 1.0 if diff[0] == 0.0 else 0.0
        p_eq = 0.0 if abs(diff[0]) < margin else 1.0
    else:
        p_diff = float(stats.ttest_rel(a, b).pvalue)
        p_eq = float(ttost_paired(a, b, -margin, margin)[0])
    return Comparison(statistic, tuple(map(float, b)), tuple(map(float, a)), p_diff, p_eq,
                      minimal_detectable_difference(sd, len(diff)), p_diff, p_eq)


def adjust(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """``comparisons`` with ``q_difference`` and ``q_equivalence`` by Benjamini-Hochberg over all
    their p-values together (a NaN one enters as 1: it rejects nothing)."""
    from statsmodels.stats.multitest import multipletests

    if not comparisons:
        return []
    raw = [p if math.isfinite(p) else 1.0
           for c in comparisons for p in (c.p_difference, c.p_equivalence)]
    q = multipletests(raw, alpha=ALPHA, method="fdr_bh")[1]
    return [replace(c, q_difference=float(q[2 * i]), q_equivalence=float(q[2 * i + 1]))
            for i, c in enumerate(comparisons)]


def line_verdict(comparisons: Sequence[Comparison]) -> str:
    """A line's verdict from its statistics' (module docstring)."""
    verdicts = [c.verdict for c in comparisons]
    if DIFFERS in verdicts:
        return DIFFERS
    return EQUIVALENT if verdicts and all(v == EQUIVALENT for v in verdicts) else UNDECIDED


def describe(comparison: Comparison) -> str:
    """One statistic's part of a line's output."""
    c = comparison
    return (f"{c.statistic} stored {c.mean_stored:.1f}, here {c.mean_here:.1f} "
            f"({c.mean_here - c.mean_stored:+.1f}; paired t q {c.q_difference:.3g}, TOST q "
            f"{c.q_equivalence:.3g}; detectable {c.mdd:.1f})")


# --- Retraining ----------------------------------------------------------------------------------


def retrain_curve(stored: str, work: str) -> np.ndarray | str:
    """Retrain the stored run ``stored`` into the folder ``work`` on one torch thread
    (``verify.Retrainer``, ``bitwise=False``); its rewards, or why it could not be retrained
    (a ``verify.CannotRepeat`` or ``verify.Differs`` message)."""
    import torch

    from shipcolav.study import verify

    torch.set_num_threads(1)
    folder = Path(work)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        run = verify.Retrainer(folder, verify.cpu_flags(), bitwise=False).retrain(Path(stored))
    except (verify.CannotRepeat, verify.Differs) as exc:
        return f"{Path(stored).name}: {exc}"
    return rewards(run)


def retrain_all(runs: Sequence[Path], jobs: int) -> list[np.ndarray | str]:
    """``retrain_curve`` of every run, ``jobs`` at once (joblib), in a temporary folder."""
    from joblib import Parallel, delayed

    with tempfile.TemporaryDirectory(prefix="shipcolav-verify-lines-") as work:
        tasks = (delayed(retrain_curve)(str(run), str(Path(work) / str(i)))
                 for i, run in enumerate(runs))
        if jobs == 1:
            return [task[0](*task[1], **task[2]) for task in tasks]
        return list(Parallel(n_jobs=jobs)(tasks))


def default_jobs(jobs: int | None) -> int:
    return jobs if jobs is not None else (os.cpu_count() or 1)


def stored_decisions(runs: Sequence[Path]) -> int:
    """The decisions the stored runs took (their result.json's ``decisions``)."""
    return sum(int(json.loads((run / results.RESULT_FILE).read_text(encoding="utf-8"))
                   ["decisions"]) for run in runs)


def rewards(run: Path) -> np.ndarray:
    """A run's per-episode rewards (its curve.csv)."""
    return results.read_curve(run / results.CURVE_FILE)["reward"]


def run(args) -> int:
    """``verify --lines N``: draw, retrain, test, print (module docstring)."""
    from shipcolav.agent.bf16 import bf16_unavailable
    from shipcolav.study import verify

    if args.reading is not None:
        from shipcolav import readings

        readings.get_reading(args.reading)
    if not args.data.is_dir():
        raise ValueError(f"--data {args.data} is not a directory")
    lines = stored_lines(args.data, args.reading)
    if not lines:
        raise ValueError(f"--data {args.data} holds no complete run")
    missing = bf16_unavailable()
    chosen = draw(lines, args.lines, args.seed, missing)
    jobs = default_jobs(args.jobs)
    runs = [run for line in chosen for run in line.runs]
    pool = sum(trainable(x, missing) for x in lines)
    print(f"retraining every seed of {len(chosen)} of the {pool} lines this CPU can train "
          f"({len(runs)} runs, {stored_decisions(runs):,} stored "
          f"decisions, {jobs} at once; numpy default_rng({args.seed})) on "
          f"{verify.machine_label(verify.provenance.machine_kind())}", flush=True)
    start = time.perf_counter()
    curves = retrain_all(runs, jobs)
    took = time.perf_counter() - start
    comparisons: list[Comparison] = []
    failures: dict[int, list[str]] = {}
    at = 0
    for i, line in enumerate(chosen):
        made = curves[at:at + len(line.runs)]
        at += len(line.runs)
        failures[i] = [m for m in made if isinstance(m, str)]
        if failures[i]:
            continue
        for name, statistic in STATISTICS:
            kept = [statistic(rewards(r)[None, :])[0] for r in line.runs]
            new = [statistic(np.asarray(c)[None, :])[0] for c in made]
            comparisons.append(compare_seeds(name, kept, new))
    adjusted = iter(adjust(comparisons))
    verdicts = []
    for i, line in enumerate(chosen):
        head = f"{line.label} ({len(line.runs)} seeds, {line.precision}): "
        if failures[i]:
            verdicts.append(DIFFERS)
            print(head + f"{DIFFERS} (not retrained as stored: {failures[i][0]})", flush=True)
            continue
        mine = [next(adjusted) for _ in STATISTICS]
        verdicts.append(line_verdict(mine))
        print(head + f"{verdicts[-1]}: " + "; ".join(describe(c) for c in mine), flush=True)
    counts = ", ".join(f"{verdicts.count(v)} {v}" for v in (EQUIVALENT, DIFFERS, UNDECIDED))
    print(f"{counts} of {len(chosen)} lines (paired by seed; Benjamini-Hochberg over "
          f"{2 * len(comparisons)} p-values; margin ±{EQUIVALENCE_MARGIN:.0f}; {took:.0f} s)",
          flush=True)
    return 1 if DIFFERS in verdicts else 0
