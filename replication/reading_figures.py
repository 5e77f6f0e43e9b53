"""Figs. 7-8 for every reading with runs, into figures/readings/<name>/ (``fig7.py --reading``).

A reading still training is drawn ``--partial`` (only its complete lines; the caption says so);
a complete one strictly. The reference's own Figs. 7-8 are ``fig7.py`` and ``fig8.py``.

    python replication/reading_figures.py
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from shipcolav import robustness, study

HERE = Path(__file__).resolve().parent


def _script(name: str):
    spec = importlib.util.spec_from_file_location(f"replication_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    fig7 = _script("fig7")
    for name in robustness.readings_with_runs()[1:]:
        complete = study.load_reading(name, partial=True).complete
        for cases, figure in ((("case1", "case2"), "fig7"), (("case3", "case4"), "fig8")):
            fig7.learning_curves(cases, figure, ["--reading", name]
                                 + ([] if complete else ["--partial"]))


if __name__ == "__main__":
    main()
