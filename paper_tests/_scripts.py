"""The figure and report scripts of ``replication/``, loaded as modules (they are scripts, not a
package, so a test loads one from its file)."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from shipcolav import paths

REPLICATION = paths.REPO_ROOT / "replication"


def load_script(name: str, register: bool = False) -> ModuleType:
    """``replication/{name}.py`` as the module ``replication_{name}``, run afresh; ``register``
    also enters it in ``sys.modules`` (when no module of that name is there yet)."""
    module_name = f"replication_{name}"
    spec = importlib.util.spec_from_file_location(module_name, REPLICATION / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if register:
        sys.modules.setdefault(module_name, module)
    return module
