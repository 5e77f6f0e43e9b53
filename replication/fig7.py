"""Fig. 7 of Wang & Jin (2024): reward per episode in cases 1 and 2, finetuning and feature
extraction, every transfer level against the baseline (§5.1).

One panel per (case, method): the baseline and each level of that method, the mean over the seeds
of the grid as a line, ± one standard deviation across seeds shaded, each seed's curve smoothed
by a trailing moving average (``shipcolav.study.SMOOTHING_WINDOW`` episodes; stated in the
caption). Reads data/runs through ``shipcolav.study.load_study``, which refuses a missing seed, a
short run or a run of another configuration: the script then prints what is wrong and exits 1.
Writes figures/fig7.png and figures/fig7.pdf. ``learning_curves`` also draws Fig. 8.

``--partial``, for a grid still training (to look at case 1 while case 4 trains): draws only the
lines complete over every seed of the grid, never a line over the seeds that exist, and marks each
panel that lacks any line "runs missing: N" (N runs of its lines not finished); the caption says
the figure is partial. A short or foreign run is still an error. ``run_all.sh`` draws the figure
without it, after the grid is complete.

    python replication/fig7.py [--data DIR] [--partial]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from shipcolav import paths, plotting, study
from shipcolav.architecture import LEVEL_LABELS

PANEL_METHODS = ("finetune", "feature_extraction")


def learning_curves(cases: Sequence[str], name: str, argv: list[str] | None = None) -> None:
    """Draw and save the 2 x 2 learning-curve figure of ``cases``; exit 1 if data is missing.

    ``argv``: the command line (``--data DIR``, default ``paths.DATA``; ``--partial``: draw only
    the complete lines, marking each panel that lacks any)."""
    parser = argparse.ArgumentParser(description=f"{name}: learning curves of {', '.join(cases)}")
    parser.add_argument("--data", type=Path, default=paths.DATA, help="results root")
    parser.add_argument("--reading", default="reference", metavar="NAME",
                        help="draw a reading's runs (shipcolav.readings; its unchanged cases are "
                             "the reference's) into figures/readings/NAME/")
    parser.add_argument("--partial", action="store_true",
                        help="grid still training: draw only the lines complete over every seed "
                             "and mark each panel 'runs missing: N'")
    args = parser.parse_args(argv)
    data = args.data
    out_dir = None
    try:
        if args.reading != "reference":
            loaded = study.load_reading(args.reading, partial=args.partial)
            data = paths.reading_data(args.reading)
            out_dir = paths.FIGURES / "readings" / args.reading
        else:
            loaded = study.load_study(data, cases=cases, partial=args.partial)
    except (study.StudyDataError, ValueError) as exc:
        sys.exit(f"{name}: cannot draw it from {data}:\n{exc}")
    if loaded.missing:
        left_out = ", ".join(f"{c}/{m}/layers={lv}" for c, m, lv in loaded.missing)
        print(f"{name}: partial grid, {loaded.n_runs} of {loaded.n_runs_expected} runs; lines "
              f"left out (incomplete): {left_out}")
    grid = loaded.grid
    window = min(study.SMOOTHING_WINDOW, grid.episodes)
    fig, axes = plt.subplots(len(cases), len(PANEL_METHODS), sharex=True, squeeze=False,
                             figsize=(plotting.WIDTH_DOUBLE, 2.5 * len(cases) + 0.6))
    episodes = np.arange(1, grid.episodes + 1)
    letters = iter("abcdefgh")
    for row, case in zip(axes, cases, strict=True):
        for ax, method in zip(row, PANEL_METHODS, strict=True):
            lines = [("baseline", "0")] + [(method, lv) for lv in study.METHOD_LEVELS[method]]
            absent = sum(len(loaded.missing.get((case, m, lv), ())) for m, lv in lines)
            for line_method, level in lines:
                if (case, line_method, level) in loaded.missing:
                    continue
                smoothed = study.smooth(loaded.rewards(case, line_method, level), window)
                mean = smoothed.mean(axis=0)
                spread = smoothed.std(axis=0, ddof=1) if len(smoothed) > 1 else 0 * mean
                colour = plotting.level_colour(level)
                ax.plot(episodes, mean, color=colour, label=LEVEL_LABELS[level],
                        lw=1.6 if level == "0" else 1.2, zorder=3 if level == "0" else 2)
                ax.fill_between(episodes, mean - spread, mean + spread, color=colour,
                                alpha=0.15, lw=0)
            ax.set_title(f"({next(letters)}) {case.replace('case', 'Case ')}, "
                         f"{study.METHOD_LABELS[method]}")
            if absent:
                ax.text(0.02, 0.97, f"runs missing: {absent}", transform=ax.transAxes,
                        ha="left", va="top", fontsize=7, color="tab:red", fontweight="bold")
            if ax.get_legend_handles_labels()[0]:
                # where the curves leave room (cases 3-4 end low, cases 1-2 high), on a
                # translucent box so a line behind it stays readable
                ax.legend(loc="best", fontsize=6.5, ncol=2, frameon=True, framealpha=0.85,
                          edgecolor="none")
    for ax in axes[-1]:
        ax.set_xlabel("episode")
    for ax in axes[:, 0]:
        ax.set_ylabel("cumulated reward per episode")
    profile = grid.profile or "not recorded"
    fig.text(
        0.5, 0.0,
        f"Lines: mean over {len(grid.seeds)} seeds; shading: ± one standard deviation across "
        f"seeds. Each seed's curve is a trailing\nmoving average over {window} episodes. "
        f"Profile: {profile}; {grid.episodes} episodes per run."
        + ("" if args.reading == "reference" else f" Reading: {args.reading}.")
        + ("" if loaded.complete else
           f"\nPARTIAL GRID ({loaded.n_runs} of {loaded.n_runs_expected} runs): only lines "
           f"complete over all {len(grid.seeds)} seeds are drawn."),
        ha="center", va="top", fontsize=7,
    )
    fig.tight_layout()
    written = plotting.save(fig, name, out_dir)
    print(f"wrote {written[0]} and .pdf")


def main(argv: list[str] | None = None) -> None:
    learning_curves(("case1", "case2"), "fig7", argv)


if __name__ == "__main__":
    main()
