"""What every figure script shares: the plotting style, the command line (``arguments``),
``save``, and the learning-curve drawing of Figs. 7 and 8 (``learning_curves``).

Importing this module selects matplotlib's non-interactive Agg backend (figures are written to
files, never shown) and applies ``PLOT_STYLE``. Each transfer level keeps one colour in every
figure: ``"0"`` is the baseline (random initialisation), ``"1"`` ... ``"4"`` are n conv layers
transferred, ``"4+2fc"`` is the whole network (4 conv + 2 fc).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from shipcolav import architecture, paths  # noqa: E402
from shipcolav.analysis import load  # noqa: E402
from shipcolav.sim.cases import case_label  # noqa: E402

# Figure widths in inches: one journal column and the full page width.
WIDTH_SINGLE = 3.5
WIDTH_DOUBLE = 7.2
DPI = 150

PLOT_STYLE: dict[str, object] = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 11,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": False,
    "lines.linewidth": 1.4,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "pdf.fonttype": 42,  # embed TrueType, so text in the PDF stays text
}
plt.rcParams.update(PLOT_STYLE)

# Transfer levels in the order the legends list them.
LEVELS: tuple[str, ...] = ("0", "1", "2", "3", "4", "4+2fc")
# Okabe-Ito colours (distinguishable with the common colour-vision deficiencies); baseline black.
LEVEL_COLOURS: dict[str, str] = {
    "0": "#000000",
    "1": "#E69F00",
    "2": "#56B4E9",
    "3": "#009E73",
    "4": "#0072B2",
    "4+2fc": "#D55E00",
}


def rgb(colour: tuple[int, int, int]) -> tuple[float, float, float]:
    """A ``config`` colour (0-255 per channel, as pygame draws it) as matplotlib's 0-1 triple."""
    return (colour[0] / 255, colour[1] / 255, colour[2] / 255)


def level_colour(level: str | int) -> str:
    """The fixed colour of a transfer level (``0`` or ``"0"`` is the baseline)."""
    return LEVEL_COLOURS[str(level)]


def save(fig: Figure, name: str, out_dir: Path | None = None) -> list[Path]:
    """Write ``fig`` as ``{out_dir}/{name}.png`` (150 dpi) and ``.pdf``, then close it.

    Each file is written to a temporary name beside its target and moved into place with
    ``os.replace``, so a reader never sees a half-written figure. ``out_dir`` defaults to
    ``paths.FIGURES`` and is created if missing. Returns the two paths written.
    """
    out_dir = paths.FIGURES if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in ("png", "pdf"):
        target = out_dir / f"{name}.{fmt}"
        tmp = out_dir / f".{name}.{fmt}.{os.getpid()}.tmp"
        # No creation date in the PDF, so regenerating an unchanged figure gives the same bytes.
        metadata = {"CreationDate": None} if fmt == "pdf" else None
        try:
            fig.savefig(tmp, format=fmt, dpi=DPI, metadata=metadata)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        written.append(target)
    plt.close(fig)
    return written


# --- The command line every figure script shares ------------------------------------------------


def arguments(description: str, *, data: bool = True,
              figures: bool = True) -> argparse.ArgumentParser:
    """The command line every figure and table script shares: ``--data DIR`` (the results root it
    reads, or a table's output folder; default ``paths.DATA``) unless ``data`` is false (a figure
    drawn from the configuration alone, or from the paper's fixed data), and ``--figures DIR``
    (where figures go; default ``paths.FIGURES``) unless ``figures`` is false (a table). A script
    adds its own options to the parser returned. The defaults are read when this is called, so
    ``SHIPCOLAV_DATA`` / ``SHIPCOLAV_FIGURES`` (``paths``) still set them."""
    parser = argparse.ArgumentParser(description=description.strip().split("\n\n")[0])
    if data:
        parser.add_argument("--data", type=Path, default=paths.DATA,
                            help=f"results root: runs/, base/, grid.json (default {paths.DATA})")
    if figures:
        parser.add_argument("--figures", type=Path, default=paths.FIGURES,
                            help=f"folder the figures are written to (default {paths.FIGURES})")
    return parser


# --- Learning curves (Figs. 7 and 8) -------------------------------------------------------------

PANEL_METHODS = ("finetune", "feature_extraction")
CURVE_FIGURES: dict[str, tuple[str, ...]] = {"fig7": ("case1", "case2"), "fig8": ("case3", "case4")}
"""The paper's learning-curve figures and the cases (rows) each shows."""


def curve_arguments(description: str) -> argparse.ArgumentParser:
    """``arguments`` plus the learning-curve options: ``--reading NAME`` (a reading's runs, drawn
    into ``{figures}/readings/NAME/``) and ``--partial`` (a grid still training)."""
    parser = arguments(description)
    parser.add_argument("--reading", default="reference", metavar="NAME",
                        help="draw a reading's runs (shipcolav.readings; its unchanged "
                             "cases are the reference's) into figures/readings/NAME/")
    parser.add_argument("--partial", action="store_true",
                        help="grid still training: draw only the lines complete over every seed "
                             "and mark each panel 'runs missing: N'")
    return parser


def load_curves(name: str, cases: Sequence[str], args: argparse.Namespace) -> load.Study:
    """The runs of ``cases`` as ``curve_arguments`` asked for them (``args.data``, or the reading
    ``args.reading``), checked by ``load.load_study``; with ``--partial`` prints which lines are
    left out. Exits 1 naming every missing, short or foreign run
    (docs/guide/decisions.md#figure-scripts)."""
    data = args.data
    try:
        if args.reading != "reference":
            data = paths.reading_data(args.reading)
            loaded = load.load_reading(args.reading, partial=args.partial)
        else:
            loaded = load.load_study(data, cases=cases, partial=args.partial)
    except (load.StudyDataError, ValueError) as exc:
        sys.exit(f"{name}: cannot draw it from {data}:\n{exc}")
    if loaded.missing:
        left_out = ", ".join(f"{c}/{m}/layers={lv}" for c, m, lv in loaded.missing)
        print(f"{name}: partial grid, {loaded.n_runs} of {loaded.n_runs_expected} runs; lines "
              f"left out (incomplete): {left_out}")
    return loaded


def curve_figures(args: argparse.Namespace) -> Path:
    """Where a learning-curve figure goes: ``args.figures``, or ``{figures}/readings/NAME``."""
    if args.reading == "reference":
        return args.figures
    return args.figures / "readings" / args.reading


# --- Smoothing of the learning curves
# --------------------------------------------------------------------------

SMOOTHING_WINDOW = 10
"""Episodes in the trailing moving average of Figs. 7-8 (our choice; capped at the curve length).
The paper does not say whether or how its curves were smoothed."""


def smooth(curves: np.ndarray, window: int = SMOOTHING_WINDOW) -> np.ndarray:
    """Trailing moving average along the last axis.

    Args:
        curves: shape ``(..., n_episodes)``.
        window: episodes averaged; point e is the mean of episodes max(0, e - window + 1) ... e,
            so the first points average fewer episodes (no padding, no look-ahead).

    Returns:
        Same shape as ``curves``.
    """
    curves = np.asarray(curves, dtype=float)
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    n = curves.shape[-1]
    cumsum = np.cumsum(curves, axis=-1)
    shifted = np.zeros_like(cumsum)
    w = min(window, n)
    shifted[..., w:] = cumsum[..., :n - w]
    counts = np.minimum(np.arange(1, n + 1), w)
    return (cumsum - shifted) / counts



def learning_curves(loaded: load.Study, cases: Sequence[str],
                    reading: str = "reference") -> Figure:
    """The learning-curve figure of Figs. 7 and 8: one row per case of ``cases``, one panel per
    method (finetuning, feature extraction), the baseline and each level of that method.

    Each line is the mean over the grid's seeds of each seed's curve smoothed by a trailing moving
    average (``SMOOTHING_WINDOW`` episodes, stated in the caption), ± one standard
    deviation across seeds shaded. A line of ``loaded.missing`` (``--partial``) is left out and
    its panel marked "runs missing: N"; the caption then says the figure is partial."""
    grid = loaded.grid
    window = min(SMOOTHING_WINDOW, grid.episodes)
    fig, axes = plt.subplots(len(cases), len(PANEL_METHODS), sharex=True, squeeze=False,
                             figsize=(WIDTH_DOUBLE, 2.5 * len(cases) + 0.6))
    episodes = np.arange(1, grid.episodes + 1)
    letters = iter("abcdefgh")
    for row, case in zip(axes, cases, strict=True):
        for ax, method in zip(row, PANEL_METHODS, strict=True):
            lines = [("baseline", "0")] + [(method, lv)
                                           for lv in architecture.METHOD_LEVELS[method]]
            absent = sum(len(loaded.missing.get((case, m, lv), ())) for m, lv in lines)
            for line_method, level in lines:
                if (case, line_method, level) in loaded.missing:
                    continue
                smoothed = smooth(loaded.rewards(case, line_method, level), window)
                mean = smoothed.mean(axis=0)
                spread = smoothed.std(axis=0, ddof=1) if len(smoothed) > 1 else 0 * mean
                colour = level_colour(level)
                ax.plot(episodes, mean, color=colour, label=architecture.LEVEL_LABELS[level],
                        lw=1.6 if level == "0" else 1.2, zorder=3 if level == "0" else 2)
                ax.fill_between(episodes, mean - spread, mean + spread, color=colour,
                                alpha=0.15, lw=0)
            ax.set_title(f"({next(letters)}) {case_label(case)}, "
                         f"{architecture.METHOD_LABELS[method]}")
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
        + ("" if reading == "reference" else f" Reading: {reading}.")
        + ("" if loaded.complete else
           f"\nPARTIAL GRID ({loaded.n_runs} of {loaded.n_runs_expected} runs): only lines "
           f"complete over all {len(grid.seeds)} seeds are drawn."),
        ha="center", va="top", fontsize=7,
    )
    fig.tight_layout()
    return fig
