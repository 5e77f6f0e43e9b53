"""The case registry: the names of §4.1's cases, as ``scenarios.CASES`` holds them.

``scenarios.CASES`` is the one registry of the cases: per case its name, own ship, target ships,
``label`` and ``title``. It enters every run's configuration hash, so the lists the rest of the
package keys by (the environment's registration, the DQN configuration, the grid, the figures, the
CLI) are derived from it here rather than written again.
"""

from __future__ import annotations

from shipcolav import scenarios

BASE_CASE = "base"
"""The case the base network is trained in (§4.1); every other case is a target case."""

CASE_NAMES: tuple[str, ...] = tuple(scenarios.CASES)
"""Every case, the base case first (the order of ``scenarios.CASES``)."""

TARGET_CASES: tuple[str, ...] = tuple(name for name in CASE_NAMES if name != BASE_CASE)
"""The cases with transfer runs (§4.1): case1 ... case4."""
