"""Case files: a case written as TOML, read and checked before any simulation, and the entry
point of ``shipcolav/Custom-v0``.

The one place a case is read from a file. The simulator (``shipcolav.sim``) receives the checked
description (``encounters.CaseSpec``), never a path; the format and its checks are
``shipcolav.sim.encounters``'s (docs/guide/cases.md). A file may also carry a ``[generator]`` table
(``RECORD_TABLES``): how it was made and what its checks found (``shipcolav.cases.generate``),
which is not part of the case and is left out of it here.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from shipcolav.sim.encounters import CaseError, CaseSpec, builtin_case
from shipcolav.sim.env import ShipEnv
from shipcolav.sim.scenarios import Case

RECORD_TABLES = ("generator",)
"""Top-level tables a case file may carry beside the case: a record of how it was made
(``shipcolav.cases.generate``), never read as part of the case."""


def _parse(path: str | Path) -> dict[str, Any]:
    """The parsed TOML of the file at ``path``; a one-line ``CaseError`` naming it otherwise."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(f"case file {path}: cannot read it ({type(exc).__name__}: "
                        f"{getattr(exc, 'strerror', None) or exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case file {path}: not valid TOML ({exc})") from None


def load_toml(path: str | Path) -> CaseSpec:
    """Read and check the case file at ``path`` (the one place a case is read from a file); its
    ``RECORD_TABLES`` are left out."""
    data = {key: value for key, value in _parse(path).items()
            if not (key in RECORD_TABLES and isinstance(value, dict))}
    return CaseSpec.from_mapping(data, f"case file {path}")


def load_record(path: str | Path) -> dict[str, Any] | None:
    """The ``[generator]`` table of the case file at ``path``: its draws and its scripted checks
    (``shipcolav.cases.generate``); None for a case written by hand."""
    table = _parse(path).get(RECORD_TABLES[0])
    return table if isinstance(table, dict) else None


def case_argument(text: str | Path | Case | CaseSpec) -> str | Case | CaseSpec:
    """A case as a user names it: a built-in name, or a path to a case file (``*.toml``, read
    and checked here). What the CLI's ``--case`` and ``gym.make(..., case=...)`` accept."""
    if isinstance(text, (Case, CaseSpec)):
        return text
    if isinstance(text, Path) or str(text).lower().endswith(".toml"):
        return load_toml(text)
    builtin_case(str(text))  # a CaseError listing the built-in cases
    return str(text)


def make_env(case: str | Path | Case | CaseSpec, **kwargs: Any) -> ShipEnv:
    """The entry point of ``shipcolav/Custom-v0``: ``gym.make("shipcolav/Custom-v0",
    case="my_case.toml")`` reads and checks the case file here (``case_argument``),
    outside the simulator, then makes ``env.ShipEnv`` from the checked description."""
    return ShipEnv(case=case_argument(case), **kwargs)
