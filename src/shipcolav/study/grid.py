"""The study's grid (§3.3, §5): every (case, method, layers, seed) plus the base, on joblib.

What it runs (the profiles, the runs, each run's configuration) is ``shipcolav.study.grid_plan``;
this module trains it: resumably, in parallel, publishing the base network between the two stages.

Per target case (case1 ... case4) ten configurations: the baseline, finetuning with 1, 2, 3, 4 conv
and 4 conv + 2 fc transferred, feature extraction with 1, 2, 3, 4 conv transferred and frozen;
each for every seed of the profile. The base runs (the baseline in the base case, one per seed)
come first: seed 0's network is the base network every transfer starts from, stored as
``{out}/base/model.pt`` (its configuration hash travels inside the checkpoint and is checked by
every transfer run).

Resumable: a run whose complete result (``result.json``) already exists with the configuration
hash the grid expects is skipped, so a killed grid loses at most the runs in flight; any other run
directory (killed mid-run, a damaged file, another hash) is retrained and reported as ``rerun``
with the reason. A failed run is reported and does not stop the others. Every argument, and a
base network given with ``--base``, is checked before anything is written or trained.

Backends (``shipcolav.study.grid_backend``): joblib's ``loky`` (processes on this machine) or
``dask`` (a ``distributed`` cluster). The command line, ``python -m shipcolav grid``, is
``shipcolav.study.grid_command``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import traceback
from pathlib import Path
from typing import Any

from shipcolav import readings
from shipcolav.architecture import BASELINE_LEVEL
from shipcolav.runs import atomic, results, stored_paths
from shipcolav.sim.cases import BASE_CASE, CASE_NAMES, TARGET_CASES
from shipcolav.study import grid_backend
from shipcolav.study.grid_backend import in_parallel
from shipcolav.study.grid_plan import (
    BASE_SEED,
    Profile,
    RunSpec,
    base_checkpoint,
    base_runs,
    default_base,
    expected_runs,
    extra_runs,
    get_profile,
    make_config,
    profile_record,
    run_settings,
)


def check_base_curves(profile: Profile, out: Path, reference: Path) -> None:
    """A ``per-seed`` reading retrains the base runs of what it is compared with (``reference``:
    ``compared_root``): each must give the stored curve.csv byte for byte, or the transfers would
    start from other networks than the ones those base runs describe (RuntimeError naming the
    seeds that differ)."""
    differ = []
    for spec in base_runs(profile):
        ours = results.run_dir(out, *dataclasses.astuple(spec)) / results.CURVE_FILE
        theirs = results.run_dir(reference, *dataclasses.astuple(spec)) / results.CURVE_FILE
        if not theirs.is_file() or ours.read_bytes() != theirs.read_bytes():
            differ.append(spec.seed)
    if differ:
        raise RuntimeError(f"retrained base seeds {differ} differ from the reference's curves in "
                           f"{reference}: the per-seed base networks are not the reference's")


def compared_root(definition: readings.Reading, profile: Profile,
                  reference_root: str | os.PathLike | None = None) -> Path:
    """Where the runs ``definition`` is compared with live: the reference's results root
    (``reference_root``, default ``paths.profile_data``), or for a reading compared with another
    reading (``compare_with``; the readings run in bf16) that reading's (``{reference_root}/
    readings/{name}``, default ``paths.reading_data``)."""
    from shipcolav import paths

    other = definition.compare_with
    if reference_root:
        return readings.results_root(other, Path(reference_root))
    return (paths.profile_data(profile.name) if other == readings.REFERENCE
            else paths.reading_data(other, profile.name))


def write_greedy(directory: Path, case: str) -> None:
    """The run's ``greedy.json`` (``results.write_greedy``): one greedy episode of its final
    network (``evaluate.greedy_episode``)."""
    from shipcolav.agent.evaluate import greedy_episode

    results.write_greedy(directory / results.GREEDY_FILE,
                         greedy_episode(directory / results.MODEL_FILE, case))


def _greedy_ok(path: Path) -> bool:
    try:
        results.read_greedy(path)
    except (OSError, ValueError):
        return False
    return True


def run_one(spec: RunSpec, profile: Profile, out: Path, base: Path) -> dict[str, Any]:
    """Train ``spec`` unless its complete result exists; never raises (a failure is reported).

    A run directory that exists but is not a complete run of the expected configuration (killed
    before result.json, a corrupt or truncated file, another configuration hash) is retrained
    from scratch, and the report's ``rerun`` says what was wrong with it.
    """
    start = time.perf_counter()
    try:
        from shipcolav.agent.checkpoint import prepare_run
        from shipcolav.agent.dqn import train
        from shipcolav.runs.run_config import config_hash

        # the base network read once: its bytes give the hash, the checks and the weights
        cfg, base_network = prepare_run(make_config(spec, profile, base))
        expected = config_hash(cfg)
        directory = results.run_dir(out, spec.case, spec.method, spec.level, spec.seed)
        status, rerun = "skipped", None
        reason = results.incomplete_reason(directory, expected)
        if reason is not None:
            if directory.exists():  # named from the results root, as every stored path is
                rerun = reason.replace(str(directory), f"runs/{spec.label}")
            # greedy.json belongs to the model.pt about to be replaced.
            (directory / results.GREEDY_FILE).unlink(missing_ok=True)
            train(cfg, out, progress=False, base=base_network)
            status = "done"
        if not _greedy_ok(directory / results.GREEDY_FILE):  # derived from model.pt: redone
            write_greedy(directory, spec.case)
        report = {"run": spec.label, "status": status, "seconds": time.perf_counter() - start}
        if rerun is not None:
            report["rerun"] = rerun
        return report
    except Exception as exc:  # noqa: BLE001 -- one failed run must not stop the grid
        return {"run": spec.label, "status": "failed", "seconds": time.perf_counter() - start,
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=5)}


def publish_base(profile: Profile, out: Path) -> Path:
    """Copy the base run of BASE_SEED to ``{out}/base/`` (atomically) unless an identical one is
    there; refuse a stale base whose configuration hash differs from the one the code expects."""
    from shipcolav.runs.run_config import config_hash

    spec = RunSpec(BASE_CASE, "baseline", BASELINE_LEVEL, BASE_SEED)
    source = results.run_dir(out, *dataclasses.astuple(spec))
    expected = config_hash(make_config(spec, profile, base_checkpoint(out)))
    target_dir = base_checkpoint(out).parent
    current = target_dir / results.RESULT_FILE
    if current.exists() and results.is_complete(target_dir, expected):
        return base_checkpoint(out)
    if not results.is_complete(source, expected):
        raise RuntimeError(f"base run {spec.label} is not complete under {out}; cannot publish")
    target_dir.mkdir(parents=True, exist_ok=True)
    (target_dir / results.RESULT_FILE).unlink(missing_ok=True)
    for name in (results.CONFIG_FILE, results.CURVE_FILE, results.MODEL_FILE,
                 results.GREEDY_FILE, results.RESULT_FILE):
        if (source / name).exists():
            atomic.atomic_write_bytes(target_dir / name, (source / name).read_bytes())
    write_zero_shot(target_dir)
    return base_checkpoint(out)


ZERO_SHOT_FILE = "zero_shot.json"


def write_zero_shot(base_dir: Path, reading: str = "reference") -> None:
    """``{base_dir}/zero_shot.json``: the base network's greedy episode in every case, before any
    transfer (outcome, return, decisions per case), so reports read it without running torch."""
    from shipcolav.agent.evaluate import evaluate

    episodes = {}
    for case in CASE_NAMES:
        rollout = evaluate(base_dir / results.MODEL_FILE, case, episodes=1,
                           reading=reading)["rollouts"][0]
        episodes[case] = {k: rollout[k] for k in ("outcome", "return", "decisions", "sim_steps")}
    atomic.write_json(base_dir / ZERO_SHOT_FILE, episodes)


def check_base(path: Path) -> str:
    """The configuration hash of the base network at ``path``, checked as every transfer run
    checks it (``checkpoint.prepare_config``: it exists, is a whole ``shipcolav-qnet-v1``
    checkpoint of this architecture, and its recorded hash is the one its stored configuration
    gives under this code). Raises ``checkpoint.CheckpointError`` (a ValueError) naming the
    problem."""
    from shipcolav.agent.checkpoint import prepare_config
    from shipcolav.runs.run_config import DQNConfig

    probe = DQNConfig(case=TARGET_CASES[0], method="finetune", level="1", checkpoint=str(path))
    return prepare_config(probe).base_config_hash


def reading_profile(profile_name: str, reading: str, settings: Any = ()) -> Profile:
    """The profile ``profile_name`` run under ``reading`` (a ValueError naming the known ones)
    with ``settings`` (``Profile.settings``): what sets the runs' length sets the profile's."""
    profile = dataclasses.replace(get_profile(profile_name), reading=reading,
                                  settings=tuple(dict(settings).items()))
    return dataclasses.replace(profile,
                               episodes=run_settings(profile, TARGET_CASES[0])["episodes"],
                               base_episodes=run_settings(profile, BASE_CASE)["episodes"])


def run_grid(
    profile_name: str,
    out: str | os.PathLike,
    jobs: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    cases: tuple[str, ...] | None = None,
    progress: bool = True,
    base: str | os.PathLike | None = None,
    precision: str | None = None,
    reading: str = "reference",
    reference_root: str | os.PathLike | None = None, settings: Any = (),
) -> dict[str, Any]:
    """Run the base runs, publish the base network, then the transfer runs; return a summary.

    ``cases`` limits the grid (``("base",)`` runs only the base runs). ``base`` is the base
    network transfers start from (default: ``default_base(out)``); when it is the grid's own
    ``{out}/base/model.pt``, the base run of BASE_SEED is published there first. ``precision``
    (None: the profile's, fp32) is every run's ``DQNConfig.precision``, ``settings`` (field:
    value) every run's ``Profile.settings``. The summary
    (also written to ``{out}/grid.json``) lists every run with its status: done, skipped, failed.
    """
    profile = reading_profile(profile_name, reading, settings)
    definition = readings.get_reading(reading)
    if precision is not None:
        profile = dataclasses.replace(profile, precision=precision)
    from shipcolav.agent.dqn import check_precision

    # One line, before anything is written or trained: the runs' precision, a reading's included.
    check_precision(run_settings(profile, BASE_CASE)["precision"])
    if backend not in grid_backend.BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of "
                         f"{', '.join(grid_backend.BACKENDS)}")
    if scheduler and backend != "dask":
        raise ValueError("--scheduler needs --backend dask")
    if cases:
        cases = tuple(dict.fromkeys(cases))
    elif definition is None:
        cases = CASE_NAMES
    else:  # the cases the reading changes; a reading that keeps the base case trains no base
        cases = (*(() if definition.base == "reference" else (BASE_CASE,)), *definition.cases)
    unknown = [c for c in cases if c not in CASE_NAMES]
    if unknown:
        raise ValueError(f"unknown case(s) {unknown}; choose from {', '.join(CASE_NAMES)}")
    if jobs is None:
        jobs = os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"--jobs must be a positive integer, got {jobs!r}")
    out = Path(out)
    if base:
        base_path = Path(base)
    elif definition is not None and definition.base in ("retrain", "per-seed"):
        base_path = base_checkpoint(out)  # its own base network, trained under the reading
    else:
        base_path = default_base(out)
    own_base = base_path.resolve() == base_checkpoint(out).resolve()
    targets = tuple(c for c in cases if c != BASE_CASE)
    if targets and not own_base:
        check_base(base_path)  # before anything is written or trained
    if out.exists() and not out.is_dir():
        raise ValueError(f"output directory {out} is a file")
    out.mkdir(parents=True, exist_ok=True)
    if not os.access(out, os.W_OK):
        raise PermissionError(f"output directory {out} is not writable")

    start = time.perf_counter()
    reports: list[dict[str, Any]] = []
    with grid_backend.backend(backend, jobs, scheduler):
        if definition is None or BASE_CASE in cases:  # a reading keeping the base case: none
            reports += in_parallel(run_one, base_runs(profile), profile, out, base_path,
                                   desc="base runs", progress=progress)
            if definition is None:  # the reference simulator: the random policy's level
                from shipcolav.runs.random_returns import write_random_returns

                write_random_returns(out / "base")
        if targets:
            if definition is not None and definition.base == "per-seed":
                check_base_curves(profile, out, compared_root(definition, profile,
                                                              reference_root))
            if own_base:
                publish_base(profile, out)
            reports += in_parallel(run_one, expected_runs(profile, targets), profile, out,
                                   base_path, desc=f"{profile.name} grid", progress=progress)
    summary = _summary(profile, out, base_path, backend, jobs, start, reports)
    if not _only_skipped(out / results.GRID_FILE, summary):
        atomic.write_json(out / results.GRID_FILE, summary)
    return summary


def _only_skipped(stored: Path, summary: dict[str, Any]) -> bool:
    """Whether this invocation trained and failed nothing, over the very runs and base network
    that ``stored`` (an existing grid.json) records: then that file, the record of the invocation
    that made them (its wall time and counts, which the report quotes), is kept as it is."""
    if summary["counts"]["done"] or summary["counts"]["failed"] or not stored.is_file():
        return False
    try:
        before = json.loads(stored.read_text(encoding="utf-8"))
        same_runs = [r["run"] for r in before["runs"]] == [r["run"] for r in summary["runs"]]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return same_runs and before.get("base_checkpoint_sha256") == summary.get(
        "base_checkpoint_sha256")


def _summary(profile: Profile, out: Path, base_path: Path, backend: str, jobs: int,
             start: float, reports: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """What grid.json (and extra_seeds.json, with its ``extra`` fields) records of one
    invocation: the profile, the base checkpoint relative to ``out`` (never an absolute path)
    with its sha256, the backend, the wall time since ``start`` and every run's status."""
    return {
        "profile": profile_record(profile),
        **extra,
        "base_checkpoint": stored_paths.relative_path(base_path, out),
        **({"base_checkpoint_sha256": results.file_sha256(base_path)} if base_path.is_file()
           else {}),
        "backend": backend,
        "jobs": jobs,
        "wall_seconds": time.perf_counter() - start,
        "counts": {s: sum(r["status"] == s for r in reports)
                   for s in ("done", "skipped", "failed")},
        "runs": reports,
    }


def run_extra_seeds(
    profile_name: str,
    root: str | os.PathLike,
    lines: list[tuple[str, str, str]],
    seeds: tuple[int, ...],
    reading: str = "reference",
    jobs: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: bool = True,
    base: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """Train ``seeds`` of ``lines`` beyond the grid's own seeds, into ``power.extra_root(root)``
    (``{root}/extra_seeds/runs/...``), resumably as the grid (``run_one``); return a summary.

    ``root`` is the results root of a finished grid of ``reading`` (its ``grid.json`` names the
    profile and seeds): each extra run is configured exactly as the grid configures the same
    line (``make_config``; the configuration hash leaves the seed out), transfers from the
    reading's base network (``base``, default: the grid's own ``{root}/base/model.pt`` for a
    reading that retrains it, else ``default_base``), and the grid's runs/ tree and grid.json
    are not touched: the summary goes to ``{root}/extra_seeds/extra_seeds.json``. Every
    argument is checked before anything is written or trained (ValueError in one line).
    """
    from shipcolav.analysis import load, power

    profile = reading_profile(profile_name, reading)
    definition = readings.get_reading(reading)
    root = Path(root)
    if definition is not None and definition.base == "per-seed":
        raise ValueError(f"reading {reading} transfers seed s from base seed s; it has no base "
                         "networks beyond its grid's seeds")
    try:
        grid = load.read_grid(root)
    except load.StudyDataError as exc:
        raise ValueError(str(exc)) from None
    if grid.profile != profile.name or len(grid.seeds) != profile.seeds or not (
            root / results.GRID_FILE).is_file():
        raise ValueError(f"{root} holds no finished {profile.name} grid of {profile.seeds} seeds "
                         f"({grid.source}); extra seeds extend one")
    own = sorted(set(seeds) & set(grid.seeds))
    if own:
        raise ValueError(f"seeds {own} are the grid's own ({grid.seeds[0]}-{grid.seeds[-1]}); "
                         f"extra seeds start at {len(grid.seeds)}")
    runs_cases = definition.cases if definition is not None else TARGET_CASES
    foreign = sorted({case for case, _, _ in lines} - set(runs_cases))
    if foreign or not lines:
        raise ValueError(f"reading {reading} trains {', '.join(runs_cases)}, not "
                         f"{', '.join(foreign) or 'no line'}")
    if base:
        base_path = Path(base)
    elif definition is not None and definition.base == "retrain":
        base_path = base_checkpoint(root)
    else:
        base_path = default_base(root)
    from shipcolav.agent.dqn import check_precision

    check_precision(run_settings(profile, BASE_CASE)["precision"])
    check_base(base_path)  # before anything is written or trained
    if isinstance(jobs, bool) or not (jobs is None or isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"--jobs must be a positive integer, got {jobs!r}")
    jobs = jobs or os.cpu_count() or 1
    out = power.extra_root(root)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with grid_backend.backend(backend, jobs, scheduler):
        reports = in_parallel(run_one, extra_runs(lines, seeds), profile, out, base_path,
                              desc=f"{profile.name} extra seeds", progress=progress)
    summary = _summary(profile, out, base_path, backend, jobs, start, reports,
                       lines=[":".join(line) for line in dict.fromkeys(lines)],
                       seeds=list(seeds))
    atomic.write_json(out / power.EXTRA_SEEDS_FILE, summary)
    return summary
