"""The repository's fixed top level and the package's layers (docs/guide/decisions.md#layout,
#layers).

The package is eight subpackages, lowest first (``shipcolav.SUBPACKAGES``), and six top-level
modules (``__init__``, ``__main__``, ``cli``, and ``paths``, ``architecture`` and ``options``,
which every layer above ``sim/`` may read). Each subpackage's docstring says which layers below it
it may import ("May import:"); every import of every module, including imports inside functions,
is read with ``ast`` (no module is imported) and checked against it, and no chain of imports among
the package's modules may come back to where it started. ``sim/`` imports nothing outside itself
and opens no file. docs/guide/layout.md's module map is what
``replication/layout.py`` writes.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

from _scripts import load_script

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "src" / "shipcolav"
layout = load_script("layout")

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

SUBPACKAGES = ("sim", "cases", "readings", "runs", "agent", "analysis", "study", "report")
"""The layers as this test knows them; shipcolav.SUBPACKAGES must say the same."""

SHARED = ("paths", "architecture", "options")
"""Top-level modules that every layer above ``sim/`` may import: each imports nothing above
``sim/``."""

TOP_MODULES = {"__init__": {"sim"}, "paths": set(), "architecture": {"sim"}, "options": set(),
               "__main__": {"cli"}, "cli": {*SUBPACKAGES, *SHARED}}
"""What each top-level module may import (subpackages, or top modules by name)."""

# replication/ reads results; it never trains (docs/guide/decisions.md#layers).
TRAINING_MODULES = {"agent.replay", "agent.dqn", "agent.bf16", "agent.transfer",
                    "agent.checkpoint", "study.grid", "study.regeneration", "study.verify",
                    "cli", "__main__"}


@functools.cache
def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name below shipcolav (``sim.env``, ``cli``)."""
    found = {p.stem: p for p in sorted(PACKAGE.glob("*.py"))}
    for sub in sorted(p for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()):
        for p in sorted(sub.glob("*.py")):
            found[sub.name if p.stem == "__init__" else f"{sub.name}.{p.stem}"] = p
    return found


def _imports(path: Path) -> set[str]:
    """The package modules ``path`` imports, by dotted name below shipcolav (a subpackage
    imported as such counts as its ``__init__``, by the subpackage's name)."""
    return set(_parsed_imports(path))


@functools.cache
def _parsed_imports(path: Path) -> frozenset[str]:
    """``_imports`` of ``path``, each file parsed once per session."""
    modules = _modules()
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()

    def add(dotted: str) -> None:
        if dotted.startswith("shipcolav."):
            name = dotted[len("shipcolav."):]
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name:
                found.add(name)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            if node.module == "shipcolav" or node.module.split(".")[0] == "shipcolav":
                for alias in node.names:  # from shipcolav.sim import env: the module sim.env
                    full = f"{node.module}.{alias.name}"
                    if full[len("shipcolav."):] in modules:
                        add(full)
                    elif node.module != "shipcolav":
                        add(node.module)
    return frozenset(found)


def _layer(name: str) -> str:
    return name.split(".")[0]


def _closure(start: set[str]) -> set[str]:
    modules, seen, todo = _modules(), set(), list(start)
    while todo:
        name = todo.pop()
        if name in seen or name not in modules:
            continue
        seen.add(name)
        todo.extend(_imports(modules[name]))
    return seen


@pytest.mark.parametrize("entry", TOP_LEVEL)
def test_top_level_layout_exists(entry: str) -> None:
    path = REPO / entry
    assert path.is_dir() if entry.endswith("/") else path.is_file(), f"layout: {entry} missing"


def test_the_package_states_its_layers() -> None:
    import shipcolav

    assert shipcolav.SUBPACKAGES == SUBPACKAGES
    present = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert present == set(SUBPACKAGES), f"subpackages on disk: {sorted(present)}"


def test_every_module_sits_in_a_subpackage() -> None:
    loose = sorted(n for n in _modules() if "." not in n and n not in SUBPACKAGES
                   and n not in TOP_MODULES)
    assert not loose, f"modules at the top of shipcolav/: {loose} (only {sorted(TOP_MODULES)})"


@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_a_subpackage_may_import_only_layers_below_it(sub: str) -> None:
    allowed = set(layout.may_import(sub))
    below = set(SUBPACKAGES[:SUBPACKAGES.index(sub)])
    assert allowed <= below, f"shipcolav.{sub} may import layers above it: {allowed - below}"


@pytest.mark.parametrize("name", sorted(_modules()))
def test_imports_flow_one_way(name: str) -> None:
    path = _modules()[name]
    layer = _layer(name)
    if layer in SUBPACKAGES:
        allowed = {layer, *layout.may_import(layer)} | (set(SHARED) if layer != "sim" else set())
    else:
        allowed = TOP_MODULES[name] | {name}
    wrong = sorted(m for m in _imports(path) if _layer(m) not in allowed)
    assert not wrong, f"shipcolav.{name} imports {wrong}; its layer may import {sorted(allowed)}"


def _cycle() -> list[str]:
    """One chain of imports among the package's modules that returns to its start, or []."""
    modules = _modules()
    graph = {name: sorted(_imports(path) - {name}) for name, path in modules.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(name: str) -> list[str]:
        state[name] = 1
        path.append(name)
        for nxt in graph.get(name, ()):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[name] = 2
        path.pop()
        return []

    for name in sorted(graph):
        if name not in state and (found := visit(name)):
            return found
    return []


def test_no_import_circle_in_the_package() -> None:
    """Every import counts, those inside functions too: a circle is two modules that cannot be
    read, or changed, one without the other."""
    circle = _cycle()
    assert not circle, f"import circle: {' -> '.join(circle)}"


def test_the_circle_finder_finds_a_circle(monkeypatch: pytest.MonkeyPatch) -> None:
    real = _imports
    modules = _modules()

    def with_a_circle(path: Path) -> set[str]:
        found = real(path)
        return found | {"sim.env"} if path == modules["sim.config"] else found

    monkeypatch.setitem(globals(), "_imports", with_a_circle)
    circle = _cycle()
    assert circle and circle[0] == circle[-1] and "sim.config" in circle, circle


FILE_CALLS = {"open", "read_text", "write_text", "read_bytes", "write_bytes", "load", "loads_file",
              "mkdir", "unlink", "replace", "rename", "save", "iterdir", "glob", "rglob"}


@pytest.mark.parametrize("name", sorted(n for n in _modules() if _layer(n) == "sim"))
def test_the_simulator_opens_no_file(name: str) -> None:
    """No call under sim/ reads or writes a file (``open``, ``Path.read_text``, ``json.load``,
    ``torch.save``...): files belong to ``runs/``, the checkpoint to ``agent/``, and a case file
    is parsed above ``sim/``, which receives the validated description."""
    tree = ast.parse(_modules()[name].read_text(encoding="utf-8"))
    calls = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if called in FILE_CALLS:
                calls.append(f"line {node.lineno}: {called}()")
    assert not calls, f"shipcolav.{name} touches files: {calls}"


SCRIPTS = sorted((REPO / "replication").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_replication_scripts_never_train(script: Path) -> None:
    tree = ast.parse(script.read_text(encoding="utf-8"))
    direct = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
              for a in n.names}
    direct |= {n.module.split(".")[0] for n in ast.walk(tree)
               if isinstance(n, ast.ImportFrom) and n.module}
    assert "torch" not in direct, f"{script.name} imports torch"
    reached = _closure(_imports(script))
    training = sorted(reached & TRAINING_MODULES)
    assert not training, f"{script.name} reaches training code: {training}"


# --- The module map of docs/guide/layout.md -------------------------------------------------------


def test_the_module_map_of_the_docs_is_the_package() -> None:
    text = layout.LAYOUT.read_text(encoding="utf-8")
    begin, end = layout.MARKERS
    assert begin in text and end in text, f"docs/guide/layout.md lacks the markers {layout.MARKERS}"
    found = text.split(begin, 1)[1].split(end, 1)[0].strip()
    assert found == layout.section(), ("docs/guide/layout.md's map is stale: run "
                                       "replication/layout.py")
