"""Paths as the run files record them: relative to the results root, never absolute, so a clone
of the repository finds a run's base checkpoint wherever it lies (every stored file is of this
form: ``test_verify`` checks that none names an absolute path).
"""

from __future__ import annotations

import os
from pathlib import Path


def is_run_dir(directory: Path) -> bool:
    """Whether ``directory`` is ``{root}/runs/{case}/{method}/layers=L/seed=S``."""
    return len(directory.parents) > 4 and directory.parents[3].name == "runs"


def results_root_of(run_directory: str | os.PathLike) -> Path:
    """The results root holding a run directory ``{root}/runs/{case}/{method}/layers=L/seed=S``
    (ValueError for any other path)."""
    directory = Path(run_directory)
    if not is_run_dir(directory):
        raise ValueError(f"{directory} is not a run directory "
                         "({root}/runs/{case}/{method}/layers={level}/seed={seed})")
    return directory.parents[4]


def relative_path(path: str | os.PathLike, root: str | os.PathLike) -> str:
    """``path`` as the run files record it: relative to the results root ``root`` (with ``..``
    where it lies outside it, as ``data/readings/head-on`` names ``../../base/model.pt``), in
    POSIX form, never absolute; ``resolve_path`` reads it back."""
    relative = os.path.relpath(os.path.abspath(path), os.path.abspath(root))
    return Path(relative).as_posix()


def resolve_path(recorded: str | os.PathLike, root: str | os.PathLike) -> Path:
    """The file a recorded path names: ``root / recorded`` (normalised) for the relative form of
    ``relative_path``; an absolute path (a file of one's own written elsewhere) as it stands."""
    path = Path(recorded)
    return path if path.is_absolute() else Path(os.path.normpath(Path(root) / path))
