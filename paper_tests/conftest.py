"""Test-session defaults, set before any test module imports pygame or torch, and the shared
helpers (``_fake_study``, ``_grid_runs``, ``_q_tables``, ``_scripts``) importable from every folder.

The folders mirror the package's layers (``sim/``, ``cases/``, ``readings/``, ``runs/``,
``agent/``, ``analysis/``, ``study/``, ``report/``, ``cli/``), then ``data/`` checks the committed
results (data/, REPORT.md, README's generated sections, figures/) and ``repo/`` the repository
itself (layout, comments, links, the scripts that run it)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

HELPERS = str(Path(__file__).resolve().parent)
if HELPERS not in sys.path:
    sys.path.insert(0, HELPERS)  # the helpers beside this file, whichever folder a test is in

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame draws off screen; no display
os.environ.setdefault("OMP_NUM_THREADS", "1")  # tests share a small machine
