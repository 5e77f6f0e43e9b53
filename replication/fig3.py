"""Fig. 3 of Wang & Jin (2024): the baseline and the two transfer methods (§3.3), as what each
configuration does to each layer.

Rows: the ten configurations of every target case (baseline; finetuning 1-4 conv and
4 conv + 2 fc; feature extraction 1-4 conv). Columns: the network's six layers, input to output.
Each cell: randomly initialised, copied from the base network and trained on, or copied and
frozen. Drawn from ``shipcolav.architecture.CONFIGURATIONS`` and ``architecture.layer_roles``,
which paper_tests/study/test_study.py checks against the network's ``TRANSFER_LEVELS`` and
against what ``transfer.build_network`` copies and freezes. Needs no results. Writes
figures/fig3.png and figures/fig3.pdf.

    python replication/fig3.py [--figures DIR]
"""

from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.patches import Patch, Rectangle

from shipcolav import architecture
from shipcolav.report import plotting

ROLE_STYLE = {  # role -> (legend text, fill, hatch)
    "random": ("random initialisation, trained", "#F2F2F2", ""),
    "copied_trained": ("copied from the base network, trained (finetuning)", "#E69F00", ""),
    "copied_frozen": ("copied from the base network, frozen (feature extraction)", "#0072B2",
                      "///"),
}
LAYER_TEXT = {
    "conv1": "conv1\n32@8×8/4", "conv2": "conv2\n64@4×4/2", "conv3": "conv3\n64@3×3/1",
    "conv4": "conv4\n200@7×7/1", "fc_value": "fc value\n200→1",
    "fc_advantage": "fc advantage\n200→7",
}


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)
    rows = architecture.CONFIGURATIONS
    fig, ax = plt.subplots(figsize=(plotting.WIDTH_DOUBLE, 4.6))
    for r, (method, level) in enumerate(rows):
        for c, role in enumerate(architecture.layer_roles(method, level).values()):
            _, fill, hatch = ROLE_STYLE[role]
            ax.add_patch(Rectangle((c + 0.04, r + 0.06), 0.92, 0.88, facecolor=fill,
                                   edgecolor="0.35", lw=0.6, hatch=hatch))
    ax.set_xlim(0, len(architecture.LAYERS))
    ax.set_ylim(len(rows), 0)
    ax.set_xticks([c + 0.5 for c in range(len(architecture.LAYERS))],
                  [LAYER_TEXT[layer] for layer in architecture.LAYERS])
    ax.xaxis.tick_top()
    ax.set_yticks([r + 0.5 for r in range(len(rows))],
                  [architecture.LEVEL_LABELS[level] for _, level in rows])
    ax.tick_params(length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
    # Method brackets to the left of the level names (the baseline's row names itself).
    for method in architecture.METHODS[1:]:
        members = [r for r, (m, _) in enumerate(rows) if m == method]
        top, bottom = min(members), max(members) + 1
        x = -0.95
        ax.plot([x, x], [top + 0.12, bottom - 0.12], color="0.2", lw=1, clip_on=False)
        ax.text(x - 0.08, (top + bottom) / 2, architecture.METHOD_LABELS[method], rotation=90,
                ha="right", va="center", fontsize=8.5, clip_on=False)
    ax.axvline(4, color="0.2", lw=1, ls=(0, (2, 2)))
    ax.text(2, len(rows) + 0.35, "feature extractor (4 conv)", ha="center", va="top", fontsize=8)
    ax.text(5, len(rows) + 0.35, "dueling head (2 fc)", ha="center", va="top", fontsize=8)
    handles = [Patch(facecolor=fill, edgecolor="0.35", hatch=hatch, label=text)
               for text, fill, hatch in ROLE_STYLE.values()]
    fig.legend(handles=handles, loc="lower center", ncol=1, frameon=False, fontsize=8,
               bbox_to_anchor=(0.5, -0.13))
    written = plotting.save(fig, "fig3", args.figures)
    print(f"wrote {written[0]} and .pdf")


if __name__ == "__main__":
    main()
