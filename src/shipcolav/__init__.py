"""shipcolav: a tested replication of Wang & Jin (2024), transfer RL for ship collision avoidance.

Importing the package registers one Gymnasium environment per built-in case: the paper's
(``shipcolav.sim.cases``) as ``shipcolav/Base-v0`` and ``shipcolav/Case1-v0`` ...
``shipcolav/Case4-v0``,
Imazu's situations (``shipcolav.sim.imazu``) as ``shipcolav/Imazu01-v0`` ...
``shipcolav/Imazu22-v0``, and ``shipcolav/Custom-v0`` for a case of one's own:
``gym.make("shipcolav/Custom-v0", case="my_case.toml")`` (docs/guide/cases.md). Torch is not
imported here.

The package is layered, lowest first (``SUBPACKAGES``; docs/guide/layout.md draws it): ``sim`` (the
simulator), ``cases`` (case files and the encounter generator), ``readings`` (the readings of the
paper's unknowns), ``runs`` (a run on disk), ``agent`` (the learner), ``analysis`` (the stored
study judged), ``study`` (the grid, and the checks that a run reproduces) and ``report`` (figures
and watching). Each subpackage's docstring says what it may import;
``paper_tests/repo/test_layout.py`` checks every import against it, and that no import circle
closes. At the top sit ``cli`` (the
command line), ``__main__``, and three modules that import nothing above ``sim/`` and that every
layer above ``sim/`` may read: ``paths`` (where files are), ``architecture`` (the network's layer
names, the transfer configurations and their words) and ``options`` (a command's options,
declared once, from which ``cli`` builds its parsers).
"""

from __future__ import annotations

__version__ = "0.1.0"

SUBPACKAGES = ("sim", "cases", "readings", "runs", "agent", "analysis", "study", "report")
"""The layers, lowest first: a subpackage imports only from those before it that its docstring's
"May import" names."""

from shipcolav.sim import cases, imazu  # noqa: E402 -- after __version__, which the submodules may read

ENV_IDS = {name: f"shipcolav/{name.capitalize()}-v0" for name in cases.CASE_NAMES}
"""The paper's cases' Gymnasium ids."""

IMAZU_ENV_IDS = {name: imazu.env_id(name) for name in imazu.CASES}
"""Imazu's situations' Gymnasium ids."""

CUSTOM_ENV_ID = "shipcolav/Custom-v0"
"""A case of one's own: ``case=`` a case file's path, a ``CaseSpec`` or a built-in name."""


def _register() -> None:
    import gymnasium

    for name, env_id in (*ENV_IDS.items(), *IMAZU_ENV_IDS.items()):
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point="shipcolav.sim.env:ShipEnv", kwargs={"case": name}
            )
    if CUSTOM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=CUSTOM_ENV_ID, entry_point="shipcolav.cases.case_files:make_env")


_register()
