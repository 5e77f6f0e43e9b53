"""The field's summary statistics of the study (Agarwal et al. 2021, rliable).

Per case and line, the interquartile mean (IQM) of a normalised score with stratified bootstrap
95 % confidence intervals, and the probability of improvement over the case's baseline, computed
with the rliable library (pinned in environment.lock), from the stored runs:

* score of a run: its AUC (mean reward over all 400 episodes,
``shipcolav.analysis.study_statistics.auc``,
  the statistic of the claims' "converges faster" and of the gains) and, second, its final mean
  (the last 20 % of episodes, ``study_statistics.final_mean``);
* normalised per case: (score - random) / (scripted - random), with the uniform random policy's
  mean return (200 episodes) and the return of the better of the two scripted look-ahead
  policies, as ``data/similarity/measures.json`` stores them (``shipcolav.study.probing``): 0 is the
  random policy, 1 a policy that reads the true state and plans on the true simulator;
* "all cases": the four cases as rliable's tasks (scores ``(10 seeds, 4 cases)``), the bootstrap
  stratified by case.

Writes figures/summary.png (.pdf) and REPORT.md's appendix ``docs/report/rliable.md`` (between
``MARKERS``).

    python replication/summary.py [--figures DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from rliable import library as rly
from rliable import metrics

from shipcolav import architecture, paths
from shipcolav.analysis import load, similarity_measures, study_statistics
from shipcolav.report import markdown, plotting, sections
from shipcolav.sim.cases import TARGET_CASES, case_in_text, case_label

MARKERS = ("<!-- summary: begin (written by replication/summary.py) -->",
           "<!-- summary: end -->")
REPS = 2000
"""Bootstrap resamples (our choice: rliable's default is 50,000, which takes about an hour here on
2 shared cores: the probability of improvement runs one Mann-Whitney U test per resample and
task)."""
SEED = 0
ALL = "all cases"
TASKS = (*TARGET_CASES, ALL)


def scores(loaded: load.Study, m: similarity_measures.Measures, statistic: str
           ) -> dict[tuple[str, str, str], np.ndarray]:
    """(case, method, level) -> normalised per-seed scores, shape ``(n_seeds,)``, for every
    complete line."""
    fn = study_statistics.STATISTICS[statistic]
    out = {}
    for case, method, level in loaded.curves:
        c = m.cases[case]
        out[(case, method, level)] = similarity_measures.normalised(
            fn(loaded.rewards(case, method, level)), c.random_return, c.scripted_return)
    return out


def task_matrix(s: dict[tuple[str, str, str], np.ndarray], method: str, level: str,
                task: str) -> np.ndarray | None:
    """rliable's score matrix ``(n_runs, n_tasks)`` of one line in one case (1 task) or in all
    four (4 tasks); None when a line it needs is not complete."""
    cases = TARGET_CASES if task == ALL else (task,)
    if any((c, method, level) not in s for c in cases):
        return None
    return np.stack([s[(c, method, level)] for c in cases], axis=1)


def _seed_rliable() -> None:
    """Make the next rliable bootstrap reproducible. rliable 1.2.0's stratified bootstraps draw
    their resamples from numpy's global generator (``np.random.choice`` in ``update_indices``),
    whatever ``random_state`` says (measured: two calls with ``RandomState(0)`` gave different
    intervals), so that generator is seeded before each call."""
    np.random.seed(SEED)  # the generator rliable reads




def estimates(s: dict[tuple[str, str, str], np.ndarray], improvement: bool = True
              ) -> tuple[dict[tuple[str, str, str], tuple[float, float, float]],
                         dict[tuple[str, str, str], tuple[float, float, float]]]:
    """IQM and probability of improvement over the baseline, each (point, low, high), keyed by
    (task, method, level)."""
    iqm, poi = {}, {}
    for task in TASKS:
        lines = {}
        for method, level in architecture.CONFIGURATIONS:
            x = task_matrix(s, method, level, task)
            if x is not None:
                lines[(method, level)] = x
        if not lines:
            continue
        _seed_rliable()
        point, ci = rly.get_interval_estimates(
            {f"{mt}|{lv}": x for (mt, lv), x in lines.items()},
            lambda x: np.array([metrics.aggregate_iqm(x)]), reps=REPS)
        for (mt, lv) in lines:
            key = f"{mt}|{lv}"
            iqm[(task, mt, lv)] = (float(point[key][0]), float(ci[key][0, 0]),
                                   float(ci[key][1, 0]))
        baseline = lines.get(("baseline", "0"))
        if baseline is None or not improvement:
            continue
        pairs = {f"{mt}|{lv}": (x, baseline) for (mt, lv), x in lines.items()
                 if mt != "baseline"}
        _seed_rliable()
        point, ci = rly.get_interval_estimates(
            pairs, lambda x, y: np.array([metrics.probability_of_improvement(x, y)]),
            reps=REPS)
        for key in pairs:
            mt, lv = key.split("|")
            poi[(task, mt, lv)] = (float(point[key][0]), float(ci[key][0, 0]),
                                   float(ci[key][1, 0]))
    return iqm, poi


def fmt(e: tuple[float, float, float] | None) -> str:
    if e is None:
        return "pending"
    point, low, high = e
    return f"{point:.2f} [{low:.2f}, {high:.2f}]" if math.isfinite(low) else f"{point:.2f}"


def table(values: dict[tuple[str, str, str], tuple[float, float, float]], baseline: bool) -> str:
    rows = [[architecture.label(method, level),
             *(fmt(values.get((t, method, level))) for t in TASKS)]
            for method, level in architecture.CONFIGURATIONS
            if baseline or method != "baseline"]
    return markdown.table(["line", *(t if t == ALL else case_in_text(t) for t in TASKS)], rows)


def figure(iqm: dict, poi: dict, figures: Path) -> list[Path]:
    lines = list(architecture.CONFIGURATIONS)
    fig, axes = plt.subplots(2, len(TASKS), sharey=True, sharex="row",
                             figsize=(plotting.WIDTH_DOUBLE, 5.0))
    for col, task in enumerate(TASKS):
        for row, (values, ref, xlabel) in enumerate(
                ((iqm, None, "IQM of normalised AUC"),
                 (poi, 0.5, "P(line > baseline)"))):
            ax = axes[row, col]
            if ref is not None:
                ax.axvline(ref, color="0.6", lw=0.8)
            for i, (method, level) in enumerate(lines):
                e = values.get((task, method, level))
                if e is None:
                    continue
                colour = plotting.level_colour(level)
                marker = "s" if method == "feature_extraction" else "o"
                ax.errorbar(e[0], i, xerr=[[e[0] - e[1]], [e[2] - e[0]]], fmt=marker, ms=3.5,
                            color=colour, lw=1.0)
            ax.set_xlabel(xlabel, fontsize=7)
            if ref is not None:
                ax.set_xlim(-0.03, 1.03)
            ax.tick_params(labelsize=6)
            if row == 0:
                ax.set_title(case_label(task) if task != ALL else "All cases",
                             fontsize=8)
    for row in range(2):
        axes[row, 0].set_yticks(range(len(lines)), [architecture.label(m, lv) for m, lv in lines],
                                fontsize=6)
    axes[0, 0].invert_yaxis()
    fig.text(0.5, 0.005, "rliable: interquartile mean over the 10 seeds (all cases: 40 runs, "
             "4 tasks) and probability of improvement over the case's baseline; 95 % "
             f"stratified bootstrap CIs ({REPS} resamples). Squares: feature extraction.",
             ha="center", fontsize=6)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return plotting.save(fig, "summary", figures)


def section(loaded: load.Study, m: similarity_measures.Measures) -> tuple[str, dict, dict]:
    auc = scores(loaded, m, "auc")
    iqm, poi = estimates(auc)
    final_iqm, _ = estimates(scores(loaded, m, "final_mean"), improvement=False)
    norm = "; ".join(f"{case_in_text(c)}: random {m.cases[c].random_return:.0f}, "
                     f"scripted {m.cases[c].scripted_return:.0f} ({m.cases[c].scripted_policy})"
                     for c in TARGET_CASES)
    missing = [f"{c}/{mt}/layers={lv}" for c, mt, lv in loaded.missing]
    text = "\n".join([
        "## Summary statistics of the field (rliable)",
        "",
        "The study in the summary statistics deep reinforcement learning now reports (Agarwal "
        "et al. 2021, computed with the `rliable` library pinned in environment.lock): per case "
        "and line, the "
        "interquartile mean (IQM) over the 10 seeds of a normalised score, (score - random) / "
        "(scripted - random) per case, with 95 % stratified bootstrap confidence intervals "
        f"({REPS} resamples, numpy's global generator seeded {SEED} before each), and the "
        "probability that a run of the line beats a "
        "run of the case's baseline (0.5: no difference). Score: the run's AUC (mean reward over "
        "all episodes), and below its final mean (last 20 % of episodes). Normalisation (per "
        f"case, `data/similarity/measures.json`): {norm}. \"All cases\": the four cases as "
        "rliable's tasks, the bootstrap stratified by case (`replication/summary.py`).",
        "",
        "**IQM of the normalised AUC [95 % CI]**",
        "",
        table(iqm, baseline=True),
        "",
        "**Probability of improvement over the baseline, AUC [95 % CI]**",
        "",
        table(poi, baseline=False),
        "",
        "**IQM of the normalised final mean (last 20 % of episodes) [95 % CI]**",
        "",
        table(final_iqm, baseline=True),
        "",
        "![rliable summary](figures/summary.png)",
    ] + (["", "Lines still training, pending: " + ", ".join(missing) + "."] if missing else []))
    return text, iqm, poi


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)  # the paper's data/
    try:
        m = similarity_measures.read_measures()
        loaded = load.load_study(paths.PAPER_DATA, partial=True)
    except (similarity_measures.MeasuresError, load.StudyDataError) as exc:
        sys.exit(f"summary: {exc}")
    text, iqm, poi = section(loaded, m)
    written = figure(iqm, poi, args.figures)
    sections.update_page("rliable", text, MARKERS)
    print(f"wrote {paths.report_page('rliable')} and {written[0].name}")


if __name__ == "__main__":
    main()
