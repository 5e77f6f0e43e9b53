"""The similarity study over Imazu's 22 situations (docs/record/imazu_study.md): its verdicts, where
people look.

Reads the study's runs under ``data/imazu/`` and its measures ``data/imazu/similarity.json``
(``shipcolav.analysis.imazu_similarity``), and writes REPORT.md's Imazu appendix
(``docs/report/imazu_study.md``, between ``MARKERS``: the table of situations with their
similarity, descriptors and gains, the verdicts of hypotheses (a) and (b), the partial
correlation beside them, the secondary measures and the sensitivity analyses), its verdicts in
REPORT.md itself (``REPORT_MARKERS``), ``figures/imazu_similarity_gain.png`` (gain against
similarity, one panel per line and measure, 22 points each, the paper's four cases marked apart)
and README's one sentence (between ``README_MARKERS``), all generated from the analysis.

When a finished baseline's network is not yet in similarity.json and its model.pt is here, the
measures are brought up to date first (``python -m shipcolav.study.imazu_measures``, in its own
process: it runs the networks, which this script never imports). While no run of the study
exists, both generated texts say "not run: 0 of 660 runs" and no figure is drawn (exit 0, so
run_all.sh goes on).

    python replication/imazu_study.py [--data DIR] [--figures DIR] [--report FILE] [--readme FILE]
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from shipcolav import architecture, paths
from shipcolav.analysis import imazu_cpu_check, load, similarity, similarity_measures
from shipcolav.analysis import imazu_similarity as imazu
from shipcolav.analysis.estimates import Estimate
from shipcolav.report import markdown, plotting
from shipcolav.report.sections import update_page, update_section
from shipcolav.runs import results

MARKERS = ("<!-- imazu_study: begin (written by replication/imazu_study.py) -->",
           "<!-- imazu_study: end -->")
README_MARKERS = ("<!-- readme_imazu_study: begin (written by replication/imazu_study.py) -->",
                  "<!-- readme_imazu_study: end -->")
REPORT_MARKERS = ("<!-- imazu_verdicts: begin (written by replication/imazu_study.py) -->",
                  "<!-- imazu_verdicts: end -->")
PAGE = "imazu_study"
"""The appendix of REPORT.md that holds the section (``sections.APPENDICES``)."""
FIGURE = "imazu_similarity_gain"
MEASURE_NAMES = {"cka": "CKA at the transferred layer", "zero_shot": "zero-shot return, normalised",
                 "agreement": "action agreement"}
TITLE = "## The Imazu similarity study: does similarity predict the gain over 22 situations?"


def fmt(x: float, digits: int = 2) -> str:
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def fmt_est(e: Estimate) -> str:
    return f"{fmt(e.value)} [{fmt(e.low)}, {fmt(e.high)}]"


def line_label(line: tuple[str, str]) -> str:
    return architecture.label(*line)


# --- Not run ---------------------------------------------------------------------------------


def not_run_texts(n_expected: int = imazu.N_RUNS) -> tuple[str, str]:
    """The section and the README sentence while no run of the study exists."""
    section = "\n".join([
        TITLE, "",
        f"**Not run: 0 of {n_expected} runs** under `data/imazu/`. The study is pre-registered "
        "in [docs/record/imazu_study.md](docs/record/imazu_study.md) (its lines, measures, "
        "hypotheses and verdict rule fixed before any run); its runs are trained by `python -m "
        "shipcolav.study.imazu_study --profile registered`, and this section is then written "
        "from them by `python replication/imazu_study.py`."])
    sentence = (f"The pre-registered similarity study over Imazu's 22 situations "
                f"([docs/record/imazu_study.md](docs/record/imazu_study.md)) is not run: "
                f"0 of {n_expected} runs.")
    return section, sentence


# --- The section -----------------------------------------------------------------------------


PENDING = "pending"
"""What (a) and (b) read while the study is incomplete: the registered rule reads them over all
22 situations, so an interval from fewer is interim and no verdict."""


def verdict_sentence(a: imazu.Analysis) -> str:
    """README's sentence, from the primary measure's verdicts (``PENDING`` until complete)."""
    r = a.primary.measures[imazu.PRIMARY]
    if not a.complete:
        return (f"The pre-registered similarity study over Imazu's 22 situations "
                f"([docs/record/imazu_study.md](docs/record/imazu_study.md)) is under way: "
                f"{a.n_runs} of {a.n_expected} runs, {len(a.situations)} of 22 situations "
                f"measured; its verdicts on (a) and (b) are **{PENDING}** until every run is in "
                "([docs/report/imazu_study.md](docs/report/imazu_study.md) shows the interim "
                "intervals).")
    return (f"Over Imazu's 22 situations "
            f"([docs/record/imazu_study.md](docs/record/imazu_study.md), {a.n_runs} of "
            f"{a.n_expected} runs), hypothesis (a), that the deep lines' "
            f"gain over the baseline rises with the similarity of the situation to the base "
            f"case ({MEASURE_NAMES[imazu.PRIMARY]}), is **{r.a.verdict}** (mean Spearman rho "
            f"{fmt_est(r.a)}), and (b), that this dependence is stronger than for the shallow "
            f"control, is **{r.b.verdict}** (difference {fmt_est(r.b)}); "
            "[docs/report/imazu_study.md](docs/report/imazu_study.md)."
            + ("" if not imazu_cpu_check.several_cpus(a) else
               " Its runs were made on two CPUs, which that appendix compares "
               "([docs/record/imazu_study_cpu.md](docs/record/imazu_study_cpu.md))."))


def report_verdicts(a: imazu.Analysis | None, n_expected: int = imazu.N_RUNS) -> str:
    """REPORT.md's lines on the study: its runs, (a) and (b) per measure and the figure (None:
    not run yet)."""
    head = ["### Imazu's 22 situations (registered)", ""]
    if a is None:
        return "\n".join([*head, f"**Not run: 0 of {n_expected} runs.** Registered in "
                           "[docs/record/imazu_study.md](docs/record/imazu_study.md) before any "
                           "run."])
    return "\n".join([
        *head,
        f"**{a.n_runs} of {a.n_expected} runs.** Registered in "
        "[docs/record/imazu_study.md](docs/record/imazu_study.md) before its runs: (a) the deep "
        "lines' gain over the baseline rises with the situation's similarity to the base case; "
        "(b) more than the shallow control's ([every line, situation and sensitivity "
        "analysis](docs/report/imazu_study.md)).",
        "", *hypotheses(a.primary, complete=a.complete), "",
        f"![Gain against similarity over Imazu's situations](figures/{FIGURE}.png)",
    ])


def layer_mean(s: imazu.Situation, layer: str) -> float:
    """Mean CKA(base, baseline) at ``layer`` over the measured seeds."""
    values = s.base_similarity[layer][np.isfinite(s.base_similarity[layer])]
    return float(values.mean()) if values.size else math.nan


def _types(d: imazu.Descriptors) -> str:
    parts = [(d.head_on, "H"), (d.give_way, "GW"), (d.stand_on, "SO"), (d.overtaking, "OT")]
    return " ".join(f"{n} {k}" for n, k in parts if n)


def situation_table(a: imazu.Analysis) -> str:
    header = ["situation", "ships", "types", "rule break", "escape", "unavoidable",
              "probe frames", "zero-shot (norm.)", "agreement", "CKA conv1", "conv3", "conv4",
              "head", *(f"gain: {line_label(ln)}" for ln in imazu.TRANSFER_LINES)]
    rows = []
    proven = {True: "yes", False: "no", None: "undecided"}
    for s in a.situations:
        d, every = s.measures.descriptors, np.arange(s.base_auc.size)
        cka = [fmt(layer_mean(s, layer), 3) for layer in ("conv1", "conv3", "conv4", "head")]
        gains = []
        for line in imazu.TRANSFER_LINES:
            g = a.gains.get((s.case, *line))
            gains.append("missing" if g is None else
                         f"{g.estimate:.0f} [{g.low:.0f}, {g.high:.0f}]")
        zero = ("undefined" if not s.measures.normalisable else fmt(s.measures.zero_shot))
        rows.append([s.case, d.ships, _types(d), "yes" if d.breaks_rule else "no",
                     "yes" if d.escape else "no", proven[d.unavoidable], s.measures.n_frames, zero,
                     fmt(s.similarity("agreement", imazu.SHALLOW, every)), *cka, *gains])
    return markdown.table(header, rows)


def rho_table(result: object) -> str:
    rows = []
    for line in imazu.TRANSFER_LINES:
        rhos = [result.measures[m].rho[line] for m in imazu.MEASURES]  # type: ignore[attr-defined]
        cells = [f"{fmt_est(rho)} ({rho.n})" for rho in rhos]
        part = result.measures["cka"].partial.get(line)  # type: ignore[attr-defined]
        role = " (shallow control)" if line == imazu.SHALLOW else ""
        rows.append([f"{line_label(line)}{role}", similarity.TRANSFERRED_LAYER[line[1]], *cells,
                     "-" if part is None else fmt_est(part)])
    return markdown.table(["line", "layer", *(f"rho: {MEASURE_NAMES[m]} (n)"
                                              for m in imazu.MEASURES), "partial rho: CKA"], rows)


def hypotheses(result: object, verdicts: bool = True, complete: bool = True) -> list[str]:
    """One line per measure: (a), (b) and the partial rho; ``verdicts`` False gives none (the
    sensitivity analyses), ``complete`` False gives ``PENDING`` for each (an interim study)."""
    out = []
    for m in imazu.MEASURES:
        r = result.measures[m]  # type: ignore[attr-defined]
        kind = "primary" if m == imazu.PRIMARY else "secondary"
        a_v = f": **{r.a.verdict if complete else PENDING}**" if verdicts else ""
        b_v = f": **{r.b.verdict if complete else PENDING}**" if verdicts else ""
        out.append(f"- **{MEASURE_NAMES[m]}** ({kind}): (a) mean deep rho {fmt_est(r.a)}{a_v}; "
                   f"(b) deep less shallow {fmt_est(r.b)}{b_v}; beside them, not a verdict: "
                   f"mean partial rho (baseline's normalised AUC partialled out) "
                   f"{fmt_est(r.partial_mean)}.")
    return out


def descriptor_table(a: imazu.Analysis) -> str:
    return markdown.table(["situations", *(line_label(ln) for ln in imazu.TRANSFER_LINES)],
                          [[name, *(fmt(by_line[ln], 0) for ln in imazu.TRANSFER_LINES)]
                           for name, by_line in a.by_descriptor.items()])


def short_probes(a: imazu.Analysis) -> str:
    """The situations whose probe set holds fewer than the registered 400 frames."""
    short = [f"{s.case} ({s.measures.n_frames})" for s in a.situations
             if s.measures.n_frames < imazu.PROBE_SIZE]
    return (f"Probe sets short of {imazu.PROBE_SIZE} distinct frames (the situation has no more "
            "within 5,000 random episodes; agreement and CKA on the frames there are): "
            + (", ".join(short) or "none") + ".")


def missing_summary(a: imazu.Analysis) -> str:
    """Every missing run or network, reported, not replaced: runs not started counted per
    situation, every other (unfinished runs, networks not measured) by name."""
    if not a.missing:
        return "Every run finished and every baseline network was measured."
    waiting = [m for m in a.missing if m.endswith("(not started)")]
    named = [m for m in a.missing if not m.endswith("(not started)")]
    parts = []
    if waiting:
        per: dict[str, int] = {}
        for entry in waiting:
            per[entry.split("/")[0]] = per.get(entry.split("/")[0], 0) + 1
        parts.append(f"{len(waiting)} runs not started (" + ", ".join(
            f"{c}: {n}" for c, n in per.items()) + ")")
    parts += named
    return "Missing, reported and not replaced (a line lacking a seed is left out there): " \
        + "; ".join(parts) + "."


def _runs(situations: Sequence[str]) -> str:
    return ", ".join(situations) + f" ({len(situations)} situation{'s' * (len(situations) != 1)})"


def cpu_section(a: imazu.Analysis, check: imazu_cpu_check.Check | None) -> list[str]:
    """Which CPU made which situations' runs, and, where they are two, the registered check and
    sensitivity of docs/record/imazu_study_cpu.md (reported, no verdict)."""
    made: dict[str, list[str]] = {}
    for case, cpus in a.cpus.items():
        made.setdefault(" and ".join(cpus), []).append(case)
    out = ["### The CPUs", "",
           "A bf16 run repeats bit for bit only on its CPU's kernels (`config.json`'s `cpu`). "
           "The situations' runs were made on: "
           + "; ".join(f"{cpu}: {_runs(cases)}" for cpu, cases in made.items()) + "."]
    sensitivity = imazu_cpu_check.one_cpu_sensitivity(a)
    if sensitivity is None and check is None:
        return out
    out += ["", "Registered in [docs/record/imazu_study_cpu.md](docs/record/imazu_study_cpu.md) "
            "before those runs; reported beside the verdicts, not a verdict."]
    if sensitivity is not None:
        alone = sensitivity.situations
        out += ["", f"On the {len(alone)} situations made on {imazu_cpu_check.first_cpu(a)} "
                "alone:", "", *hypotheses(sensitivity, verdicts=False)]
    if check is None:
        return out
    out += ["", f"**The check: {imazu_cpu_check.CASE} retrained on {', '.join(check.check_cpus)}** "
            f"({check.n_runs} of {check.n_expected} runs, `data/imazu/cpu_check/`), against "
            f"the study's runs on {', '.join(check.study_cpus)}, seed by seed "
            "(`shipcolav.analysis.imazu_cpu_check`)."]
    if not check.complete:
        return [*out, "", "The comparison is shown once all of its runs are in."]
    gains = check.gains()
    rows = []
    for c in check.lines:
        g = gains.get(c.line)
        rows.append([line_label(c.line), fmt(c.study_auc.mean(), 1), fmt(c.check_auc.mean(), 1),
                     f"{fmt(c.difference.value, 1)} [{fmt(c.difference.low, 1)}, "
                     f"{fmt(c.difference.high, 1)}]", fmt(c.seed_sd, 1),
                     "-" if g is None else fmt(g[0], 1), "-" if g is None else fmt(g[1], 1),
                     f"{c.same_outcomes} of {c.study_auc.size}",
                     f"{c.same_curve} of {c.study_auc.size}"])
    out += ["", "AUC: mean over the seeds; difference: the check's CPU less the study's, same "
            "seed, mean and 95 % t interval; SD: across the study's seeds; gain: the line's mean "
            "AUC less the baseline's on the same CPU; same outcomes / curve: seeds ending with "
            "the same outcome counts / the identical reward curve.", "",
            markdown.table(["line", "AUC (study's CPU)", "AUC (check's CPU)", "difference",
                            "SD across seeds", "gain (study's CPU)", "gain (check's CPU)",
                            "same outcomes", "same curve"], rows)]
    if check.similarity:
        rows = [[line_label(line), *(f"{fmt(check.similarity[m][line][0], 3)} / "
                                     f"{fmt(check.similarity[m][line][1], 3)}"
                                     for m in imazu.MEASURES)]
                for line in imazu.TRANSFER_LINES]
        out += ["", "Similarity on the study's CPU / on the check's:", "",
                markdown.table(["line", *(MEASURE_NAMES[m] for m in imazu.MEASURES)], rows)]
    else:
        out += ["", "Its similarity measures are not yet made (`python -m "
                "shipcolav.study.imazu_measures --out data/imazu/cpu_check`)."]
    return out


def section(a: imazu.Analysis, check: imazu_cpu_check.Check | None = None) -> str:
    """REPORT.md's Imazu section from the analysis (and the CPU check, where it exists)."""
    deep = ", ".join(line_label(ln) for ln in imazu.DEEP)
    esc = a.sensitivity.situations
    return "\n".join([
        TITLE, "",
        f"**{a.n_runs} of {a.n_expected} runs.** The study registered in "
        "[docs/record/imazu_study.md](docs/record/imazu_study.md) before its runs: from the "
        "`bf16` reading's base network, per situation the baseline, finetuning 1 conv (the shallow "
        "control) and "
        f"the deep lines ({deep}), seeds {', '.join(map(str, imazu.SEEDS))}; "
        "`shipcolav.analysis.imazu_similarity`, `replication/imazu_study.py`.", "",
        "### Verdicts", "",
        "rho: Spearman over the situations of a line's gain (mean AUC of its seeds less the "
        "baseline's) against the situation's similarity; [95 % bootstrap interval: "
        f"{a.primary.reps} resamples of `default_rng({a.primary.seed})`, situations, then "
        "within each its baseline's seeds (AUC and network together) and each line's]. "
        "Supported: the interval above 0; contradicted: below 0; else not decided by the data.",
        *([] if a.complete else [
            "", f"**Interim: {a.n_runs} of {a.n_expected} runs, {len(a.situations)} of 22 "
            f"situations.** The registered rule reads (a) and (b) over all 22 situations, so "
            f"each verdict below is {PENDING} and its interval is the interim one over the "
            "situations there."]),
        "", *hypotheses(a.primary, complete=a.complete), "",
        "### Per line", "", rho_table(a.primary), "",
        "### Situations", "",
        "Similarity of the base network to the situation's baselines (mean over the measured "
        "seeds); gain: AUC over the baseline, Welch 95 % CI (`robustness.gains`). Types: H "
        "head-on, GW crossing give-way, SO crossing stand-on, OT overtaking (data/imazu.md).",
        "", situation_table(a), "",
        "Normalisation undefined (scripted - random below 100; left out of the zero-shot measure "
        "and the partial correlation): " + (", ".join(a.undefined) or "none") + ".", "",
        short_probes(a), "",
        missing_summary(a), "",
        "### Sensitivity (registered, no verdict)", "",
        f"On the {len(esc)} situation{'s' if len(esc) != 1 else ''} where a scripted "
        "manoeuvre reaches the waypoint "
        f"({', '.join(esc) or 'none'}):", "", *hypotheses(a.sensitivity, verdicts=False), "",
        "Mean gain of each line per descriptor:", "", descriptor_table(a), "",
        "The figure: each line's gain against each measure; circles the situations (Welch "
        "95 % CI; diamonds those whose runs were made on a second CPU, \"The CPUs\" below), "
        "squares the paper's cases 1-4 (the `bf16` reading's gains, seeds 0-9; the four-case "
        "study's measures of the reference's base network), in no statistic.", "",
        f"![Gain against similarity](figures/{FIGURE}.png)", "",
        *cpu_section(a, check),
    ])


# --- The figure ------------------------------------------------------------------------------


def figure(a: imazu.Analysis, paper: Sequence[imazu.PaperPoint], figures: Path) -> list[Path]:
    """Gain against similarity: a row per measure, a column per transfer line; 22 situations
    (circles, Welch 95 % CI; diamonds those whose runs were made on a second CPU) and the paper's
    four cases (squares, in no statistic)."""
    rows, cols = imazu.MEASURES, imazu.TRANSFER_LINES
    several, first = imazu_cpu_check.several_cpus(a), imazu_cpu_check.first_cpu(a)
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(plotting.WIDTH_DOUBLE, 5.4),
                             sharey=True, squeeze=False)
    for i, measure in enumerate(rows):
        r = a.primary.measures[measure]
        for j, line in enumerate(cols):
            ax = axes[i, j]
            ax.axhline(0.0, color="0.6", lw=0.6)
            for s in a.situations:
                g = a.gains.get((s.case, *line))
                x = s.similarity(measure, line, np.arange(s.base_auc.size))
                if g is None or not math.isfinite(x):
                    continue
                other = several and a.cpus.get(s.case) != (first,)
                ax.errorbar(x, g.estimate, yerr=[[g.estimate - g.low], [g.high - g.estimate]],
                            fmt="D" if other else "o", ms=2.5, color="#0072B2" if other else "k",
                            lw=0.5, label="Imazu situation" + (
                                " (runs on the second CPU)" if other else ""))
            for p in paper:
                if p.line == line and p.measure == measure:
                    ax.plot(p.similarity, p.gain, "s", ms=4, mfc="none", color="#D55E00",
                            label="paper's cases 1-4 (apart)")
            ax.set_title(f"{line_label(line)}\nrho {fmt(r.rho[line].value)}", fontsize=6)
            ax.tick_params(labelsize=5)
            if j == 0:
                ax.set_ylabel(f"gain vs\n{MEASURE_NAMES[measure]}", fontsize=6)
    handles, names = [], []
    for ax in axes.flat:
        for h, n in zip(*ax.get_legend_handles_labels(), strict=True):
            if n not in names:
                handles.append(h)
                names.append(n)
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=6, frameon=False)
    if not a.complete:
        fig.suptitle(f"interim: {a.n_runs} of {a.n_expected} runs, {len(a.situations)} of 22 "
                     f"situations; no verdict until every run is in", fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return plotting.save(fig, FIGURE, figures)


# --- The measures, brought up to date ----------------------------------------------------------


def stale_networks(root: Path, loaded: load.Study) -> list[str]:
    """Finished baseline runs whose network is here (model.pt) but not in similarity.json."""
    try:
        measured = imazu.read_situations(root / imazu.MEASURES_FILE)
    except similarity_measures.MeasuresError:
        measured = {}
    out = []
    for case in imazu.SITUATIONS:
        if (case, *imazu.BASELINE) not in loaded.curves:
            continue
        have = measured[case].seeds if case in measured else ()
        out += [case for s in loaded.grid.seeds if s not in have
                and (results.run_dir(root, case, *imazu.BASELINE, s) / results.MODEL_FILE).exists()]
    return sorted(set(out))


def main(argv: list[str] | None = None) -> int:
    parser = plotting.arguments(__doc__, data=False)
    parser.add_argument("--data", type=Path, default=imazu.ROOT,
                        help=f"the study's results root (default {imazu.ROOT})")
    parser.add_argument("--report", type=Path, default=paths.REPORT)
    parser.add_argument("--readme", type=Path, default=paths.REPO_ROOT / "README.md")
    args = parser.parse_args(argv)
    try:
        loaded = imazu.load_runs(args.data)
        if loaded.n_runs == 0:
            text, sentence = not_run_texts()
            update_page(PAGE, text, MARKERS, args.report)
            update_section(args.report, report_verdicts(None), REPORT_MARKERS)
            update_section(args.readme, sentence, README_MARKERS)
            print(f"imazu_study: not run: 0 of {imazu.N_RUNS} runs under {args.data}; wrote "
                  "the 'not run' section and sentence, no figure")
            return 0
        stale = stale_networks(args.data, loaded)
        if stale:
            subprocess.run([sys.executable, "-m", "shipcolav.study.imazu_measures", "--out",
                            str(args.data), *stale], check=True)
        a = imazu.analyse(args.data)
        check = imazu_cpu_check.compare(args.data, args.data / "cpu_check")
        m = similarity_measures.read_measures(strict=True)
        paper = imazu.paper_points(m, load.load_reading("bf16", partial=True))
    except (load.StudyDataError, similarity_measures.MeasuresError,
            subprocess.CalledProcessError) as exc:
        print(f"imazu_study: {exc}", file=sys.stderr)
        return 1
    written = figure(a, paper, args.figures)
    update_page(PAGE, section(a, check), MARKERS, args.report)
    update_section(args.report, report_verdicts(a), REPORT_MARKERS)
    update_section(args.readme, verdict_sentence(a), README_MARKERS)
    primary = a.primary.measures[imazu.PRIMARY]
    a_v, b_v = (primary.a.verdict, primary.b.verdict) if a.complete else (PENDING, PENDING)
    print(f"imazu_study: {a.n_runs} of {a.n_expected} runs; (a) {a_v}, (b) {b_v}; wrote "
          f"{args.report.name}, {PAGE}.md, "
          f"{args.readme.name}, " + ", ".join(p.name for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
