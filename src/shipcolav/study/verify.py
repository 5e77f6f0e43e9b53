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
on any CPU: ``--lines N`` (N lines' seeds retrained and compared by distribution) and
``--claim ID`` (the runs one claim reads retrained, and its verdict recomputed), both below.

Exit status: 0 when every run is the same, 1 when any differs, 3 when none differs but some could
not be repeated here, 2 for bad input (one ``error:`` line). ``--lines`` and ``--claim`` give their
own (below).

**``--lines N``: stored lines retrained here and tested seed by seed, by distribution.** Bit for
bit, a run repeats only on kernels that sum and round as those that made it (above); elsewhere
the honest check is a statistical one. ``verify --lines N
[--reading R] [--seed S] [--jobs J]`` draws N lines (results root, case, method, level: every seed
of one configuration, ``stored_lines``) by ``numpy.random.default_rng(S)`` among those this CPU can
train (``trainable``: an fp32 line anywhere, a bf16 line only where ``bf16.bf16_unavailable`` is
None), retrains every stored seed of each in a temporary folder, transfer runs from the stored base
network their runs started from (``Retrainer``, ``bitwise=False``: no repeat rule, no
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
either does, else not decided; a line whose runs cannot be retrained (``Differs``: another
configuration hash or base network) differs. One output line per line, then a summary. Exit status
0 unless a line differs (1); bad input (N < 1, an unknown reading, no line this CPU can train) is
one ``error:`` line, exit status 2.

**``--claim ID``: the runs one claim reads retrained here, and its verdict recomputed.** A claim
(claims version 2, ``paper_claims.CLAIMS_V2``, the version of data/claims_v2.csv and of the
robustness rule) reads the lines its checks name (``claims.required_lines``); under a reading
(``--reading``, default the reference) each line's runs are those ``load.load_reading`` loads: the
reading's own for the cases it retrains, the reference's for the others (``claim_runs``). Every
one of them is retrained in a temporary folder, transfer runs from the stored base network they
started from (``retrain_all``: ``Retrainer`` with ``bitwise=False``, joblib, one torch thread
each), and the claim's checks are measured on the retrained curves by the same
code as on the stored ones (``claims.evaluate_check``, ``study_statistics.combine``). Each check
is printed with its estimate (a difference of means, or Spearman's rho), its CI and p-value and
its verdict, stored and here; then the claim's verdict, stored and here.

Before training it prints how many runs that is and the projected time (``projection``): the
time per decision measured on this CPU by a calibration run (the claim's first run's
configuration for ``CALIBRATION_EPISODES`` episodes with learning from decision
``batch_size``, so every decision pays a gradient step, as nearly all of a stored run's do) times
the runs' stored decision counts (result.json's ``decisions``), divided by the runs trained at
once. The calibration is short and runs alone, so the projection is a lower bound, and the
output says "at least". Measured on a 2-core AVX2 EPYC: 5.1.1-e.case2 was calibrated at 66.6 ms
per decision (projected 25.9 min at 2 jobs), while its 20 runs took 114 ms of CPU per decision (a
whole run costs more per decision than the short calibration; why is not measured) and 91 min at
2 jobs, idle for the first 12 min and beside a test suite after; at load 5-7 another claim
calibrated at 191 ms per decision took 320-385 ms per decision in each of 2 jobs. It refuses (an
``error:`` line, exit status 2) when that exceeds
``LONG_S`` unless ``--long`` is given. Exit status 0 when the verdict made here is the stored one,
1 when it is another.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths, readings
from shipcolav.analysis import claims, load, paper_claims, study_statistics
from shipcolav.analysis.claims import CheckResult, Claim, Line
from shipcolav.analysis.study_statistics import ALPHA, EQUIVALENCE_MARGIN, auc, final_mean
from shipcolav.options import non_negative_int, option, positive_int, switch
from shipcolav.runs import provenance, results, stored_paths
from shipcolav.study import golden

# --- Whether a run can repeat bit for bit here ---------------------------------------------------
LIBRARIES = ("torch", "numpy", "gymnasium", "pygame")
"""The libraries whose versions must be the run's (config.json's ``versions``)."""

BF16_FLAGS = provenance.BF16_INSTRUCTIONS
ASSUMED_BF16_FLAG = "amx_bf16"
"""The bf16 instructions of a stored bf16 run that records no CPU (module docstring)."""


machine_label = provenance.kind_label
"""A machine kind in words (``provenance.kind_label``)."""


def _record(run: Path) -> dict[str, Any]:
    return json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))


def fp32_repeats_here(flags: set[str]) -> bool:
    """Whether this CPU's fp32 kernels are known to repeat the stored fp32 runs made elsewhere
    (module docstring): no golden replay of its own, and the Intel Xeon's AMX-BF16."""
    return golden.recorded("fp32") is None and ASSUMED_BF16_FLAG in flags



def repeat_obstacle(record: dict[str, Any], flags: set[str], fp32_repeats: bool = True
                    ) -> str | None:
    """Why the run of config.json ``record`` cannot repeat bit for bit here; None if it can.
    ``fp32_repeats`` False: this CPU's fp32 kernels are not known to repeat the committed runs
    (``fp32_repeats_here``), so an fp32 run made on another CPU kind cannot either; one that
    records this machine kind (``machine``) or this CPU (``cpu``) can."""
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
        machine = record.get("machine")
        if machine is not None and machine != provenance.machine_kind():
            return (f"fp32 run made on {machine_label(machine)}; this is "
                    f"{machine_label(provenance.machine_kind())}")
        if fp32_repeats or machine is not None or cpu == provenance.cpu_info():
            return None
        made = provenance.cpu_label(cpu) if cpu is not None else "a CPU it does not record"
        if golden.recorded("fp32") is not None:
            return (f"fp32 run made on {made}; this CPU's fp32 kernels sum otherwise than the "
                    f"committed runs' (its own golden replay is in {golden.FILE.name})")
        return (f"fp32 run made on {made}; this CPU kind "
                f"({machine_label(provenance.machine_kind())}) is not known to repeat it (the "
                "stored fp32 runs repeat on the Intel Xeon with AMX-BF16)")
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


# --- Bit for bit: stored runs retrained and compared byte for byte -------------------------------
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


# --- --lines N: stored lines retrained and tested seed by seed, by distribution ------------------
POWER = 0.8
"""The power at which ``minimal_detectable_difference`` is given."""
STATISTICS = (("AUC", auc), ("last-20 %", final_mean))
"""The per-seed statistics compared, by the names the output gives them."""
EQUIVALENT, UNDECIDED = "equivalent", "not decided"
"""A line's verdicts by distribution, besides ``DIFFERS``."""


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
    """The lines of ``stored_runs(data, reading)``: its runs grouped by configuration
    folder, seeds in increasing order, sorted by label."""

    groups: dict[Path, list[Path]] = {}
    for run in stored_runs(data, reading):
        groups.setdefault(run.parent, []).append(run)
    out = []
    for folder, runs in groups.items():
        runs.sort(key=lambda r: int(r.name.removeprefix("seed=")))
        root = folder.parent.parent.parent.parent.relative_to(data).as_posix()
        precision = _record(runs[0])["config"].get("precision", "fp32")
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
    (``Retrainer``, ``bitwise=False``); its rewards, or why it could not be retrained
    (a ``CannotRepeat`` or ``Differs`` message)."""
    import torch


    torch.set_num_threads(1)
    folder = Path(work)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        run = Retrainer(folder, cpu_flags(), bitwise=False).retrain(Path(stored))
    except (CannotRepeat, Differs) as exc:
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


def run_lines(args) -> int:
    """``verify --lines N``: draw, retrain, test, print (module docstring)."""
    from shipcolav.agent.bf16 import bf16_unavailable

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
          f"{machine_label(provenance.machine_kind())}", flush=True)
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


# --- --claim ID: one claim's runs retrained, its verdict recomputed ------------------------------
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

    torch.set_num_threads(1)
    record = json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory(prefix="shipcolav-verify-calibrate-") as work:
        config = dict(record["config"])
        if config.get("checkpoint") is not None:
            config["checkpoint"] = Retrainer(Path(work), set(), bitwise=False
                                                    ).checkpoint(run, record)
        config.update(episodes=CALIBRATION_EPISODES, learning_starts=config["batch_size"],
                      torch_threads=1)
        made = dqn.train(DQNConfig.from_dict(config), Path(work) / "run", progress=False)
        result = json.loads((made / results.RESULT_FILE).read_text(encoding="utf-8"))
    return result["wall_time_s"] / max(1, result["decisions"])


def projection(runs: Sequence[Path], jobs: int, per_decision: float) -> float:
    """Projected seconds to retrain ``runs`` ``jobs`` at once at ``per_decision`` seconds each."""
    return per_decision * stored_decisions(runs) / max(1, min(jobs, len(runs)))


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


def run_claim(args) -> int:
    """``verify --claim ID`` (module docstring)."""

    claim = find_claim(args.claim)
    reading = args.reading or "reference"
    loaded = load.load_reading(reading, reference_root=args.data)
    by_line = claim_runs(loaded, claim)
    runs = [run for line_runs in by_line.values() for run in line_runs]
    precisions = {_record(r)["config"].get("precision", "fp32") for r in runs}
    if "bf16" in precisions:
        from shipcolav.agent.bf16 import bf16_unavailable

        if (missing := bf16_unavailable()) is not None:
            raise ValueError(f"claim {claim.id} under reading {reading} reads bf16 runs: "
                             f"{missing}")
    jobs = default_jobs(args.jobs)
    per_decision = per_decision_here(runs[0])
    projected = projection(runs, jobs, per_decision)
    print(f"claim {claim.id} (reading {reading}) reads {len(by_line)} lines, {len(runs)} runs "
          f"({stored_decisions(runs):,} stored decisions): projected at least "
          f"{projected / 60:.1f} min on this CPU at {jobs} at once ({per_decision * 1000:.1f} ms "
          "per decision measured here)", flush=True)
    if projected > LONG_S and not args.long:
        raise ValueError(f"claim {claim.id} is projected at {projected / 3600:.1f} h or more on "
                         "this CPU; add --long to retrain it anyway")
    start = time.perf_counter()
    made = retrain_all(runs, jobs)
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


# --- The command ---------------------------------------------------------------------------------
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
                               "against the stored seeds (by distribution)",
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
        return run_lines(args)
    if args.claim is not None:
        return run_claim(args)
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
