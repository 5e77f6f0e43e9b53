"""Where a training run's files live, what they hold, and how they are written (atomically).

It is the one home of every run file's name, format, writer and reader (the formats' manual
below included), so that a writer and its reader never drift apart; what config.json records of
the code and the machine is ``shipcolav.runs.provenance``'s.

Layout: one directory per run, named by what made it, never by time
(docs/guide/decisions.md#run-files)::

    {root}/runs/{case}/{method}/layers={level}/seed={seed}/
        config.json   the full DQNConfig, its hash, shipcolav version, git commit, library versions
                      and CPU; a transfer's base checkpoint as a path relative to {root}
                      (``relative_path``) with its sha256 (``CHECKPOINT_SHA256``)
        curve.csv     one row per episode (the stable format below)
        model.pt      the trained Q-network (format: ``shipcolav.agent.checkpoint``); not committed
                      for grid runs (only data/base/model.pt is), so readers never need it
        result.json   summary; written LAST: its presence marks the run complete
        greedy.json   the final network's greedy episode (the format below), written by the grid
                      after the run; derived from model.pt, so it is not part of completeness

    {root}/grid.json  the grid's summary (``shipcolav.study.grid.run_grid``): profile, runs,
    statuses;
                      its base checkpoint too is relative to {root}

``method`` is ``baseline``, ``finetune`` or ``feature_extraction``; ``level`` is the transfer level
("1", "2", "3", "4", "4+2fc"), "0" for the baseline.

``curve.csv`` (stable format, version 1): a header line, then one row per episode, in order::

    episode           int    0-based episode index
    reward            float  cumulated unscaled reward of the episode (the y axis of Figs. 7-8)
    decisions         int    actions taken (network decisions, = transitions stored)
    sim_steps         int    simulation (reward) steps the episode lasted
    outcome           str    goal | collision | timeout | off_chart (as the environment reports it)
    colreg_reward     float  sum of the COLREG term (Eq. 14) over the episode
    colreg_penalties  int    decisions whose summed COLREG term was negative (a rule violated)
    epsilon           float  exploration rate used throughout the episode

Floats are written with ``repr`` (shortest text that reads back to the same double).

``greedy.json``: one greedy episode of the run's final network (the environment and the policy are
deterministic, so one episode is the policy's whole behaviour; Fig. 4), as a JSON object::

    outcome        str    goal | collision | timeout | off_chart
    return         float  cumulated unscaled reward of the episode
    decisions      int    actions taken
    sim_steps      int    simulation steps the episode lasted
    own_path       [[x_north, y_east], ...]  the own ship at the start and after every decision (m)
    target_paths   [[[x, y], ...] per target ship], at the same instants

written by ``write_greedy`` and read by ``read_greedy`` (a :class:`Greedy`) only.

``model.pt`` is written and read by ``shipcolav.agent.checkpoint`` (through ``atomic_write_bytes``);
this module knows only its name, and its sha256 in result.json.

Every file is written to ``name.tmp`` in the same directory, flushed, fsynced and renamed over
``name`` (``os.replace`` is atomic on POSIX), so a crash never leaves a half-written file under its
real name, and a run without ``result.json`` is incomplete whatever else it holds.

This module imports no torch at import time and nothing above it in the package, so figure scripts
can read results without the learner.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav.runs import provenance
from shipcolav.runs.atomic import atomic_write_text, write_json
from shipcolav.runs.stored_paths import is_run_dir, relative_path, results_root_of

CURVE_FILE = "curve.csv"
MODEL_FILE = "model.pt"
CONFIG_FILE = "config.json"
RESULT_FILE = "result.json"
GREEDY_FILE = "greedy.json"
GRID_FILE = "grid.json"
"""``{root}/grid.json``: ``shipcolav.study.grid.run_grid``'s summary (kept by a rerun that only
skips): ``"profile"`` holds ``name``, ``seeds`` (a count) and ``episodes``."""

CURVE_COLUMNS = (
    "episode", "reward", "decisions", "sim_steps", "outcome", "colreg_reward",
    "colreg_penalties", "epsilon",
)
_CURVE_DTYPES = {
    "episode": np.int64, "reward": np.float64, "decisions": np.int64, "sim_steps": np.int64,
    "outcome": np.str_, "colreg_reward": np.float64, "colreg_penalties": np.int64,
    "epsilon": np.float64,
}
FINAL_FRACTION = 0.2
"""result.json's ``final_mean_reward`` averages the last 20 % of episodes (at least one)."""



class IncompleteRunError(ValueError):
    """A run directory that is missing files or whose files disagree."""


@dataclass(frozen=True)
class Run:
    """A completed run as stored.

    Attributes:
        path: the run directory.
        config: the DQNConfig fields (config.json's ``config``).
        config_hash: the configuration hash (config.json and result.json agree on it).
        provenance: the rest of config.json: shipcolav version, git commit, library versions.
        result: result.json's summary.
        curve: curve.csv, one array of length ``episodes`` per column.
    """

    path: Path
    config: dict[str, Any]
    config_hash: str
    provenance: dict[str, Any]
    result: dict[str, Any]
    curve: dict[str, np.ndarray]


def run_label(case: str, method: str, level: str | None, seed: int) -> str:
    """The name of one run, ``{case}/{method}/layers={level}/seed={seed}``: its directory under
    ``root/runs/`` and its name in every report.

    The baseline transfers nothing and is named ``layers=0`` (``level`` None or "0").
    """
    if method == "baseline":
        if level not in (None, "0"):
            raise ValueError(f"the baseline transfers no layers; got level {level!r}")
        level = "0"
    if level is None:
        raise ValueError(f"method {method!r} needs a transfer level")
    for name, part in (("case", case), ("method", method), ("level", level)):
        if not part or "/" in part or os.sep in part or part in (".", ".."):
            raise ValueError(f"{name} {part!r} cannot name a directory")
    return f"{case}/{method}/layers={level}/seed={int(seed)}"


def run_dir(root: str | os.PathLike, case: str, method: str, level: str | None, seed: int) -> Path:
    """The directory of one run: ``root/runs/{run_label(...)}`` (``run_label``)."""
    return Path(root) / "runs" / run_label(case, method, level, seed)


# --- curve.csv ----------------------------------------------------------------------------------

def write_curve(path: str | os.PathLike, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write episode rows (mappings with every key of ``CURVE_COLUMNS``) as curve.csv."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CURVE_COLUMNS)
    for row in rows:
        writer.writerow([_format_cell(row[c]) for c in CURVE_COLUMNS])
    atomic_write_text(path, buf.getvalue())


def _format_cell(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return "none" if value is None else str(value)


def read_curve(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read curve.csv into one array per column (see the module docstring for dtypes).

    Raises:
        IncompleteRunError: the file is not a whole curve.csv: another header, a row with another
            number of cells, a cell that does not parse, episodes out of order, or a last line
            without its newline (``write_curve`` ends every line with one, so any truncation that
            keeps whole rows shows as a short curve and any other as a missing newline).
    """
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise IncompleteRunError(f"{path} is not UTF-8 text ({exc})") from None
    if not text.endswith("\n"):
        raise IncompleteRunError(f"{path}: the last line has no newline (truncated)")
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader, None)
    if header is None or tuple(header) != CURVE_COLUMNS:
        raise IncompleteRunError(f"{path}: header {header} is not {list(CURVE_COLUMNS)}")
    rows = list(reader)
    if any(len(row) != len(CURVE_COLUMNS) for row in rows):
        raise IncompleteRunError(f"{path}: a row does not have {len(CURVE_COLUMNS)} cells")
    columns = list(zip(*rows, strict=True)) if rows else [()] * len(CURVE_COLUMNS)
    try:
        curve = {
            name: np.array(values, dtype=_CURVE_DTYPES[name])
            for name, values in zip(CURVE_COLUMNS, columns, strict=True)
        }
    except ValueError as exc:
        raise IncompleteRunError(f"{path}: a cell does not parse ({exc})") from None
    if not np.array_equal(curve["episode"], np.arange(len(rows))):
        raise IncompleteRunError(f"{path}: episodes are not 0, 1, ... {len(rows) - 1} in order")
    return curve


# --- The greedy episode (greedy.json) -------------------------------------------------------------

GREEDY_KEYS = ("outcome", "return", "decisions", "sim_steps", "own_path", "target_paths")
"""greedy.json's keys, in the order they are written (the module docstring)."""


@dataclass(frozen=True)
class Greedy:
    """A stored greedy episode (greedy.json): positions (x north, y east) [m] at the start and
    after every decision."""

    outcome: str | None
    episode_return: float
    """greedy.json's ``return``."""
    decisions: int
    sim_steps: int
    own_path: np.ndarray
    """Shape (n_points, 2)."""
    target_paths: tuple[np.ndarray, ...]
    """One array of shape (n_points, 2) per target ship."""


def write_greedy(path: str | os.PathLike, greedy: Greedy) -> None:
    """Write ``greedy`` as greedy.json (``GREEDY_KEYS``), atomically."""
    values = (greedy.outcome, float(greedy.episode_return), int(greedy.decisions),
              int(greedy.sim_steps), np.asarray(greedy.own_path, dtype=float).tolist(),
              [np.asarray(p, dtype=float).tolist() for p in greedy.target_paths])
    write_json(path, dict(zip(GREEDY_KEYS, values, strict=True)))


def read_greedy(path: str | os.PathLike) -> Greedy:
    """Read a greedy.json.

    Raises:
        IncompleteRunError: the file is missing or not JSON, lacks a key of ``GREEDY_KEYS``, or
            a value does not parse (naming the file).
    """
    path = Path(path)
    data = _read_json(path)
    missing = [key for key in GREEDY_KEYS if key not in data]
    if missing:
        raise IncompleteRunError(f"{path} lacks {', '.join(missing)} (a run's {GREEDY_FILE} "
                                 f"has {', '.join(GREEDY_KEYS)})")
    try:
        own = np.asarray(data["own_path"], dtype=float).reshape(-1, 2)
        targets = tuple(np.asarray(t, dtype=float).reshape(-1, 2) for t in data["target_paths"])
        return Greedy(data["outcome"], float(data["return"]), int(data["decisions"]),
                      int(data["sim_steps"]), own, targets)
    except (TypeError, ValueError) as exc:
        raise IncompleteRunError(f"{path}: a value does not parse ({exc})") from None


def write_config(path: str | os.PathLike, config: Mapping[str, Any], config_hash: str,
                 checkpoint_sha256: str | None = None) -> None:
    """Write config.json: the full configuration, its hash and the provenance of the code.

    A transfer run's ``checkpoint`` is written relative to the run's results root
    (``relative_path``), with the checkpoint's sha256 beside the configuration
    (``CHECKPOINT_SHA256``): never the absolute path of the machine that trained it. A caller
    that has read the checkpoint already passes its ``checkpoint_sha256``; else it is computed.
    """
    record: dict[str, Any] = {"config": dict(config), "config_hash": config_hash}
    checkpoint = record["config"].get("checkpoint")
    if checkpoint is not None:
        run = Path(path).parent
        root = results_root_of(run) if is_run_dir(run) else run
        record["config"]["checkpoint"] = relative_path(checkpoint, root)
        record[CHECKPOINT_SHA256] = checkpoint_sha256 or file_sha256(checkpoint)
    write_json(path, {**record, **provenance.environment_info()})


# --- config.json's base digest -------------------------------------------------------------------

CHECKPOINT_SHA256 = "checkpoint_sha256"
"""config.json's field beside ``config`` in a transfer run: the sha256 of the base checkpoint
(model.pt) that ``config["checkpoint"]`` names, so a reader can tell the right file from another
one at the same path."""


def summarize(rows: list[Mapping[str, Any]], wall_time_s: float, config_hash: str) -> dict:
    """The result.json summary of a finished run's episode rows."""
    episodes = len(rows)
    n_final = max(1, math.ceil(FINAL_FRACTION * episodes)) if episodes else 0
    final = [float(r["reward"]) for r in rows[episodes - n_final:]]
    outcomes: dict[str, int] = {}
    for r in rows:
        key = "none" if r["outcome"] is None else str(r["outcome"])
        outcomes[key] = outcomes.get(key, 0) + 1
    return {
        "episodes": episodes,
        "decisions": int(sum(int(r["decisions"]) for r in rows)),
        "wall_time_s": round(float(wall_time_s), 3),
        "final_mean_reward": float(np.mean(final)) if final else None,
        "final_fraction": FINAL_FRACTION,
        "outcomes": outcomes,
        "config_hash": config_hash,
    }


# --- Reading and checking runs --------------------------------------------------------------------


def _read_json(path: Path) -> dict[str, Any]:
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        raise IncompleteRunError(f"{path} is missing") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise IncompleteRunError(f"{path} is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise IncompleteRunError(f"{path} holds a JSON {type(data).__name__}, not an object")
    return data


def load_run(directory: str | os.PathLike) -> Run:
    """Read a completed run, checking that its files agree with one another.

    Raises:
        IncompleteRunError: result.json is missing (the run did not finish), a file is missing or
            unreadable, curve.csv's row count differs from the episodes recorded, or result.json's
            configuration hash differs from config.json's.
    """
    directory = Path(directory)
    if not (directory / RESULT_FILE).is_file():
        raise IncompleteRunError(f"{directory}: no {RESULT_FILE}, the run did not finish")
    result = _read_json(directory / RESULT_FILE)
    config = _read_json(directory / CONFIG_FILE)
    if not isinstance(config.get("config"), dict):
        raise IncompleteRunError(f"{directory}: {CONFIG_FILE} holds no configuration")
    if not (directory / CURVE_FILE).is_file():
        raise IncompleteRunError(f"{directory}: {CURVE_FILE} is missing")
    # model.pt is optional for reading: only data/base/model.pt is committed (all 410 networks
    # would be 1.2 GB, checked by test_comments); greedy.json keeps each final policy's
    # behaviour. A model.pt that is present must be the one result.json names.
    model = directory / MODEL_FILE
    recorded = result.get("model_sha256")
    if model.is_file() and recorded is not None and file_sha256(model) != recorded:
        raise IncompleteRunError(f"{directory}: {MODEL_FILE} differs from the one result.json "
                                 "records (truncated or replaced)")
    curve = read_curve(directory / CURVE_FILE)
    rows = len(curve["episode"])
    expected = (result.get("episodes"), config["config"].get("episodes"))
    if any(rows != e for e in expected):
        raise IncompleteRunError(
            f"{directory}: {CURVE_FILE} has {rows} episodes, result.json and config.json say "
            f"{expected[0]} and {expected[1]}"
        )
    if result.get("config_hash") != config.get("config_hash"):
        raise IncompleteRunError(
            f"{directory}: result.json hash {result.get('config_hash')!r} differs from "
            f"config.json hash {config.get('config_hash')!r}"
        )
    provenance = {k: v for k, v in config.items() if k not in ("config", "config_hash")}
    return Run(directory, config["config"], config["config_hash"], provenance, result, curve)


def file_sha256(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def incomplete_reason(directory: str | os.PathLike,
                      expected_hash: str | None = None) -> str | None:
    """Why ``directory`` is not a complete run made by ``expected_hash``; None when it is one.

    ``expected_hash`` None accepts any configuration.
    """
    try:
        run = load_run(directory)
    except IncompleteRunError as exc:
        return str(exc)
    if expected_hash is not None and run.config_hash != expected_hash:
        return (f"{directory}: made by configuration hash {run.config_hash}, expected "
                f"{expected_hash}")
    return None


def is_complete(directory: str | os.PathLike, expected_hash: str | None = None) -> bool:
    """Whether ``directory`` holds a complete run (``load_run`` passes) made by ``expected_hash``.

    ``expected_hash`` None accepts any configuration.
    """
    return incomplete_reason(directory, expected_hash) is None
