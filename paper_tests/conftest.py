"""Test-session defaults, set before any test module imports pygame or torch, and the shared
helpers (``_fake_study``, ``_grid_runs``, ``_q_tables``, ``_scripts``) importable from every folder,
and the one session fixture (``smoke_base_grid``, a trained smoke base grid the tests copy).

The folders mirror the package's layers (``sim/``, ``cases/``, ``readings/``, ``runs/``,
``agent/``, ``analysis/``, ``study/``, ``report/``, ``cli/``), then ``data/`` checks the committed
results (data/, REPORT.md, README's generated sections, figures/) and ``repo/`` the repository
itself (layout, comments, links, the scripts that run it)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

HELPERS = str(Path(__file__).resolve().parent)
if HELPERS not in sys.path:
    sys.path.insert(0, HELPERS)  # the helpers beside this file, whichever folder a test is in

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame draws off screen; no display
os.environ.setdefault("OMP_NUM_THREADS", "1")  # tests share a small machine


@pytest.fixture(scope="session")
def smoke_base_grid(tmp_path_factory) -> Path:
    """The smoke profile's base runs trained once by the grid (one job), for the tests that
    damage, resume or rerun a finished grid: each copies it and never writes here. Under
    pytest-xdist (``-n``) the test processes share one: the first trains it under a file lock
    into the session's common temporary folder, the others wait and read it."""
    from filelock import FileLock

    from shipcolav.runs import results
    from shipcolav.study import grid

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # one folder above each worker's own: the whole session's
    out = root / "smoke_base_grid"
    with FileLock(str(out) + ".lock"):
        if not (out / results.GRID_FILE).is_file():  # written last by the grid
            summary = grid.run_grid("smoke", out, jobs=1, cases=("base",), progress=False)
            assert summary["counts"]["done"] >= 1 and summary["counts"]["failed"] == 0, summary
    return out
