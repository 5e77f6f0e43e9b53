"""Fig. 8 of Wang & Jin (2024): reward per episode in cases 3 and 4, finetuning and feature
extraction, every transfer level against the baseline (§5.2).

Drawn exactly as Fig. 7 (``fig7.learning_curves``: mean over seeds, ± one standard deviation
shaded, trailing moving average stated in the caption); exits 1 naming every missing or foreign
run; ``--partial`` draws only the complete lines and marks each panel lacking any "runs missing:
N" (for a grid still training). Writes figures/fig8.png and figures/fig8.pdf.

    python replication/fig8.py [--data DIR] [--partial]
"""

from __future__ import annotations

from fig7 import learning_curves


def main(argv: list[str] | None = None) -> None:
    learning_curves(("case3", "case4"), "fig8", argv)


if __name__ == "__main__":
    main()
