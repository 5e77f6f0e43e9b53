"""The tables that the hand-written prose of REPORT.md and docs/ stands around, built from the
stored runs: which claims have which verdict, the checks a paragraph discusses, where lines end,
the collision share per block of episodes, the base network's greedy episode in each case and
what the grid is made of. ``replication/_prose.py`` places them in the templates; a helper of
``replication/claims.py``, not of the library (a file whose name starts with ``_`` is not a
script).

A table naming a claim, a check or a line the data do not hold is an error naming it
(``TableError``), never a table with a row left out.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from shipcolav import architecture, paths
from shipcolav.analysis import claims, load, study_statistics
from shipcolav.report import claim_tables, markdown
from shipcolav.runs import results
from shipcolav.sim.cases import case_in_text

BLOCK_EPISODES = 50
"""Episodes per block of the collision table (400-episode runs: 8 blocks)."""


class TableError(ValueError):
    """A table that cannot be built (a claim, check, line or file the data do not hold)."""


Line = tuple[str, str, str]
"""A line of Figs. 7-8: (case, method, level), e.g. ``("case4", "feature_extraction", "4")``."""


def _and(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


# --- What the grid is made of -----------------------------------------------------------------


def base_runs_present(data_root: str | os.PathLike = paths.DATA,
                      grid: load.Grid | None = None) -> int:
    """How many of the grid's base-case runs (``runs/base/baseline/layers=0/seed=*``, one per
    seed of the grid) are finished runs in ``data_root``."""
    grid = load.read_grid(data_root) if grid is None else grid
    count = 0
    for seed in grid.seeds:
        try:
            results.load_run(results.run_dir(data_root, "base", "baseline", "0", seed))
        except results.IncompleteRunError:
            continue
        count += 1
    return count


def freeze_commit(base: Mapping[str, Any], data_root: str | os.PathLike | None = None) -> str:
    """The freeze commit (docs/guide/decisions.md#findings-and-the-freeze):
    ``{data_root}/base/FREEZE.json``'s where one is recorded (the paper's results hold one), else
    the commit the base network's config.json names."""
    freeze = load.base_config_file(data_root or paths.DATA).parent / "FREEZE.json"
    if freeze.is_file():
        recorded = json.loads(freeze.read_text(encoding="utf-8")).get("freeze_commit")
        if recorded:
            trained = base.get("git_commit")
            return recorded if not trained else f"{recorded} (base trained at {trained[:7]})"
    commit = base.get("git_commit")
    if not commit:
        return "not recorded"
    return f"{commit}{' (with uncommitted changes)' if base.get('git_dirty') else ''}"


def run_hours(loaded: load.Study) -> float:
    """The run time of the target-case runs of complete lines, summed (result.json's
    ``wall_time_s``), in hours."""
    return sum(float(r.result["wall_time_s"]) for group in loaded.runs.values()
               for r in group) / 3600


def _base_configs(loaded: load.Study, data: Path) -> list[dict[str, Any]]:
    """config.json of the base run of every seed of the grid (a missing one is an error naming
    it, never left out)."""
    found = []
    for seed in loaded.grid.seeds:
        path = results.run_dir(data, "base", "baseline", "0", seed) / results.CONFIG_FILE
        try:
            found.append(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError):
            raise TableError(f"base run of seed {seed}: {path} is missing or unreadable") from None
    return found


def provenance_table(loaded: load.Study, data: Path) -> str:
    """What the grid is: its base-case and target-case runs with the commits they were trained
    at, episodes per run, what data/grid.json's invocation did and the summed run time."""
    configs = _base_configs(loaded, data)
    commits = sorted({str(c.get("git_commit"))[:7] for c in configs})
    dirty = [str(c["config"]["seed"]) for c in configs if c.get("git_dirty")]
    cases = sorted({case for case, _, _ in loaded.lines})
    n_configurations = len({(m, lv) for _, m, lv in loaded.lines})
    manifest = json.loads((data / results.GRID_FILE).read_text(encoding="utf-8"))
    counts = manifest["counts"]
    base = (f"{base_runs_present(data, loaded.grid)}, trained at commit "
            + ", ".join(f"`{c}`" for c in commits)
            + (f"; seeds {_and(dirty)} from a tree with uncommitted changes (their "
               "`config.json`)" if dirty else ""))
    target = (f"{loaded.n_runs} ({len(cases)} cases × {n_configurations} configurations × "
              f"{len(loaded.grid.seeds)} seeds), trained at the freeze commit "
              f"`{freeze_commit(loaded.base, data).split()[0][:7]}` (`data/base/FREEZE.json`)")
    return markdown.table(["what", "from the stored runs"], [
        ["base case", base],
        ["target cases", target],
        ["episodes per run", str(loaded.grid.episodes)],
        ["last grid invocation (`data/grid.json`)",
         f"trained {counts['done']} runs in {manifest['wall_seconds']:,.0f} s, skipped "
         f"{counts['skipped']}, {counts['failed']} failed"],
        ["run time of the target-case runs, summed", f"{run_hours(loaded):.1f} h"],
    ])


# --- Verdicts and the checks behind them ------------------------------------------------------


def verdict_table(results_: Sequence[claims.ClaimResult]) -> str:
    """Claims per claim verdict and checks per check verdict (verdicts no claim or check has are
    left out), with the totals."""
    n_claims = claim_tables.summary(results_)
    n_checks = dict.fromkeys(study_statistics.VERDICTS, 0)
    for cr in results_:
        for tr in cr.checks:
            n_checks[tr.verdict] += 1
    rows = [[v, str(n_claims[v]), str(n_checks[v])] for v in study_statistics.VERDICTS
            if n_claims[v] or n_checks[v]]
    rows.append(["**all**", str(len(results_)), str(sum(n_checks.values()))])
    return markdown.table(["verdict", "claims", "checks"], rows)


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _selected(results_: Sequence[claims.ClaimResult], spec: str
              ) -> tuple[claims.ClaimResult, list[int]]:
    """A claim and the numbers (1-based) of the checks ``spec`` names: ``ID`` is all its checks,
    ``ID:1,2`` those two."""
    claim_id, _, numbers = spec.partition(":")
    found = [cr for cr in results_ if cr.claim.id == claim_id]
    if not found:
        raise TableError(f"no claim {claim_id!r}")
    cr = found[0]
    wanted = [int(n) for n in numbers.split(",")] if numbers else list(range(1, len(cr.checks) + 1))
    bad = [n for n in wanted if not 1 <= n <= len(cr.checks)]
    if bad:
        raise TableError(f"claim {claim_id} has no check {bad[0]} (1 ... {len(cr.checks)})")
    return cr, wanted


def checks_table(results_: Sequence[claims.ClaimResult], specs: Sequence[str]) -> str:
    """The checks ``specs`` name (``ID`` or ``ID:1,2``, in that order), one row each, as in the
    claims table: the claim and its reading on the first row of its checks, the check's number
    of its claim's, what it compares, the measurement, p and both verdicts."""
    rows = []
    for spec in specs:
        cr, numbers = _selected(results_, spec)
        for i, number in enumerate(numbers):
            tr = cr.checks[number - 1]
            first = i == 0
            rows.append([
                f"**{cr.claim.id}**" if first else "",
                f"*{cr.claim.reading or cr.claim.sentence}*" if first else "",
                f"{number} of {len(cr.checks)}", tr.check.description, tr.check.statistic,
                claim_tables.measured(tr), _p(tr.p_value), tr.verdict,
                f"**{cr.verdict}**" if first else ""])
    return markdown.table(["claim", "reading", "check", "compares", "statistic", "measured", "p",
                           "check verdict", "claim verdict"], rows)


# --- How lines end and fail --------------------------------------------------------------------


def _group(loaded: load.Study, line: Line) -> list[results.Run]:
    if tuple(line) not in loaded.runs:
        raise TableError(f"no complete line {'/'.join(line)!r} (case, method, level)")
    return loaded.runs[tuple(line)]


def _line_name(line: Line) -> str:
    case, method, level = line
    return f"{case_in_text(case)}, {architecture.label(method, level)}"


def final_rewards(group: Sequence[results.Run]) -> np.ndarray:
    """Each seed's mean reward over the last 20 % of episodes (result.json)."""
    return np.array([float(r.result["final_mean_reward"]) for r in group])


def greedy_outcomes(group: Sequence[results.Run]) -> list[str]:
    """Each seed's final greedy episode's outcome (greedy.json), over the runs that have a
    readable one."""
    outcomes = []
    for run in group:
        with contextlib.suppress(results.IncompleteRunError):
            outcomes.append(results.read_greedy(run.path / results.GREEDY_FILE).outcome)
    return outcomes


def line_ends_table(loaded: load.Study, lines: Sequence[Line]) -> str:
    """Per line: the mean reward over the last 20 % of episodes (mean ± sd over seeds) and how
    many seeds' final greedy policy reaches the waypoint."""
    rows = []
    for line in lines:
        group = _group(loaded, line)
        final, outcomes = final_rewards(group), greedy_outcomes(group)
        spread = f" ± {final.std(ddof=1):.0f}" if final.size > 1 else ""
        rows.append([_line_name(line), f"{final.mean():.0f}{spread}",
                     f"{outcomes.count('goal')} of {len(outcomes)}"])
    return markdown.table(["line", "mean reward, last 20 % of episodes",
                           "final greedy policies reaching the waypoint"], rows)


def collision_shares(group: Sequence[results.Run]) -> list[float]:
    """Per block of ``BLOCK_EPISODES`` episodes, the share (%) of episodes ending in a collision,
    over every seed's episodes of that block (curve.csv)."""
    outcomes = np.array([list(r.curve["outcome"]) for r in group])
    n_blocks = outcomes.shape[1] // BLOCK_EPISODES
    return [100.0 * float(np.mean(outcomes[:, b * BLOCK_EPISODES:(b + 1) * BLOCK_EPISODES]
                                  == "collision")) for b in range(n_blocks)]


def collision_table(loaded: load.Study, lines: Sequence[Line]) -> str:
    """The collision share per block of episodes, one row per line."""
    shares = [collision_shares(_group(loaded, line)) for line in lines]
    n_blocks = len(shares[0])
    header = ["line"] + [f"{b * BLOCK_EPISODES + 1}-{(b + 1) * BLOCK_EPISODES}"
                         for b in range(n_blocks)]
    return markdown.table(header, [[_line_name(line)] + [f"{v:.0f} %" for v in row]
                                   for line, row in zip(lines, shares, strict=True)])


ZERO_SHOT_OUTCOMES = {"goal": "reaches the waypoint", "collision": "collides",
                      "off_chart": "leaves the chart", "timeout": "runs out of time"}


def zero_shot_table(data: Path, cases: Sequence[str]) -> str:
    """The base network's one greedy episode in each of ``cases``: outcome and return
    (``{data}/base/zero_shot.json``, written by the grid)."""
    path = data / "base" / "zero_shot.json"
    try:
        episodes = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TableError(f"{path} is missing (the grid's zero-shot step writes it)") from None
    rows = []
    for case in cases:
        if case not in episodes:
            raise TableError(f"{path} has no case {case!r}")
        outcome = episodes[case]["outcome"]
        rows.append([case_in_text(case), ZERO_SHOT_OUTCOMES.get(outcome, outcome),
                     f"{episodes[case]['return']:.0f}"])
    return markdown.table(["case", "the base network's greedy episode", "return"], rows)
