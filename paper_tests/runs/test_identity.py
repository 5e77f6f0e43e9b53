"""A run's identity is declared, not discovered (``identity.IDENTITY_CONSTANTS``).

The configuration hash covers the simulator constants that ``IDENTITY_CONSTANTS`` names and no
other: a new constant in a simulator module (a colour of ``sim/render.py``) re-keys no stored run,
a changed declared value re-keys every one, and every UPPERCASE name of the simulator's modules is
declared either as identity or, on purpose, as ``NOT_IDENTITY``. That every stored run keeps its
hash is ``test_freeze.py``'s check of the stored runs."""

from __future__ import annotations

import importlib
import json
import types

import pytest

from shipcolav import paths
from shipcolav.runs import identity, results
from shipcolav.sim import config, render

BASE = paths.PAPER_DATA / "base" / results.CONFIG_FILE


def _uppercase_names(module_name: str) -> set[str]:
    """The module-level UPPERCASE names of ``shipcolav.sim.{module_name}`` that hold a value (no
    module, function or class): what the version-2 hash once found by reflection."""
    module = importlib.import_module(f"shipcolav.sim.{module_name}")
    found = set()
    for name, value in vars(module).items():
        bare = name.lstrip("_")
        if (bare and bare[0].isalpha() and bare.upper() == bare
                and not isinstance(value, (types.ModuleType, types.FunctionType, type))):
            found.add(name)
    return found


def _stored_base() -> tuple[dict, str]:
    stored = json.loads(BASE.read_text(encoding="utf-8"))
    return stored["config"], stored["config_hash"]


def test_every_simulator_constant_is_declared_identity_or_not_on_purpose() -> None:
    declared = set(identity.IDENTITY_CONSTANTS)
    left_out = set(identity.NOT_IDENTITY)
    assert not declared & left_out
    assert len(declared) == len(identity.IDENTITY_CONSTANTS), "a constant declared twice"
    undeclared = sorted(f"{module}.{name}" for module in identity.SIMULATOR_MODULES
                        for name in _uppercase_names(module)
                        if (module, name) not in declared | left_out)
    assert not undeclared, (
        "new simulator constants: declare each in identity.IDENTITY_CONSTANTS (re-keys every "
        f"stored run) or in identity.NOT_IDENTITY (changes no behaviour): {undeclared}")
    missing = sorted(f"{m}.{n}" for m, n in declared | left_out if n not in _uppercase_names(m))
    assert not missing, f"declared but not in the simulator: {missing}"


@pytest.mark.data
def test_the_declared_constants_give_the_stored_base_hash() -> None:
    base, stored_hash = _stored_base()
    assert identity.config_hash(base) == stored_hash


@pytest.mark.data
def test_a_new_constant_in_render_re_keys_nothing(monkeypatch) -> None:
    base, stored_hash = _stored_base()
    monkeypatch.setattr(render, "COLOUR_OF_A_NEW_LEGEND", (1, 2, 3), raising=False)
    monkeypatch.setattr(render, "_LEGEND_MARGIN_PX", 4, raising=False)
    assert identity.config_hash(base) == stored_hash


@pytest.mark.data
@pytest.mark.parametrize(("module", "name", "value"), [
    (config, "SIM_DT", 99.0),
    (render, "MIN_SHIP_LENGTH_PX", 99),
])
def test_a_changed_declared_constant_re_keys(monkeypatch, module, name, value) -> None:
    assert (module.__name__.rsplit(".", 1)[1], name) in identity.IDENTITY_CONSTANTS
    base, stored_hash = _stored_base()
    monkeypatch.setattr(module, name, value)
    assert identity.config_hash(base) != stored_hash
