"""The robustness forest plot: per case and line, the gain over the baseline (AUC, 95 % CI), one
marker per reading with runs (``shipcolav.analysis.robustness``), filled where the gain differs from
the compared reading's beyond seed noise (``noise.gain_changes``, docs/record/robustness_rule.md:
Welch on the difference of the gains, runs identical in both readings cancelled, Benjamini-Hochberg
at q = 0.05 over the reading's lines), hollow otherwise (the reference, compared with nothing, too).

A reading's lines that are still training are left out (its marker is absent for them), never
drawn over the seeds that exist; so are the cases a reading reuses from the reference (the same
runs). Writes figures/forest.png and .pdf.

    python replication/forest.py [--figures DIR]
"""

from __future__ import annotations

import sys

import matplotlib.pyplot as plt
from matplotlib.lines import Line2D

from shipcolav import architecture, readings
from shipcolav.analysis import load, noise, robustness
from shipcolav.report import plotting
from shipcolav.sim.cases import TARGET_CASES, case_label

MARKERS = "osD^vph<>"
"""One shape per reading; every one of them can be drawn hollow."""


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)  # the readings' data/
    names = robustness.readings_with_runs()
    try:
        by_reading = robustness.load_readings(names)
    except (load.StudyDataError, ValueError) as exc:
        sys.exit(f"forest: cannot load the readings:\n{exc}")
    gains = {name: {(g.case, g.method, g.level): g for g in robustness.gains(loaded)}
             for name, loaded in by_reading.items()}
    differs = {name: noise.gain_changes(noise.pair(name, by_reading, {}))
               for name in names if name != readings.REFERENCE}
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
                filled = differs.get(name, {}).get((case, method, level), False)
                ax.errorbar(g.estimate, y, xerr=[[g.estimate - g.low], [g.high - g.estimate]],
                            fmt=MARKERS[k % len(MARKERS)], color=f"C{k}", ms=3.5, lw=0.9,
                            mfc=f"C{k}" if filled else "white", mew=0.9,
                            label=None if name in labelled else name)
                labelled.add(name)
        ax.set_title(case_label(case))
        ax.set_xlabel("AUC gain", fontsize=8)
    axes[0].set_yticks(range(len(lines)),
                       [architecture.label(m, lv) for m, lv in lines], fontsize=7)
    axes[0].invert_yaxis()
    found = {label: handle for ax in axes
             for handle, label in zip(*ax.get_legend_handles_labels(), strict=True)}
    shown = [name for name in names if name in found]
    fig.legend([found[n] for n in shown], shown, loc="lower center", ncol=len(shown),
               fontsize=7, frameon=False, bbox_to_anchor=(0.5, 0.045))
    fills = [Line2D([], [], marker="o", ls="", color="0.3", mfc=fill, ms=4)
             for fill in ("0.3", "white")]
    fig.legend(fills, ["filled: gain differs from the compared reading's beyond seed noise "
                       "(BH q = 0.05)", "hollow: within noise, or the reference"],
               loc="lower center", ncol=2, fontsize=7, frameon=False, bbox_to_anchor=(0.5, 0.0))
    fig.text(0.5, 0.93, "Gain of each transfer line over its case's baseline: mean reward over "
             "all episodes, difference of seed means, 95 % CI (Welch)", ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.12, 1, 0.92))
    written = plotting.save(fig, "forest", args.figures)
    print(f"wrote {written[0]} and .pdf ({', '.join(names)})")


if __name__ == "__main__":
    main()
