"""The repository's fixed top level (SPEC, "Layout") and the one-way imports of STYLE.md.

Imports are read with ``ast`` (no module is imported), including imports inside functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "src" / "shipcolav"

TOP_LEVEL = [
    "src/shipcolav/",
    "replication/",
    "data/",
    "figures/",
    "paper_tests/",
    "run_all.sh",
    "environment.lock",
    "pyproject.toml",
    "README.md",
    ".ci/run",
]

# STYLE.md: configuration -> dynamics -> colregs/reward -> scenarios -> env/render -> network ->
# transfer -> replay/dqn -> results/evaluate -> grid -> cli. A module may import modules of its own
# level or lower, never higher. ``paths`` sits with the configuration; ``scripted`` (scripted
# policies, clients of the environment) with env/render; ``plotting`` with results. Modules not
# written yet are skipped; a module that exists but is not listed here fails the test.
# ``results`` is the storage layer (file formats, atomic writes) and imports nothing of the
# package: the training loop writes through it and the figure scripts read through it, so it sits
# at the bottom with config rather than where STYLE.md's data-flow list names it.
LEVELS: list[tuple[str, ...]] = [
    ("config", "paths", "results", "architecture", "labels",
     "study_statistics"),  # labels and study_statistics: pure, on names and arrays
    ("dynamics",),
    ("colregs", "reward"),
    # cases: the names derived from scenarios.CASES, which readings, the package's environment
    # registration (__init__) and everything above read
    ("scenarios", "cases", "readings", "__init__"),
    # rollout: the one episode loop (and replays), which the scripted policies run through
    ("env", "render", "scripted", "identity", "rollout"),
    ("watch",),  # the viewer
    ("network",),
    ("transfer",),
    ("replay", "dqn"),
    ("evaluate", "plotting", "study", "claims", "paper_claims", "prose", "robustness",
     "similarity"),
    ("grid", "probing"),
    ("cli", "__main__"),
]
RANK = {name: rank for rank, names in enumerate(LEVELS) for name in names}

# replication/ reads results; it never trains (STYLE.md, 1).
TRAINING_MODULES = {"replay", "dqn", "transfer", "grid", "cli", "__main__"}


def _imported_modules(path: Path, package_relative: bool) -> set[str]:
    """Top-level names of everything ``path`` imports; ``shipcolav.x`` (or ``.x``) gives ``x``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level and package_relative:  # from . import x / from .x import y
                base = f"shipcolav.{node.module}" if node.module else "shipcolav"
            else:
                base = node.module or ""
            if base == "shipcolav":  # from shipcolav import config, paths
                found.update(f"shipcolav.{alias.name}" for alias in node.names)
            else:
                found.add(base)
    return found


def _package_imports(path: Path, package_relative: bool) -> set[str]:
    """The shipcolav modules ``path`` imports, by short name (``config``, ``env``...)."""
    names = set()
    for module in _imported_modules(path, package_relative):
        parts = module.split(".")
        if parts[0] == "shipcolav" and len(parts) > 1 and (PACKAGE / f"{parts[1]}.py").exists():
            names.add(parts[1])
    return names


def _package_modules() -> dict[str, Path]:
    return {p.stem: p for p in sorted(PACKAGE.glob("*.py"))}


def _closure(start: set[str]) -> set[str]:
    """Every package module reached from ``start`` by following imports."""
    modules, seen, todo = _package_modules(), set(), list(start)
    while todo:
        name = todo.pop()
        if name in seen or name not in modules:
            continue
        seen.add(name)
        todo.extend(_package_imports(modules[name], package_relative=True))
    return seen


@pytest.mark.parametrize("entry", TOP_LEVEL)
def test_top_level_layout_exists(entry: str) -> None:
    path = REPO / entry
    assert path.is_dir() if entry.endswith("/") else path.is_file(), f"SPEC layout: {entry} missing"


def test_every_package_module_has_a_level() -> None:
    unlisted = sorted(set(_package_modules()) - set(RANK))
    assert not unlisted, f"place {unlisted} in LEVELS (STYLE.md's import order)"


@pytest.mark.parametrize("name", sorted(set(_package_modules()) & set(RANK)))
def test_imports_flow_one_way(name: str) -> None:
    path = _package_modules()[name]
    higher = {
        other: LEVELS[RANK[other]]
        for other in _package_imports(path, package_relative=True)
        if other in RANK and RANK[other] > RANK[name]
    }
    assert not higher, f"shipcolav.{name} (level {LEVELS[RANK[name]]}) imports higher: {higher}"


SCRIPTS = sorted((REPO / "replication").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_replication_scripts_never_train(script: Path) -> None:
    direct = _imported_modules(script, package_relative=False)
    assert "torch" not in {m.split(".")[0] for m in direct}, f"{script.name} imports torch"
    reached = _closure(_package_imports(script, package_relative=False))
    training = sorted(reached & TRAINING_MODULES)
    assert not training, f"{script.name} reaches training code: {training}"
