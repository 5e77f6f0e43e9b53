"""The study's stored runs, loaded and checked: the grid manifest, the runs, readings, greedy paths.

This module reads files and imports no torch; the statistics are ``study_statistics``'s, the
configurations' names ``shipcolav.architecture``'s, the claims ``paper_claims``'. Each refusal
below is checked here, where the runs are loaded, so that no reader loads a run unchecked.

**The grid** (docs/guide/decisions.md#the-study): per target case ten configurations
(``CONFIGURATIONS``), each over the same seeds. Its seeds and episodes come from
``data/grid.json`` (``read_grid``), else from the runs present (seeds 0 ... the largest found,
episodes the value most runs were configured with), and the report says which.

**Loading** (``load_study``) refuses, naming every offending run directory at once: a missing
seed, an unfinished or inconsistent run (``results.load_run``), another number of episodes than
the grid's, seeds of one configuration made by different configuration hashes, other
hyperparameters than the rest of the grid, and a transfer run whose ``base_config_hash`` is not
the base network's in ``data/base``. Seeds outside the grid are left out and listed
(``Study.ignored``).

**A partial grid** (``partial=True``; the grid is resumed across sessions): a line (case, method,
level) is either complete over every seed, and loaded, or left out and listed in
``Study.missing`` with the runs it lacks (not started, in flight, or unreadable); never loaded
over a subset of its seeds. Every other refusal stays an error: a finished run with another
number of episodes, a foreign hash, other hyperparameters or another base network is not the
grid's run, and no amount of waiting makes it one.

**Readings** (``load_reading``): a reading's own runs for the cases it retrains, the reference's
for the others.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.architecture import CONFIGURATIONS
from shipcolav.runs import identity
from shipcolav.runs.provenance import cpu_label
from shipcolav.runs.results import (
    CONFIG_FILE,
    GRID_FILE,
    IncompleteRunError,
    Run,
    load_run,
    run_dir,
    run_label,
)
from shipcolav.runs.stored_paths import resolve_path
from shipcolav.sim.cases import TARGET_CASES

# --- The grid and its runs ------------------------------------------------------------------------


IDENTITY_FIELDS = ("case", "method", "level", "seed", "checkpoint", "base_config_hash",
                   "episodes")
"""config.json fields that may differ between runs of one grid (episodes is checked on its own);
every other field, the hyperparameters, must be the same in every run."""


class StudyDataError(ValueError):
    """The stored runs cannot be used as they are; the message names every offending run."""


@dataclass(frozen=True)
class Grid:
    """What the study expects: profile name (None if unrecorded), seeds, episodes per run."""

    profile: str | None
    seeds: tuple[int, ...]
    episodes: int
    source: str


@dataclass(frozen=True)
class Study:
    """Every curve of a loaded, checked study."""

    grid: Grid
    curves: Mapping[tuple[str, str, str], np.ndarray]
    """(case, method, level) -> rewards, shape (n_seeds, n_episodes), seeds in ``grid.seeds``
    order."""
    runs: Mapping[tuple[str, str, str], tuple[Run, ...]]
    base: Mapping[str, Any]
    """data/base/config.json."""
    ignored: tuple[str, ...] = ()
    """Run directories of seeds outside the grid, left out."""
    missing: Mapping[tuple[str, str, str], tuple[str, ...]] = field(default_factory=dict)
    """Only with ``load_study(partial=True)``: (case, method, level) -> the runs that line lacks,
    each as ``"{case}/{method}/layers={level}/seed={seed} ({why})"``. Such a line is in neither
    ``curves`` nor ``runs``."""
    omitted: tuple[str, ...] = ()
    """Target cases the study's reading leaves out (``readings.Reading.omitted``): neither run
    nor reused, so the claims reading them are "not run" rather than pending."""

    def cpus(self) -> dict[str, tuple[str, ...]]:
        """Case -> the CPUs its loaded runs record (``provenance.cpu_label``), both sorted: a
        bf16 run repeats bit for bit only on its CPU's kernels."""
        made: dict[str, set[str]] = {}
        for (case, *_), runs in self.runs.items():
            made.setdefault(case, set()).update(cpu_label(run.provenance.get("cpu"))
                                                for run in runs)
        return {case: tuple(sorted(made[case])) for case in sorted(made)}

    def rewards(self, case: str, method: str, level: str) -> np.ndarray:
        """Rewards of one configuration, shape ``(n_seeds, n_episodes)``.

        Raises:
            StudyDataError: the line is in ``missing`` (the grid has not finished it).
        """
        key = (case, method, level)
        if key in self.missing:
            raise StudyDataError(f"{case}/{method}/layers={level} is not complete: "
                                 + "; ".join(self.missing[key]))
        return self.curves[key]

    @property
    def lines(self) -> tuple[tuple[str, str, str], ...]:
        """Every line loaded or asked for, complete or not."""
        return tuple(self.curves) + tuple(k for k in self.missing if k not in self.curves)

    @property
    def complete(self) -> bool:
        """Whether every line asked for is complete."""
        return not self.missing

    def runs_present(self, case: str, method: str, level: str) -> int:
        """How many of the grid's seeds of one line are finished runs in data/."""
        key = (case, method, level)
        if key in self.missing:
            return len(self.grid.seeds) - len(self.missing[key])
        return len(self.grid.seeds) if key in self.curves else 0

    @property
    def n_runs(self) -> int:
        """Finished runs of the grid found for every line asked for (incomplete lines
        included)."""
        return sum(self.runs_present(*key) for key in self.lines)

    @property
    def n_runs_expected(self) -> int:
        """Runs the grid has for the lines asked for: lines x seeds."""
        return len(self.lines) * len(self.grid.seeds)


def _seed_dirs(runs_root: Path, case: str, method: str, level: str) -> dict[int, Path]:
    parent = runs_root / case / method / f"layers={level}"
    found = {}
    if parent.is_dir():
        for child in parent.iterdir():
            if child.is_dir() and child.name.startswith("seed="):
                try:
                    found[int(child.name[len("seed="):])] = child
                except ValueError:
                    continue
    return found


def _read_config(path: Path) -> dict[str, Any] | None:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return None


def read_grid(data_root: str | os.PathLike = paths.DATA,
              cases: Sequence[str] = TARGET_CASES) -> Grid:
    """The grid the study expects: from ``data/grid.json`` if present, else inferred.

    Inference: seeds 0 ... the largest seed directory found under any configuration of ``cases``,
    episodes the value most of those runs' config.json give.

    Raises:
        StudyDataError: grid.json unreadable, or no run to infer from.
    """
    data_root = Path(data_root)
    manifest = data_root / GRID_FILE
    if manifest.exists():
        spec = _read_config(manifest)
        try:
            profile = spec["profile"]
            return Grid(profile.get("name"), tuple(range(int(profile["seeds"]))),
                        int(profile["episodes"]), str(manifest))
        except (AttributeError, KeyError, TypeError, ValueError):
            raise StudyDataError(
                f"{manifest} is unreadable or names no profile seeds and episodes"
            ) from None
    runs_root = data_root / "runs"
    seeds: set[int] = set()
    episodes: Counter[int] = Counter()
    for case in cases:
        for method, level in CONFIGURATIONS:
            for seed, directory in _seed_dirs(runs_root, case, method, level).items():
                seeds.add(seed)
                config = _read_config(directory / CONFIG_FILE)
                value = ((config or {}).get("config") or {}).get("episodes")
                if isinstance(value, int):
                    episodes[value] += 1
    if not seeds or not episodes:
        raise StudyDataError(
            f"no runs under {runs_root} for {', '.join(cases)}: run the grid first "
            "(python -m shipcolav grid)"
        )
    # Ties go to the larger episode count, so a short run is the one reported.
    common = max(episodes.items(), key=lambda item: (item[1], item[0]))[0]
    return Grid(None, tuple(range(max(seeds) + 1)), common,
                f"inferred from the runs under {runs_root}")


def _hyperparameters(run: Run) -> dict[str, Any]:
    # A field added after the reference runs counts as absent at its reference value, as in the
    # configuration hash (identity.HASH_OMITTED_AT).
    return {k: v for k, v in run.config.items() if k not in IDENTITY_FIELDS
            and not (k in identity.HASH_OMITTED_AT and v == identity.HASH_OMITTED_AT[k])}


def base_config_file(data_root: str | os.PathLike) -> Path:
    """config.json of the base network the transfer runs under ``data_root`` started from: the
    grid's own ``{data_root}/base/`` if it has one, else the checkpoint ``grid.json`` names (a
    quick or smoke profile transfers from the committed data/base/model.pt)."""
    data_root = Path(data_root)
    own = data_root / "base" / CONFIG_FILE
    manifest = data_root / GRID_FILE
    if not own.is_file() and manifest.is_file():
        try:
            checkpoint = json.loads(manifest.read_text(encoding="utf-8")).get("base_checkpoint")
        except (json.JSONDecodeError, UnicodeDecodeError):
            checkpoint = None
        if checkpoint:  # relative to data_root (stored_paths.relative_path), or older: absolute
            return resolve_path(checkpoint, data_root).parent / CONFIG_FILE
    return own


def load_study(data_root: str | os.PathLike = paths.DATA,
               cases: Sequence[str] = TARGET_CASES,
               configurations: Sequence[tuple[str, str]] = CONFIGURATIONS,
               grid: Grid | None = None, partial: bool = False,
               base_config_path: str | os.PathLike | None = None) -> Study:
    """Load and check every run of ``configurations`` in ``cases`` (see the module docstring).

    Args:
        data_root: the ``data/`` folder (``runs/``, ``base/``, optionally ``grid.json``).
        cases: target cases to load.
        configurations: (method, level) pairs to load.
        grid: the expected grid; None reads ``read_grid(data_root)``.
        partial: False: a missing or unfinished run is an error. True: a line lacking any seed
            (not started, not finished, unreadable) is left out whole and listed in
            ``Study.missing``; the lines complete over every seed are loaded.
        base_config_path: config.json of the base network the transfers started from (None:
            ``base_config_file(data_root)``).

    Raises:
        StudyDataError: listing every missing, incomplete, short or foreign run (with
            ``partial``: every short or foreign run, of complete and incomplete lines alike).
    """
    data_root = Path(data_root)
    runs_root = data_root / "runs"
    if grid is None:
        grid = read_grid(data_root)
    problems: list[str] = []
    base_config_path = (base_config_file(data_root) if base_config_path is None
                        else Path(base_config_path))
    base = _read_config(base_config_path)
    if base is None or "config_hash" not in base:
        problems.append(f"{base_config_path} is missing or unreadable: no base network to check "
                        "the transfer runs against")
        base = {}
    runs: dict[tuple[str, str, str], tuple[Run, ...]] = {}
    missing: dict[tuple[str, str, str], tuple[str, ...]] = {}
    ignored: list[str] = []
    for case in cases:
        for method, level in configurations:
            if (method, level) not in CONFIGURATIONS:
                raise ValueError(f"unknown configuration ({method!r}, {level!r})")
            present = _seed_dirs(runs_root, case, method, level)
            ignored += [str(present[s]) for s in sorted(set(present) - set(grid.seeds))]
            loaded, lacking = [], []
            for seed in grid.seeds:
                directory = run_dir(data_root, case, method, level, seed)
                name = run_label(case, method, level, seed)
                if not directory.is_dir():
                    lacking.append(f"{name} (not started)")
                    if not partial:
                        problems.append(f"{directory}: missing (seed {seed} of the grid)")
                    continue
                try:
                    run = load_run(directory)
                except IncompleteRunError as exc:
                    why = str(exc).removeprefix(f"{directory}: ").removeprefix(f"{directory}/")
                    lacking.append(f"{name} ({why})")
                    if not partial:
                        problems.append(str(exc))
                    continue
                if len(run.curve["reward"]) != grid.episodes:
                    problems.append(f"{directory}: {len(run.curve['reward'])} episodes, the grid "
                                    f"({grid.source}) expects {grid.episodes}")
                    continue
                loaded.append(run)
            problems += _hash_problems(case, method, level, loaded, grid, base)
            if lacking:
                missing[(case, method, level)] = tuple(lacking)
            runs[(case, method, level)] = tuple(loaded)
    # Every finished run is checked, those of incomplete lines too: a foreign run is an error.
    problems += _hyperparameter_problems([r for group in runs.values() for r in group])
    if problems:
        shown = problems[:60]
        more = f"\n  ... and {len(problems) - len(shown)} more" if problems[60:] else ""
        raise StudyDataError(
            f"{len(problems)} problem(s) with the stored runs; nothing was averaged:\n  "
            + "\n  ".join(shown) + more
        )
    runs = {key: group for key, group in runs.items() if key not in missing}
    curves = {key: np.stack([r.curve["reward"] for r in group]) for key, group in runs.items()}
    return Study(grid, curves, runs, base, tuple(ignored), missing)


def _hash_problems(case: str, method: str, level: str, loaded: list[Run], grid: Grid,
                   base: Mapping[str, Any]) -> list[str]:
    problems = []
    hashes = Counter(r.config_hash for r in loaded)
    if len(hashes) > 1:
        common = hashes.most_common(1)[0][0]
        problems += [f"{r.path}: config_hash {r.config_hash}, the other seeds of "
                     f"{case}/{method}/layers={level} have {common}"
                     for r in loaded if r.config_hash != common]
    for r in loaded:
        if method != "baseline" and base.get("config_hash") is not None:
            used = r.config.get("base_config_hash")
            if used != base["config_hash"]:
                problems.append(f"{r.path}: transferred from a base with config_hash {used}, "
                                f"data/base has {base['config_hash']}")
    return problems


def _hyperparameter_problems(runs: list[Run]) -> list[str]:
    if not runs:
        return []
    keys = [json.dumps(_hyperparameters(r), sort_keys=True) for r in runs]
    common_key = Counter(keys).most_common(1)[0][0]
    common = json.loads(common_key)
    problems = []
    for run, key in zip(runs, keys, strict=True):
        if key != common_key:
            mine = _hyperparameters(run)
            fields = sorted(k for k in set(mine) | set(common) if mine.get(k) != common.get(k))
            diffs = ", ".join(f"{k}={mine.get(k)!r} (grid: {common.get(k)!r})" for k in fields)
            problems.append(f"{run.path}: hyperparameters differ from the rest of the grid: "
                            f"{diffs}")
    return problems


def load_reading(name: str, partial: bool = False,
                 reference_root: str | os.PathLike | None = None) -> Study:
    """The study as reading ``name`` sees it (``shipcolav.readings``): the reading's own runs
    under ``data/readings/{name}/`` for the cases it retrains, and the reference's runs for the
    cases it cannot change (reused, not retrained). ``reference`` is ``load_study(data/)``.

    Raises:
        ValueError: an unknown reading (naming the known ones).
        StudyDataError: as ``load_study``, for either part.
    """
    from shipcolav import readings

    reference = Path(reference_root) if reference_root is not None else paths.PAPER_DATA
    definition = readings.get_reading(name)
    if definition is None:
        return load_study(reference, partial=partial)
    root = readings.results_root(name, reference)
    kept_base = reference / "base" / CONFIG_FILE if definition.base == "reference" else None
    grid = None if (root / GRID_FILE).exists() else read_grid(reference)
    if grid is not None:  # a reading with its own run length sets it
        grid = dataclasses.replace(
            grid, episodes=definition.apply({"episodes": grid.episodes})["episodes"])
    own = load_study(root, cases=definition.cases, partial=partial, base_config_path=kept_base,
                     grid=grid)
    own = dataclasses.replace(own, omitted=tuple(definition.omitted))
    reused = definition.reused_cases()  # not the omitted ones: a reading may skip a case
    if not reused:
        return own
    kept = load_study(reference, cases=reused, grid=own.grid, partial=partial)
    return Study(own.grid, {**kept.curves, **own.curves}, {**kept.runs, **own.runs}, own.base,
                 own.ignored + kept.ignored, {**kept.missing, **own.missing}, own.omitted)
