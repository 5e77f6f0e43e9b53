"""The robustness forest plot: per case and line, the gain over the baseline (AUC, 95 % CI), one
marker per reading with runs (``shipcolav.robustness``).

A reading's lines that are still training are left out (its marker is absent for them), never
drawn over the seeds that exist; so are the cases a reading reuses from the reference (the same
runs). Writes figures/forest.png and .pdf.

    python replication/forest.py [--figures DIR]
"""

from __future__ import annotations

import sys

import matplotlib.pyplot as plt

from shipcolav import architecture, labels, plotting, robustness, study
from shipcolav.cases import TARGET_CASES, case_label

MARKERS = "osD^vP*X"


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)  # the readings' data/
    names = robustness.readings_with_runs()
    try:
        by_reading = robustness.load_readings(names)
    except (study.StudyDataError, ValueError) as exc:
        sys.exit(f"forest: cannot load the readings:\n{exc}")
    gains = {name: {(g.case, g.method, g.level): g for g in robustness.gains(loaded)}
             for name, loaded in by_reading.items()}
    lines = [c for c in architecture.CONFIGURATIONS if c[0] != "baseline"]
    fig, axes = plt.subplots(1, len(TARGET_CASES), sharey=True,
                             figsize=(plotting.WIDTH_DOUBLE, 3.6))
    step = 0.7 / max(1, len(names))
    labelled: set[str] = set()
    for ax, case in zip(axes, TARGET_CASES, strict=True):
        ax.axvline(0.0, color="0.5", lw=0.8)
        for k, name in enumerate(names):
            for i, (method, level) in enumerate(lines):
                g = gains[name].get((case, method, level))
                if g is None or not robustness.runs_cases(name, {case}):
                    continue  # a case the reading reuses: the reference's own runs
                y = i + (k - (len(names) - 1) / 2) * step
                ax.errorbar(g.estimate, y, xerr=[[g.estimate - g.low], [g.high - g.estimate]],
                            fmt=MARKERS[k % len(MARKERS)], color=f"C{k}", ms=3.5, lw=0.9,
                            label=None if name in labelled else name)
                labelled.add(name)
        ax.set_title(case_label(case))
        ax.set_xlabel("AUC gain", fontsize=8)
    axes[0].set_yticks(range(len(lines)),
                       [labels.label(m, lv) for m, lv in lines], fontsize=7)
    axes[0].invert_yaxis()
    handles, legend_labels = [], []
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.append(handle)
            legend_labels.append(label)
    fig.legend(handles, legend_labels, loc="lower center", ncol=len(names), fontsize=7,
               frameon=False)
    fig.text(0.5, 0.93, "Gain of each transfer line over its case's baseline: mean reward over "
             "all episodes, difference of seed means, 95 % CI (Welch)", ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.06, 1, 0.92))
    written = plotting.save(fig, "forest", args.figures)
    print(f"wrote {written[0]} and .pdf ({', '.join(names)})")


if __name__ == "__main__":
    main()
