"""The registered population study (docs/record/population_study.md): the similarity study of
``shipcolav.study.similarity_study`` over 81 situations, 60 generated (``cases generate --n 60
--seed 2024``, the files under ``data/population/cases/``) and Imazu's 21 distinct ones, seeds 1-5,
in bf16 from the Imazu study's base network; and its CPU-kind rule.

Every run of the study is trained on one CPU kind (``provenance.machine_kind``), the kind of its
first run: ``data/population/runs/``. A run made on another kind is kept apart as a check, under
``data/population/other_kinds/{slug}/runs/`` (``kind_slug``), and never enters the verdicts.
``check_kind`` refuses to train into either folder on a CPU of the other kind, in one line.

    python -m shipcolav study population --jobs 2           # the study, on the study's kind
    python -m shipcolav study population --apart --jobs 2   # a check, on another kind

This module holds data and the rule; ``similarity_study`` registers the root and runs it.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.analysis import imazu_similarity
from shipcolav.runs import provenance, results

ROOT = paths.PAPER_DATA / "population"
CASES = ROOT / "cases"
OTHER_KINDS = ROOT / "other_kinds"
DOC = "docs/record/population_study.md"
NAME = "population (docs/record/population_study.md)"

GENERATOR_SEED = 2024
GENERATED = 60
"""Registered: ``python -m shipcolav cases generate --n 60 --seed 2024`` (generator version 1)."""
DUPLICATE = "imazu-08"
"""Left out: its geometry repeats imazu-05's (data/imazu.md, "Sources"), its Imazu runs too."""
IMAZU = tuple(s for s in imazu_similarity.SITUATIONS if s != DUPLICATE)
SEEDS = (1, 2, 3, 4, 5)
EQUIVALENCE_BOUND = 0.25
"""Registered: (b)'s 90 % interval inside +-0.25 reads "no depth-specific dependence"."""
REGISTRATION = ROOT / "registration.json"
"""The registration numbers (``population_numbers``), committed with the registration."""
BASE = imazu_similarity.BASE_CONFIG.parent / results.MODEL_FILE
"""The base network: the Imazu study's, the ``bf16`` reading's (trained on the Xeon)."""
GIF = ("generated-s2024-002", "finetune", "3", 1)
"""The GIF REPORT shows, fixed before any run: the first generated situation with three target
ships, finetuning 3 conv, seed 1, its final greedy episode."""


def generated_files(cases: Path = CASES) -> tuple[Path, ...]:
    """The registered generated case files, in index order."""
    return tuple(sorted(cases.glob(f"generated-s{GENERATOR_SEED}-*.toml")))


def names(cases: Path = CASES) -> tuple[str, ...]:
    """Every situation of the study, in the study's order: the generated, then Imazu's."""
    return tuple(p.stem for p in generated_files(cases)) + IMAZU


def groups(cases: Path = CASES) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The subsets reported beside the verdicts, not as verdicts: the generated situations and
    Imazu's."""
    return (("generated", tuple(p.stem for p in generated_files(cases))), ("imazu", IMAZU))


def case_arguments(cases: Path = CASES) -> tuple[str, ...]:
    """``study similarity --cases`` for the study: the generated files, then Imazu's names."""
    return tuple(str(p) for p in generated_files(cases)) + IMAZU


def kind_slug(machine: Mapping[str, Any]) -> str:
    """A folder name for a machine kind: "authenticamd-f23-m1-s2-avx2-avx2"."""
    cpu, isa = machine.get("cpu") or {}, machine.get("isa") or {}
    parts = (cpu.get("vendor", "unknown"), f"f{cpu.get('family', '?')}",
             f"m{cpu.get('model', '?')}", f"s{cpu.get('stepping', '?')}",
             isa.get("onednn", "?"), isa.get("aten", "?"))
    return "-".join(str(p) for p in parts).lower()


def stored_kinds(root: Path) -> Counter[str]:
    """How many runs under ``root/runs`` each machine kind made (config.json's ``machine``, as
    JSON; "null" where a run records none)."""
    kinds: Counter[str] = Counter()
    for config in sorted((root / "runs").glob(f"**/{results.CONFIG_FILE}")):
        machine = json.loads(config.read_text(encoding="utf-8")).get("machine")
        kinds[json.dumps(machine, sort_keys=True)] += 1
    return kinds


def kind_error(out: Path, here: Mapping[str, Any] | None = None) -> str | None:
    """Why this CPU may not train into ``out`` (``ROOT`` or ``OTHER_KINDS/{slug}``), or None."""
    here = dict(here if here is not None else provenance.machine_kind())
    mine = json.dumps(here, sort_keys=True)
    out = out.resolve()
    if out.parent == OTHER_KINDS.resolve():
        if out.name != kind_slug(here):
            return (f"{out} holds the check runs of another CPU kind; this CPU's are "
                    f"{OTHER_KINDS / kind_slug(here)}")
        made = stored_kinds(ROOT)
        if set(made) == {mine}:
            return (f"this CPU ({provenance.kind_label(here)}) is the study's own kind: train "
                    f"into {ROOT}")
        return None
    made = stored_kinds(out)
    others = [k for k in made if k != mine]
    if others:
        theirs = provenance.kind_label(json.loads(others[0]))
        return (f"{out}'s runs were trained on {theirs}; this CPU is "
                f"{provenance.kind_label(here)}, whose runs are kept apart as a check "
                f"(--apart: {OTHER_KINDS / kind_slug(here)}; {DOC}, 'One CPU kind')")
    return None


def kind_problems(root: Path = ROOT) -> list[str]:
    """What breaks the CPU-kind rule in the stored study (empty: nothing): runs of more than one
    kind, or of no recorded kind, under ``root/runs``; check runs under ``other_kinds/{slug}``
    of another kind than their folder names, or of the study's own kind."""
    problems = []
    study = stored_kinds(root)
    if len(study) > 1:
        problems.append(f"{root / 'runs'} holds runs of {len(study)} CPU kinds: "
                        + "; ".join(f"{n} of {k}" for k, n in sorted(study.items())))
    if "null" in study:
        problems.append(f"{root / 'runs'}: {study['null']} runs record no machine kind")
    for folder in sorted((root / OTHER_KINDS.name).glob("*")):
        for kind, n in stored_kinds(folder).items():
            machine = json.loads(kind)
            if machine is None or kind_slug(machine) != folder.name:
                problems.append(f"{folder}: {n} runs of another kind than {folder.name}")
            elif kind in study:
                problems.append(f"{folder}: {n} runs of the study's own kind")
    return problems
