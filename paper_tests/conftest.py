"""Test-session defaults, set before any test module imports pygame or torch."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame draws off screen; no display
os.environ.setdefault("OMP_NUM_THREADS", "1")  # tests share a small machine
