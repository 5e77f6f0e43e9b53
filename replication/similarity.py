"""Case-pair similarity, measured, against what transfers (§5.1-5.2's explanation).

Reads ``data/similarity/measures.json`` (written by ``python -m shipcolav.study.probing measure``
from the regenerated, verified baseline networks; see ``shipcolav.study.probing``) and the stored
runs, and writes REPORT.md's similarity appendix (``docs/report/similarity_pairs.md``, between
``MARKERS``), the verdicts in REPORT.md itself (``MARKERS_REPORT``) and the figures:

* ``figures/similarity_cka.png``: linear CKA per layer and case, base network vs the case's
  baselines, with the ceiling (two base-case seeds) and the floor (two initialisations);
* ``figures/similarity_gain.png``: per transfer line, the AUC gain over the baseline (95 % CI)
  against the CKA of the deepest transferred layer, over the four cases, with Spearman's rho;
* ``figures/similarity_gain_{reading}.png``: the same per reading with runs (its gains, the
  reference's similarity: its own networks are not regenerated).

A baseline network that is not (yet) regenerated and verified is listed by name in the section;
by default the script then fails (exit 1), ``--partial`` writes the section over the seeds
measured, saying which.

    python replication/similarity.py [--figures DIR] [--partial]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from shipcolav import architecture, paths
from shipcolav.analysis import load, robustness, similarity, similarity_measures
from shipcolav.analysis.estimates import Estimate
from shipcolav.analysis.similarity_measures import MEASURE_LAYERS, SHARED_INIT_SEED
from shipcolav.architecture import BASELINE_LEVEL
from shipcolav.report import markdown, plotting, sections
from shipcolav.runs import results
from shipcolav.sim.cases import BASE_CASE, TARGET_CASES, case_in_text, case_label

MARKERS_REPORT = ("<!-- similarity_verdicts: begin (written by replication/similarity.py) -->",
                  "<!-- similarity_verdicts: end -->")
MARKERS = ("<!-- similarity: begin (written by replication/similarity.py) -->",
           "<!-- similarity: end -->")
LAYER_LABELS = {"conv1": "conv1", "conv2": "conv2", "conv3": "conv3", "conv4": "conv4",
                "head": "head (2 fc)"}
CASE_COLOURS = {"case1": "#E69F00", "case2": "#56B4E9", "case3": "#009E73", "case4": "#D55E00"}


def fmt(x: float, digits: int = 2) -> str:
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text  # no "-0.00"


def fmt_ci(e: Estimate, digits: int = 2) -> str:
    """"value [low, high]" for an interval, "value (min-max)" for a range."""
    if not math.isfinite(e.low):
        return fmt(e.value, digits)
    if e.kind == "range":
        return f"{fmt(e.value, digits)} ({fmt(e.low, digits)}-{fmt(e.high, digits)})"
    return f"{fmt(e.value, digits)} [{fmt(e.low, digits)}, {fmt(e.high, digits)}]"


# --- The figures -----------------------------------------------------------------------------


def figure_cka(m: similarity_measures.Measures, figures: Path) -> list[Path]:
    fig, axes = plt.subplots(1, len(TARGET_CASES), sharey=True,
                             figsize=(plotting.WIDTH_DOUBLE, 2.9))
    x = np.arange(len(MEASURE_LAYERS))
    for ax, case in zip(axes, TARGET_CASES, strict=True):
        rows = [similarity_measures.layer_cka(m, case, layer) for layer in MEASURE_LAYERS]
        for k, r in enumerate(rows):
            others = [v for s, v in r.per_seed.items() if s != SHARED_INIT_SEED]
            ax.scatter(np.full(len(others), k) + np.linspace(-0.12, 0.12, len(others)), others,
                       s=5, color="0.6", zorder=1)
        ax.plot(x, [r.shared_init for r in rows], "x", color="0.3", ms=4, lw=0,
                label=f"base vs baseline seed {SHARED_INIT_SEED} (same "
                      "initialisation)")
        ax.plot(x, [r.base.value for r in rows], "o-", color="k", ms=3.5,
                label="base vs case baselines (mean; grey: each seed)")
        ax.plot(x, [r.within.value for r in rows], "s--", color="#0072B2", ms=3, lw=1,
                label="case baseline vs case baseline")
        ax.plot(x, [r.ceiling for r in rows], "^:", color="#009E73", ms=3.5, lw=1,
                label="ceiling: base seed 0 vs base seed 1")
        ax.plot(x, [r.floor.value for r in rows], "v:", color="#D55E00", ms=3.5, lw=1,
                label="floor: initialisation vs initialisation")
        ax.set_xticks(x, [LAYER_LABELS[lay].split(" ")[0] for lay in MEASURE_LAYERS],
                      fontsize=6, rotation=45)
        ax.set_title(case_label(case))
        ax.set_ylim(0, 1.02)
    axes[0].set_ylabel("linear CKA on the case's probe frames")
    handles, legend_labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, legend_labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return plotting.save(fig, "similarity_cka", figures)


def figure_gain(sg: similarity.SimilarityGain, name: str, title: str,
                figures: Path) -> list[Path]:
    lines = [(method, level) for method in ("finetune", "feature_extraction")
             for level in architecture.METHOD_LEVELS[method]]
    fig, axes = plt.subplots(2, 5, figsize=(plotting.WIDTH_DOUBLE, 3.9), sharey="row")
    for ax in axes.flat:
        ax.set_visible(False)
    for method_row, method in enumerate(("finetune", "feature_extraction")):
        for col, (m_, level) in enumerate([ln for ln in lines if ln[0] == method]):
            ax = axes[method_row, col]
            ax.set_visible(True)
            ax.axhline(0.0, color="0.6", lw=0.7)
            for p in sg.points:
                g = p.gain
                if (g.method, g.level) != (m_, level):
                    continue
                ax.errorbar(p.similarity, g.estimate, yerr=[[g.estimate - g.low],
                                                            [g.high - g.estimate]],
                            fmt="o", ms=4, color=CASE_COLOURS[g.case], lw=0.9,
                            label=case_in_text(g.case))
            r = sg.rho[(m_, level)]
            ax.set_title(f"{architecture.label(m_, level)}\nrho = {fmt(r.value)} "
                         f"[{fmt(r.low)}, {fmt(r.high)}]", fontsize=7)
            ax.set_xlabel(f"CKA at {similarity.TRANSFERRED_LAYER[level]}", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.xaxis.set_major_locator(MaxNLocator(3))
        axes[method_row, 0].set_ylabel("AUC gain over baseline", fontsize=7)
    handles, legend_labels = [], []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in legend_labels:
                handles.append(h)
                legend_labels.append(lab)
    order = sorted(range(len(legend_labels)), key=lambda i: legend_labels[i])
    axes[1, 4].set_visible(True)
    axes[1, 4].axis("off")
    axes[1, 4].legend([handles[i] for i in order], [legend_labels[i] for i in order], loc="center",
                      fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    return plotting.save(fig, name, figures)


# --- The section ------------------------------------------------------------------------------


def provenance(m: similarity_measures.Measures) -> str:
    ceiling = m.regenerated.get(
        results.run_label(BASE_CASE, "baseline", BASELINE_LEVEL, m.ceiling_seed), {})
    per_case = ", ".join(f"{case}: {len(m.seeds[case])} of {len(m.expected_seeds)}"
                         for case in TARGET_CASES)
    sha_checked = sum(1 for e in m.regenerated.values()
                      if e["verified"] and e["stored_model_sha256"] is not None)
    lines = [
        "- **Networks**: the base network (`data/base/model.pt`, base seed 0, committed) and, "
        "regenerated by `python -m shipcolav.study.probing regenerate` from each stored run's "
        "config.json (the networks are not committed), each case's baseline networks and base "
        f"seed {m.ceiling_seed}. Verified bit-identical to the stored runs: curve.csv byte for "
        "byte, the greedy episode exactly, and the sha256 of model.pt, written as the grid "
        "wrote it (with the version-1 configuration hash the run carried when trained: the runs "
        "were re-keyed to version 2 afterwards, their uncommitted model.pt files not), equal to "
        f"the stored result.json's model_sha256 ({sha_checked} networks; base seed "
        f"{m.ceiling_seed}'s stored result.json predates that field, so curve and greedy episode "
        "only"
        + (" - verified" if ceiling.get("verified") else " - NOT verified") + "). "
        f"Baseline seeds measured per case: {per_case}.",
        f"- **Shared initialisation**: base seed 0 and every case's baseline seed "
        f"{SHARED_INIT_SEED} start from the same untrained weights (a run's seed seeds "
        "its initialisation), so their similarity is partly that common start. The base network "
        "is compared with the other nine baseline seeds; seed "
        f"{SHARED_INIT_SEED} is shown apart. Every other pair here (ceiling, floor, "
        "baseline vs baseline) starts from two different initialisations.",
    ]
    if not m.complete:
        lines.append("- **Not measured (not yet regenerated and verified)**, baseline seeds: "
                     + "; ".join(f"{case} " + ", ".join(str(s) for s in m.missing[case])
                                 for case in TARGET_CASES if m.missing[case])
                     + " (runs `{case}/baseline/layers=0/seed={s}`).")
    lines.append(
        f"- **Probe set** of each case: {m.probe['size']} distinct frames, in this order: the "
        "decisions of every stored greedy episode of the case (all 100 runs, baselines first), "
        "the base network's own zero-shot episode, then uniform random episodes (numpy seed "
        f"{m.probe['seed']}) until {m.probe['size']} frames are found. Frame counts: "
        + "; ".join(f"{c}: " + ", ".join(f"{k} {v}" for k, v in _source_counts(m, c).items())
                    for c in TARGET_CASES) + ".")
    return "\n".join(lines)


def _source_counts(m: similarity_measures.Measures, case: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    for s in m.cases[case].sources:
        key = s.split(" ")[0]
        counts[key] = counts.get(key, 0) + 1
    return counts


def behaviour_table(m: similarity_measures.Measures
                    ) -> tuple[str, dict[str, similarity_measures.Behaviour]]:
    rows = {case: similarity_measures.behaviour(m, case) for case in TARGET_CASES}
    header = ["case", "base network zero-shot", "random policy", "scripted policy",
              "zero-shot, normalised", "agreement with baselines: all frames", "greedy frames",
              "baseline vs baseline", "untrained vs baseline"]
    return markdown.table(header, [
        [case_in_text(case), f"{b.zero_shot_outcome}, {b.zero_shot_return:.0f}",
         f"{b.random_return:.0f}", f"{b.scripted_return:.0f} ({b.scripted_policy})",
         f"{b.zero_shot_normalised:.2f}", fmt_ci(b.agreement_base),
         fmt_ci(b.agreement_base_greedy), fmt_ci(b.agreement_within), fmt_ci(b.agreement_init)]
        for case, b in rows.items()]), rows


def cka_table(m: similarity_measures.Measures
              ) -> tuple[str, dict[tuple[str, str], similarity_measures.LayerCKA]]:
    rows = {(case, layer): similarity_measures.layer_cka(m, case, layer)
            for case in TARGET_CASES for layer in MEASURE_LAYERS}
    shared = SHARED_INIT_SEED
    header = ["case", "layer", "base vs baselines [95 % CI]", "ceiling: base s0 vs s1",
              "floor: init vs init [95 % CI]", "baseline vs baseline (range)",
              "base vs init [95 % CI]", "(base - floor) / (ceiling - floor)",
              f"base vs baseline s{shared} (same init)"]
    return markdown.table(header, [
        [case_in_text(case), LAYER_LABELS[layer], fmt_ci(r.base, 3), fmt(r.ceiling, 3),
         fmt_ci(r.floor, 3), fmt_ci(r.within, 3), fmt_ci(r.base_init, 3), fmt(r.relative),
         fmt(r.shared_init, 3)]
        for (case, layer), r in rows.items()]), rows


def ordering(behaviours: dict[str, similarity_measures.Behaviour],
             ckas: dict[tuple[str, str], similarity_measures.LayerCKA]) -> str:
    measures = {"zero-shot normalised return": {c: b.zero_shot_normalised
                                                for c, b in behaviours.items()},
                "action agreement (all frames)": {c: b.agreement_base.value
                                                  for c, b in behaviours.items()}}
    for layer in MEASURE_LAYERS:
        measures[f"CKA at {LAYER_LABELS[layer]}"] = {c: ckas[(c, layer)].base.value
                                                      for c in TARGET_CASES}
    out = []
    for name, values in measures.items():
        if not all(math.isfinite(v) for v in values.values()):
            out.append([name, "not every case measured", "n/a"])
            continue
        ranked = " > ".join(c.replace("case", "") for c in
                            sorted(values, key=lambda c: -values[c]))
        out.append([name, ranked, fmt(similarity_measures.rank_against_paper(values))])
    return markdown.table(["measure", "most to least similar", "rho with the paper's order"], out)


def gain_table(sg: similarity.SimilarityGain) -> str:
    points = {(p.gain.case, p.gain.method, p.gain.level): p for p in sg.points}
    out = []
    for (method, level), r in sg.rho.items():
        cells = []
        for case in TARGET_CASES:
            p = points.get((case, method, level))
            cells.append("pending" if p is None else
                         f"{fmt(p.similarity, 3)}, {p.gain.estimate:.0f} [{p.gain.low:.0f}, "
                         f"{p.gain.high:.0f}]")
        out.append([architecture.label(method, level), similarity.TRANSFERRED_LAYER[level], *cells,
                    f"{fmt(r.value)} [{fmt(r.low)}, {fmt(r.high)}]"])
    return markdown.table(["line", "layer", *(f"{case_in_text(c)}: CKA, gain [95 % CI]"
                                              for c in TARGET_CASES), "rho [95 % bootstrap CI]"],
                          out)


def verdict_lines(sg: similarity.SimilarityGain) -> str:
    deep = ", ".join(f"{architecture.label(m, lv)}" for m, lvs in similarity.DEEP_LEVELS.items()
                     for lv in lvs)
    return (f"- **Deep lines** ({deep}): mean rho {fmt_ci(sg.deep)}; **shallow lines** (1 and 2 "
            f"conv, both methods): mean rho {fmt_ci(sg.shallow)}; deep minus shallow "
            f"{fmt_ci(sg.deep_minus_shallow)}.\n"
            f"- **Verdict** on §5.2's \"deeper layers transfer well when similarity is high and "
            f"badly when it is low\": **{sg.verdict}** (supported: the 95 % interval of the deep "
            "lines' mean rho lies above 0; contradicted: below 0; the rule was written before "
            "the measures existed, `shipcolav.analysis.similarity.similarity_gain`).")


def sensitivity(subsets: dict[str, similarity_measures.Measures], loaded: load.Study) -> str:
    """The verdict again with CKA measured on one part of the probe sets only."""
    out = []
    for name, measures in subsets.items():
        sg = similarity.similarity_gain(measures, loaded)
        out.append(f"{name} frames only: deep lines' mean rho {fmt_ci(sg.deep)}, verdict "
                   f"**{sg.verdict}**")
    return ("- **Sensitivity to the probe frames** (the cases' probe sets mix trained-policy and "
            "random frames in different proportions, listed above): with CKA on "
            + "; on ".join(out) + ".")


def headroom(m: similarity_measures.Measures, loaded: load.Study,
             ckas: dict[tuple[str, str], similarity_measures.LayerCKA]) -> str:
    """Post hoc: the baselines' own level per case against the measured similarity."""
    if any((c, "baseline", "0") not in loaded.curves for c in TARGET_CASES):
        return ""
    level = {c: similarity.baseline_level(m, loaded, c) for c in TARGET_CASES}
    levels = [level[c] for c in TARGET_CASES]
    rho = {lay: similarity_measures.spearman([ckas[(c, lay)].base.value for c in TARGET_CASES],
                                             levels)
           for lay in MEASURE_LAYERS}
    rhos = ", ".join(f"{lay} {fmt(r)}" for lay, r in rho.items())
    return ("- **Post hoc, not part of the rule**: a gain is measured against the case's own "
            "baseline, and the baselines' mean normalised AUC is "
            + ", ".join(f"{case_in_text(c)} {level[c]:.2f}" for c in TARGET_CASES)
            + f"; Spearman's rho of that level with the CKA, over the cases: {rhos}. A positive "
            "rho here says the cases most similar to the base case are those where learning "
            "from scratch goes best, which leaves a transfer less room to gain: a possible "
            "reading of a negative similarity-gain rho, not tested here.")


def section(m: similarity_measures.Measures, loaded: load.Study,
            by_reading: dict[str, load.Study],
            subsets: dict[str, similarity_measures.Measures] | None = None
            ) -> tuple[str, dict[str, similarity.SimilarityGain]]:
    """REPORT.md's similarity appendix and the similarity-gain results per reading;
    ``subsets``: the measures with CKA on parts of the probe sets (``PROBE_SUBSETS``)."""
    btable, behaviours = behaviour_table(m)
    ctable, ckas = cka_table(m)
    sgs = {"reference": similarity.similarity_gain(m, loaded)}
    for name, reading_study in by_reading.items():
        sgs[name] = similarity.similarity_gain(m, reading_study)
    sg = sgs["reference"]
    floors = [ckas[(c, lay)].floor.value for c in TARGET_CASES
              for lay in ("conv1", "conv2", "conv3")]
    low_floor, high_floor = min(floors), max(floors)
    parts = [
        "## Similarity: does case-pair similarity predict what transfers?",
        "",
        "§5 explains every result by the similarity of a target case to the base case (cases 1 "
        "and 2 high, case 3 lower, case 4 lowest) and by which layers carry general or specific "
        "features, but never measures similarity. Here it is measured, behaviourally and per "
        "layer, between the base network and each case's from-scratch baselines, and set "
        "against the gains of the stored runs (`shipcolav.analysis.similarity`, "
        "`replication/similarity.py`).",
        "",
        provenance(m),
        "",
        "### Behavioural similarity",
        "",
        "The base network's greedy episode in each case (zero-shot, before any training there), "
        "against the uniform random policy (mean of 200 episodes) and the better of two scripted "
        "policies that read the true state (25 deg to starboard or to port first, then the "
        "action that ends nearest the waypoint without collision two decisions ahead: the better "
        "one, because which side is right depends on the case); normalised = (return - random) "
        "/ (scripted - random). Agreement: the fraction of the case's probe frames on which the "
        "base network's greedy action is a baseline's, mean over the compared baseline seeds "
        "[95 % CI]; \"greedy frames\" counts only the frames along stored greedy episodes; the "
        "last two columns are the references, mean (smallest-largest) over every pair: two "
        "baselines of the case, and an untrained initialisation against a baseline of another "
        "seed (chance; 1/7 = 0.14 for uniform actions).",
        "",
        btable,
        "",
        "### Representational similarity: linear CKA per layer",
        "",
        "Linear CKA (Kornblith et al. 2019) of each layer's activations (conv layers after their "
        "ReLU; the head: its value and advantage outputs) on the case's probe frames. Ceiling: "
        "two networks trained in the base case (seeds 0 and 1); floor: two untrained "
        "initialisations (seed pairs " + ", ".join(f"{a}-{b}" for a, b in m.floor_pairs)
        + f"). Two untrained initialisations already reach CKA {low_floor:.2f}-{high_floor:.2f} "
        "at conv1-conv3, so there the informative range is the narrow one between floor and "
        "ceiling: the relative column.",
        "",
        ctable,
        "",
        "![CKA per layer](figures/similarity_cka.png)",
        "",
        "Does each measure order the cases as §5 says (1 and 2 most similar, then 3, then 4)?",
        "",
        ordering(behaviours, ckas),
        "",
        "### Similarity against gain",
        "",
        "Per transfer line: the AUC gain over the case's baseline (difference of the seed means, "
        "Welch 95 % CI, as `shipcolav.analysis.robustness.gains`) against the CKA at the deepest "
        "layer "
        "the line transfers (conv n; the head for 4 conv + 2 fc), over the four cases. rho: "
        "Spearman over the four cases, with a 95 % bootstrap interval over seeds (each line's "
        f"seeds, and each case's baseline seeds jointly for their AUC and their network's CKA; "
        f"{similarity.BOOTSTRAP_REPS} resamples). With four cases a rho takes only the values "
        "-1, -0.8, ..., 1, and the interval covers seed noise, not the choice of the cases.",
        "",
        gain_table(sg),
        "",
        verdict_lines(sg),
    ]
    if subsets:
        parts.append(sensitivity(subsets, loaded))
    note = headroom(m, loaded, ckas)
    if note:
        parts.append(note)
    parts += ["", "![Similarity against gain](figures/similarity_gain.png)"]
    lacking = [x for x in sg.missing if "runs not in data" in x]
    if lacking:
        parts += ["", "Left out (runs not in data/): " + "; ".join(lacking) + "."]
    for name, other in sgs.items():
        if name == "reference":
            continue
        lacking = [x for x in other.missing if "runs not in data" in x]
        parts += [
            "", f"**Reading `{name}`** (its gains; the reference's similarity, since its own "
            "networks are not regenerated): deep lines' mean rho "
            f"{fmt_ci(other.deep)}, shallow {fmt_ci(other.shallow)}; verdict "
            f"**{other.verdict}**; `figures/similarity_gain_{name}.png`"
            + (f". Lines still training, left out: {len(lacking)}" if lacking else "") + ".",
        ]
    return "\n".join(parts), sgs


def report_verdicts(sgs: dict[str, similarity.SimilarityGain]) -> str:
    """REPORT.md's lines on the four cases: the reference's verdict, each other reading's, and
    the figure (the measures and every line: the appendix)."""
    others = "; ".join(f"`{name}`: **{sg.verdict}**" for name, sg in sgs.items()
                       if name != "reference")
    return "\n".join([
        "### The paper's four cases",
        "",
        "Per transfer line, Spearman's rho over the four cases of its AUC gain over the "
        "baseline against the CKA of the deepest layer it transfers, between the base network "
        "and the case's baselines ([the measures, every line and the sensitivity "
        "analyses](docs/report/similarity_pairs.md)).",
        "",
        verdict_lines(sgs["reference"]),
        f"- **Other readings** (their gains, the reference's similarity): {others}.",
        "",
        "![Similarity against gain](figures/similarity_gain.png)",
    ])


def main(argv: list[str] | None = None) -> None:
    parser = plotting.arguments(__doc__, data=False)  # the paper's data/ and its readings
    parser.add_argument("--partial", action="store_true",
                        help="write the section over the baseline seeds measured so far, "
                             "listing the missing ones, instead of failing")
    args = parser.parse_args(argv)
    try:
        m = similarity_measures.read_measures(strict=not args.partial)
    except similarity_measures.MeasuresError as exc:
        sys.exit(f"similarity: {exc}")
    try:
        loaded = load.load_study(paths.PAPER_DATA, partial=True)
        names = [n for n in robustness.readings_with_runs() if n != "reference"]
        by_reading = robustness.load_readings(names)
    except (load.StudyDataError, ValueError) as exc:
        sys.exit(f"similarity: cannot load the runs:\n{exc}")
    subsets = {name: similarity_measures.read_measures(subset=name, strict=not args.partial)
               for name in similarity_measures.PROBE_SUBSETS}
    text, sgs = section(m, loaded, by_reading, subsets)
    written = figure_cka(m, args.figures)
    written += figure_gain(sgs["reference"], "similarity_gain",
                           "Gain over the baseline against the base-vs-baseline CKA of the "
                           "deepest transferred layer (reference)", args.figures)
    for name, sg in sgs.items():
        if name != "reference":
            written += figure_gain(sg, f"similarity_gain_{name}",
                                   f"Reading {name}: its gains against the reference's CKA",
                                   args.figures)
    sections.update_page("similarity_pairs", text, MARKERS)
    sections.update_section(paths.REPORT, report_verdicts(sgs), MARKERS_REPORT)
    print(f"wrote {paths.report_page('similarity_pairs')}, the verdicts in {paths.REPORT} and "
          + ", ".join(p.name for p in written if p.suffix == ".png"))


if __name__ == "__main__":
    main()
