"""``python -m shipcolav study similarity``: the similarity study over any list of cases, trained,
measured and judged by the rule docs/record/imazu_study.md registers
(docs/guide/similarity_study.md), e.g.
``study similarity --cases my_cases/*.toml --seeds 1-5 --precision fp32 --out my_study``.

Every value is checked before anything is written (one ``error:`` line, exit 2): the cases (case
files, read and checked, or built-in cases by name; no name twice), the seeds, the precision
(``bf16`` needs a CPU with bf16 kernels), the base network (its config.json's precision must be the
study's), and ``--out``: outside data/, or one of a study's registered roots (``REGISTERED``)
with exactly that study's cases, seeds, precision, base network and episodes. Then it trains what
is missing (``cases_study.run``: a complete run with the expected configuration hash is skipped),
measures every situation whose runs are all complete (``cases_measures.measure``), analyses
(``cases_similarity.analyse``) and writes ``OUT/analysis.json`` (``summary``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.analysis import cases_bootstrap, cases_similarity, imazu_similarity
from shipcolav.analysis.cases_bootstrap import MEASURES, PRIMARY, TRANSFER_LINES
from shipcolav.analysis.estimates import Estimate, verdict_with_bound
from shipcolav.options import REQUIRED, option, positive_int, switch
from shipcolav.runs import atomic, results, stored_paths
from shipcolav.study import cases_study, population

ANALYSIS_FILE = "analysis.json"
BASES = {"bf16": paths.PAPER_DATA / "readings" / "bf16" / "base" / results.MODEL_FILE,
         "fp32": paths.PAPER_DATA / "base" / results.MODEL_FILE}
"""The default base network per precision: the ``bf16`` reading's (the Imazu study's) and the
reference's (the paper's base network, trained in fp32)."""


def _imazu(cases: tuple[str, ...]) -> cases_study.Spec:
    return cases_study.Spec(imazu_similarity.GRID.profile or "imazu", cases,
                            imazu_similarity.SEEDS, "bf16", BASES["bf16"],
                            doc=imazu_similarity.GRID.source)


POPULATION = cases_study.Spec(population.NAME, population.names(), population.SEEDS, "bf16",
                              population.BASE, doc=population.DOC,
                              equivalence_bound=population.EQUIVALENCE_BOUND,
                              groups=population.groups())

REGISTERED: dict[Path, cases_study.Spec] = {
    imazu_similarity.ROOT: _imazu(imazu_similarity.SITUATIONS),
    imazu_similarity.ROOT / "cpu_check": _imazu(("imazu-01",)),
    population.ROOT: POPULATION,
}
"""The registered roots under data/ and the study each holds (docs/record/imazu_study.md,
docs/record/imazu_study_cpu.md, docs/record/population_study.md; the population study's check
runs of another CPU kind, ``data/population/other_kinds/{slug}``, hold it too); no other folder
of data/ is written."""


class UsageError(ValueError):
    """Options the study cannot run with (exit status 2)."""


def registered(out: Path) -> cases_study.Spec | None:
    """The study registered at ``out`` (``REGISTERED``), if any."""
    if out.resolve().parent == population.OTHER_KINDS.resolve():
        return POPULATION
    return {root.resolve(): s for root, s in REGISTERED.items()}.get(out.resolve())


@dataclass(frozen=True, kw_only=True)
class SimilarityArgs:
    """Train, measure and judge the similarity study (docs/record/imazu_study.md's lines, measures
    and rule) over a list of cases: per case the baseline and five transfer lines from one base
    network, every seed; resumable (a complete run with the expected configuration hash is
    skipped). Writes OUT/runs/..., OUT/similarity.json and OUT/analysis.json
    (docs/guide/similarity_study.md)."""

    cases: tuple[str, ...] = option(REQUIRED, "case files FILE.toml (docs/guide/cases.md) or "
                                    "built-in cases by name (python -m shipcolav cases)",
                                    metavar="CASE")
    seeds: str = option("1-5", "seeds of every line: FIRST-LAST or a comma list (default: 1-5, "
                        "as registered)", metavar="SEEDS")
    out: Path = option(REQUIRED, "results root: a folder outside data/, or a study's registered "
                       "root (data/imazu)", metavar="DIR")
    precision: str = option("bf16", "bf16 (the registered study's; needs AMX-BF16 or "
                            "AVX512-BF16) or fp32 (any CPU); default: bf16", metavar="P")
    base: Path | None = option(None, "the base network every transfer starts from (default: the "
                               "bf16 reading's data/readings/bf16/base/model.pt for bf16, the "
                               "reference's data/base/model.pt for fp32)", metavar="PATH")
    episodes: int = option(cases_study.EPISODES, "episodes per run (default: 400, as "
                           "registered)", parse=positive_int, metavar="N")
    jobs: int = option(1, "runs trained in parallel (default: 1)", parse=positive_int,
                       metavar="J")


def _cases(texts: tuple[str, ...]) -> tuple[tuple[Any, ...], dict[str, dict[str, Any]]]:
    """The cases as the runs take them and the scripted checks generated files record."""
    from shipcolav.cases import case_files
    from shipcolav.sim.encounters import CaseSpec

    cases, checks = [], {}
    for text in texts:
        case = case_files.case_argument(text)  # a CaseError (ValueError) naming the file
        name = case.name if isinstance(case, CaseSpec) else str(case)
        if name in [c.name if isinstance(c, CaseSpec) else c for c in cases]:
            raise UsageError(f"--cases: {name!r} is named twice (by {text})")
        record = case_files.load_record(text) if isinstance(case, CaseSpec) else None
        if record is not None and isinstance(record.get("checks"), dict):
            checks[name] = record["checks"]
        cases.append(case)
    return tuple(cases), checks


def _base_precision(base: Path) -> str:
    try:
        config = json.loads((base.parent / results.CONFIG_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise UsageError(f"--base {base}: no readable config.json beside it (a base network "
                         "is a run's model.pt)") from None
    return str(config.get("config", {}).get("precision", "fp32"))


def _check_out(out: Path, spec: cases_study.Spec) -> None:
    if out.resolve().is_relative_to(paths.PAPER_DATA.resolve()):
        held = registered(out)
        if held is None:
            roots = ", ".join(stored_paths.relative_path(r, paths.REPO_ROOT) for r in REGISTERED)
            raise UsageError(f"--out {out} is inside {paths.PAPER_DATA}, whose studies are "
                             f"registered ({roots}); give a folder outside it")
        same = (spec.names, spec.seeds, spec.precision, spec.base.resolve(), spec.episodes) == (
            held.names, held.seeds, held.precision, held.base.resolve(), held.episodes)
        if not same:
            raise UsageError(f"--out {out} holds a registered study: it takes only that study's "
                             f"{len(held.names)} cases ({held.names[0]} ...), in order, seeds "
                             f"{', '.join(map(str, held.seeds))}, {held.precision}, the base "
                             f"{held.base} and {held.episodes} episodes")
    for parent in (out, *out.parents):
        if parent.exists():
            if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
                raise UsageError(f"--out {out}: {parent} is not a writable folder")
            return


def study_spec(args: SimilarityArgs) -> cases_study.Spec:
    """The study ``args`` describe, every value checked; nothing is written."""
    from shipcolav.study.grid_plan import parse_seeds

    if args.precision not in cases_study.PRECISIONS:
        raise UsageError(f"--precision {args.precision!r}: give bf16 or fp32")
    seeds = parse_seeds(args.seeds)
    cases, checks = _cases(args.cases)
    base = args.base or BASES[args.precision]
    if not base.is_file():
        raise UsageError(f"--base {base}: no such file")
    trained = _base_precision(base)
    if trained != args.precision:
        raise UsageError(f"--base {base} was trained in {trained}; a study in {args.precision} "
                         f"transfers from a base network trained in {args.precision} (default "
                         f"{BASES[args.precision]})")
    held = registered(args.out)
    spec = cases_study.Spec(held.name if held else f"the study of {args.out}", cases, seeds,
                            args.precision, base, args.episodes, checks=checks,
                            doc=held.doc if held else "",
                            equivalence_bound=held.equivalence_bound if held else None,
                            groups=held.groups if held else ())
    _check_out(args.out, spec)
    if args.precision == "bf16":
        from shipcolav.agent.bf16 import bf16_unavailable

        if (why := bf16_unavailable()) is not None and held is POPULATION:
            raise UsageError(f"the population study is registered in bf16: {why} "
                             f"({population.DOC})")
        if why is not None:
            raise UsageError(f"--precision bf16: {why}; run the study in fp32 (--precision fp32, "
                             "from an fp32 base network)")
    if held is POPULATION and (why := population.kind_error(args.out)) is not None:
        raise UsageError(f"--out {args.out}: {why}")
    return spec


def _estimate(e: Estimate) -> dict[str, Any]:
    def number(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    return {"value": number(e.value), "low": number(e.low), "high": number(e.high), "n": e.n,
            "verdict": e.verdict}


def _result(result: Any) -> dict[str, Any]:
    return {m: {"a": _estimate(r.a), "b": _estimate(r.b),
                "partial_mean": _estimate(r.partial_mean),
                "rho": {"/".join(ln): _estimate(e) for ln, e in r.rho.items()},
                "partial": {"/".join(ln): _estimate(e) for ln, e in r.partial.items()}}
            for m, r in result.measures.items()}


def summary(a: cases_similarity.Analysis, spec: cases_study.Spec) -> dict[str, Any]:
    """analysis.json: the verdicts (primary measure first; none while the study is incomplete),
    every line's rho, the sensitivity analyses, and per situation its gains and similarities."""
    import numpy as np

    sits = {}
    for s in a.situations:
        every = np.arange(s.base_auc.size)
        gains = {"/".join(ln): {"value": g.estimate, "low": g.low, "high": g.high}
                 for ln in TRANSFER_LINES if (g := a.gains.get((s.case, *ln))) is not None}
        sims = {m: {"/".join(ln): (v if math.isfinite(v := s.similarity(m, ln, every)) else None)
                    for ln in TRANSFER_LINES} for m in MEASURES}
        sits[s.case] = {"gain": gains, "similarity": sims, "n_frames": s.measures.n_frames,
                        "normalisable": s.measures.normalisable,
                        "descriptors": s.measures.descriptors.__dict__}
    primary = a.primary.measures[PRIMARY]
    b_verdict = primary.b.verdict
    extra: dict[str, Any] = {}
    if spec.equivalence_bound is not None:
        bound = spec.equivalence_bound
        b_verdict = verdict_with_bound(primary.b.low, primary.b.high, *primary.b90, bound)
        extra["equivalence"] = {
            "bound": bound, "rule": "docs/record/population_study.md, (b)",
            "b90": {m: list(r.b90) for m, r in a.primary.measures.items()},
            "b_verdict": {m: verdict_with_bound(r.b.low, r.b.high, *r.b90, bound)
                          for m, r in a.primary.measures.items()}}
    if spec.groups:
        extra["groups"] = {}
        for name, members in spec.groups:
            sits_in = [s for s in a.situations if s.case in members]
            result = cases_bootstrap.run(sits_in, a.primary.reps, a.primary.seed)
            extra["groups"][name] = {"cases": len(members), "measured": len(sits_in),
                                     "statistics": _result(result)}
    return {
        "what": "python -m shipcolav study similarity: the study's analysis by the rule "
                "docs/record/imazu_study.md registers (shipcolav.analysis.cases_similarity)",
        "cases": list(spec.names), "seeds": list(spec.seeds), "precision": spec.precision,
        "base": {"model": str(spec.base), "model_sha256": results.file_sha256(spec.base)},
        "n_runs": a.n_runs, "n_expected": a.n_expected, "complete": a.complete,
        "verdicts": ({"a": primary.a.verdict, "b": b_verdict} if a.complete
                     else "pending: the rule reads (a) and (b) once every run is in"),
        "bootstrap": {"reps": a.primary.reps, "seed": a.primary.seed},
        "primary": _result(a.primary), "sensitivity": _result(a.sensitivity),
        "sensitivity_situations": list(a.sensitivity.situations),
        "situations": sits, "undefined": list(a.undefined), "missing": list(a.missing),
        "cpus": {c: list(v) for c, v in a.cpus.items()}, **extra}


def run(args: SimilarityArgs) -> int:
    """The command (module docstring); exit status 0, or 1 where a run failed."""
    from shipcolav.study import cases_measures

    spec = study_spec(args)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    status = cases_study.run(spec, args.out, args.jobs)
    failed = [f"{label}: {s}" for label, s in status.items() if s.startswith("failed")]
    trained = sum(s == "trained" for s in status.values())
    print(f"runs: {len(status)}, {trained} trained, {len(status) - trained - len(failed)} "
          f"already complete, {len(failed)} failed", flush=True)
    for line in failed:
        print(line)
    cases_measures.measure(spec, args.out)
    a = cases_similarity.analyse(args.out, spec.design())
    atomic.write_json(args.out / ANALYSIS_FILE, summary(a, spec))
    r = a.primary.measures[PRIMARY]
    b_verdict = (verdict_with_bound(r.b.low, r.b.high, *r.b90, spec.equivalence_bound)
                 if spec.equivalence_bound is not None else r.b.verdict)
    verdicts = (f"(a) {r.a.verdict}, (b) {b_verdict}" if a.complete else
                "(a) and (b) pending until every run is in")
    print(f"{a.n_runs} of {a.n_expected} runs, {len(a.situations)} of {len(spec.names)} "
          f"situations measured: {verdicts}; wrote {args.out / ANALYSIS_FILE}")
    return 1 if failed else 0


@dataclass(frozen=True, kw_only=True)
class PopulationArgs:
    """Train, measure and judge the registered population study (docs/record/population_study.md):
    its 81 situations, seeds 1-5, in bf16, into data/population, on the study's CPU kind;
    resumable. --apart trains this CPU kind's check runs into data/population/other_kinds/."""

    apart: bool = option(False, "train this CPU kind's check runs, kept apart from the "
                         "study's (data/population/other_kinds/KIND)")
    jobs: int = option(1, "runs trained in parallel (default: 1)", parse=positive_int,
                       metavar="J")
    status: bool = switch("train nothing: print how many of the study's runs are in, the CPU "
                          "kind they were trained on, and whether this CPU may train the rest")


def population_status(out: Path) -> list[str]:
    """``study population --status``: the study's runs under ``out`` and whether this CPU may
    train the rest (``may_train``)."""
    from shipcolav.runs import provenance

    cases, checks = _cases(population.case_arguments())
    have, left = cases_study.todo(dataclasses.replace(POPULATION, cases=cases, checks=checks), out)
    kinds = population.stored_kinds(out)
    study_kind = (", ".join(provenance.kind_label(json.loads(k)) if k != "null" else "none recorded"
                            for k in sorted(kinds)) or "none yet: the first run fixes it")
    where = out.relative_to(paths.REPO_ROOT) if out.is_relative_to(paths.REPO_ROOT) else out
    return [f"{population.NAME}: {len(have)} of {len(have) + len(left)} runs complete under "
            f"{where}, {len(left)} to train", f"trained on: {study_kind}",
            may_train(out, provenance.machine_kind(), len(left))]


def may_train(out: Path, here: dict[str, Any], left: int) -> str:
    """Whether this CPU (machine kind ``here``) may train the ``left`` runs of the population
    study still missing under ``out``: it needs bf16, and the CPU-kind rule
    (``population.kind_error``) must let it."""
    from shipcolav.agent.bf16 import bf16_unavailable
    from shipcolav.runs import provenance

    why = bf16_unavailable() or population.kind_error(out, here)
    apart = " --apart" if out.resolve().parent == population.OTHER_KINDS.resolve() else ""
    may = (f"may not train it: {why}" if why is not None else
           f"may train it: python -m shipcolav study population{apart} --jobs 2" if left else
           "has nothing left to train")
    return f"this CPU ({provenance.kind_label(here)}) {may}"


def run_population(args: PopulationArgs) -> int:
    """``study population``: ``study similarity`` with the registered study's values."""
    from shipcolav.runs import provenance

    out = (population.OTHER_KINDS / population.kind_slug(provenance.machine_kind())
           if args.apart else population.ROOT)
    if args.status:
        print("\n".join(population_status(out)))
        return 0
    return run(SimilarityArgs(cases=population.case_arguments(), seeds="1-5", out=out,
                              precision="bf16", jobs=args.jobs))


def no_subcommand(_: None) -> int:
    """``python -m shipcolav study`` alone."""
    raise UsageError("study needs a subcommand: python -m shipcolav study similarity --help")


COMMANDS = {"study": (None, "a study over cases of one's own (study similarity --help)")}
SUBCOMMANDS = {"study": {"similarity": (SimilarityArgs, "the similarity study "
                                        "(docs/record/imazu_study.md's lines, measures and "
                                        "rule) over any list of cases"),
                         "population": (PopulationArgs, "the registered population study "
                                        "(docs/record/population_study.md)")}}
RUNS = {"study": no_subcommand, "study similarity": run, "study population": run_population}
"""The command as ``shipcolav.cli`` adds it to its ``COMMANDS``, ``SUBCOMMANDS`` and ``_RUNS``."""
