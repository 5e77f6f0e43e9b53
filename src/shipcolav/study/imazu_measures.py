"""The Imazu study's similarity measures, made from its networks: ``data/imazu/similarity.json``.

The measures of any similarity study (``shipcolav.study.cases_measures``), of Imazu's 22
situations from the study's base network (``imazu_study.BASE``, the ``bf16`` reading's) in bf16,
their descriptors from data/imazu.json. A situation is measured once all 30 of its runs are
complete; ``SITUATION ...`` measures only those.

    python -m shipcolav.study.imazu_measures [--out data/imazu] [SITUATION ...]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from shipcolav.analysis import imazu_similarity as imazu
from shipcolav.study import cases_measures, cases_study, imazu_study
from shipcolav.study.imazu_study import BASE, OUT


def _spec(base: Path) -> cases_study.Spec:
    return imazu_study.spec(imazu_study.PROFILES["registered"], base)


def complete_runs(case: str, out: Path) -> int:
    """How many of the situation's registered runs (``LINES`` x seeds) are complete."""
    return cases_measures.complete_runs(_spec(BASE), case, out)


def measure(out: Path = OUT, base: Path = BASE, cases: list[str] | None = None,
            partial: bool = False) -> Path:
    """Bring ``out/similarity.json`` up to date (``cases_measures.measure``); returns its path."""
    return cases_measures.measure(_spec(base), out, cases, partial)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m shipcolav.study.imazu_measures",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"the study's root (default {OUT})")
    parser.add_argument("situations", nargs="*", choices=[[], *imazu.SITUATIONS], default=[],
                        metavar="SITUATION", help="only these (default: every situation)")
    args = parser.parse_args(argv)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    try:
        print(f"up to date: {measure(args.out, BASE, list(args.situations) or None)}")
    except (ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
