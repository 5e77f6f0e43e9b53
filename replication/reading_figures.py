"""Figs. 7-8 for every reading with runs, into figures/readings/<name>/ (as ``fig7.py --reading``).

A reading still training is drawn ``--partial`` (only its complete lines; the caption says so);
a complete one strictly. A case the reading omits (``Reading.omitted``) has no row. The
reference's own Figs. 7-8 are ``fig7.py`` and ``fig8.py``.

    python replication/reading_figures.py [--figures DIR]
"""

from __future__ import annotations

import argparse

from shipcolav import readings
from shipcolav.analysis import load, robustness
from shipcolav.report import plotting


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)
    for name in robustness.readings_with_runs()[1:]:
        complete = load.load_reading(name, partial=True).complete
        curves = argparse.Namespace(data=None, figures=args.figures, reading=name,
                                    partial=not complete)
        for figure, shown in plotting.CURVE_FIGURES.items():
            # a case the reading does not run (template: case2, case3) has no row
            cases = tuple(c for c in shown if c not in readings.READINGS[name].omitted)
            loaded = plotting.load_curves(figure, cases, curves)
            written = plotting.save(plotting.learning_curves(loaded, cases, name), figure,
                                    plotting.curve_figures(curves))
            print(f"wrote {written[0]} and .pdf")


if __name__ == "__main__":
    main()
