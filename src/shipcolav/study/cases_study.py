"""The runs of a similarity study over a list of cases, resumably (docs/record/imazu_study.md
registers what one runs; ``python -m shipcolav study similarity`` is its command).

A study (``Spec``): its cases (built-in situations by name, case files by their checked
description), its seeds, its precision and the base network every transfer starts from. Per case
it trains the six ``LINES`` (the baseline, finetuning 1 conv: the shallow control, and the deep
lines) for every seed, at the reference's schedule (400 episodes unless ``episodes``) in the
study's precision: the ``bf16`` reading's settings for bf16, the reference's for fp32, which
differ only in the precision. Runs are stored as the grid stores them
(``ROOT/runs/{case}/{method}/layers={L}/seed={S}``), each configuration recording its case by
name and by its description (``DQNConfig.case_spec``), so a run is keyed by its geometry.

Resumable as the grid is: a run whose ``result.json`` exists with the configuration hash expected
is skipped; any other run directory is retrained. Runs go out in parallel on joblib's ``loky``
(one run per core, one torch thread each); a failed run is reported and does not stop the others.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shipcolav.analysis import cases_similarity, load
from shipcolav.analysis.cases_bootstrap import LINES
from shipcolav.runs import results
from shipcolav.sim.encounters import CaseSpec

PRECISIONS = {"bf16": "bf16", "fp32": "reference"}
"""Precision -> the reading whose settings a study's runs take (``shipcolav.readings``)."""
EPISODES = 400
"""The registered schedule's episodes per run."""


@dataclass(frozen=True)
class Spec:
    """A similarity study: what to train and measure.

    ``cases``: built-in case names or case files' checked descriptions (``case_files.load_toml``);
    ``checks``: case name -> the scripted checks a generated file records (``[generator.checks]``),
    where it has them; ``learning_starts`` None: the reference's 300."""

    name: str
    cases: tuple[str | CaseSpec, ...]
    seeds: tuple[int, ...]
    precision: str
    base: Path
    episodes: int = EPISODES
    learning_starts: int | None = None
    lines: tuple[tuple[str, str], ...] = LINES
    checks: dict[str, dict[str, Any]] = field(default_factory=dict, compare=False)
    doc: str = ""
    """Where the study is registered (its grid's ``source``; default: its name)."""
    equivalence_bound: float | None = None
    """Where the study registers one: (b) is read with it (``estimates.verdict_with_bound``)."""
    groups: tuple[tuple[str, tuple[str, ...]], ...] = ()
    """Named subsets of the cases whose statistics are reported beside the verdicts, not as
    verdicts (the population study's Imazu-only and generated-only results)."""

    @property
    def names(self) -> tuple[str, ...]:
        """The cases' names, in order (the run directories' and the analysis's)."""
        return tuple(c if isinstance(c, str) else c.name for c in self.cases)

    def scenario(self, name: str) -> str | CaseSpec:
        """What ``ShipEnv(case=...)`` is given for the case ``name``."""
        return self.cases[self.names.index(name)]

    def design(self) -> cases_similarity.Design:
        """The analysis's view of the study (``cases_similarity.Design``)."""
        grid = load.Grid(self.name, self.seeds, self.episodes, self.doc or self.name)
        return cases_similarity.Design(self.names, grid, self.base.parent / results.CONFIG_FILE)


def planned(spec: Spec) -> list[Any]:
    """Every run's ``DQNConfig`` (the precision's reading's settings), case by case."""
    from shipcolav.runs.run_config import DQNConfig
    from shipcolav.sim import encounters

    schedule: dict[str, Any] = {"episodes": spec.episodes, "reading": PRECISIONS[spec.precision]}
    if spec.precision == "bf16":
        schedule["precision"] = "bf16"
    if spec.learning_starts is not None:
        schedule["learning_starts"] = spec.learning_starts
    out = []
    for case in spec.cases:
        name, case_spec = encounters.config_case(case)
        described = {} if isinstance(case, str) else {"case_spec": case_spec}
        out += [DQNConfig(case=name, method=method, level=level, seed=seed,
                          checkpoint=None if method == "baseline" else str(spec.base),
                          **described, **schedule)
                for method, level in spec.lines for seed in spec.seeds]
    return out


def prepared_plan(spec: Spec) -> list[Any]:
    """``planned``'s configurations as they are trained and hashed: each transfer run carrying
    the base network's configuration hash (read from the checkpoint once; ``train`` checks it
    again against the checkpoint)."""
    from shipcolav.agent.checkpoint import prepare_config

    plan, base_hash = [], None
    for cfg in planned(spec):
        if cfg.checkpoint is not None and base_hash is None:
            base_hash = prepare_config(cfg).base_config_hash
        plan.append(cfg if cfg.checkpoint is None
                    else dataclasses.replace(cfg, base_config_hash=base_hash))
    return plan


def done(run_path: Path, expected: str) -> bool:
    """Whether ``run_path`` holds a complete run of the configuration hash ``expected``."""
    try:
        stored = json.loads((run_path / results.RESULT_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return stored.get("config_hash") == expected


def todo(spec: Spec, out: Path) -> tuple[list[Any], list[Any]]:
    """(the runs of ``spec`` complete under ``out``, those still to train), as prepared."""
    from shipcolav.runs.run_config import config_hash

    have, left = [], []
    for cfg in prepared_plan(spec):
        run_path = results.run_dir(out, cfg.case, cfg.method, cfg.level, cfg.seed)
        (have if done(run_path, config_hash(cfg)) else left).append(cfg)
    return have, left


def _train_one(cfg: Any, out: Path) -> tuple[str, str]:
    from shipcolav.agent.dqn import train

    label = results.run_label(cfg.case, cfg.method, cfg.level, cfg.seed)
    try:
        train(cfg, out, progress=False)
    except Exception as exc:  # reported, the others go on  # noqa: BLE001
        return label, f"failed: {type(exc).__name__}: {exc}"
    return label, "trained"


def run(spec: Spec, out: Path, jobs: int = 1) -> dict[str, str]:
    """Train every run of ``spec`` not yet complete under ``out``; returns label -> status
    (``done`` when skipped, ``trained``, or ``failed: ...``)."""
    from joblib import Parallel, delayed

    have, left = todo(spec, out)
    status = {results.run_label(c.case, c.method, c.level, c.seed): "done" for c in have}
    out.mkdir(parents=True, exist_ok=True)
    for label, outcome in Parallel(n_jobs=jobs, backend="loky")(
            delayed(_train_one)(cfg, out) for cfg in left):
        status[label] = outcome
    return status
