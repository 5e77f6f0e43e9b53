"""The base case learns (docs/guide/decisions.md#findings-and-the-freeze): the baseline's learning
curves in the base case over every seed of the grid, against a uniform random policy and the
scripted "turn right early" policy, and the greedy outcome of each seed's final network.

Reads the base runs of every seed ``grid.json`` names (``{data}/runs/base/baseline/layers=0/``)
and the random policy's stored returns (``{data}/base/random_returns.json``, written by the grid);
a missing or unfinished seed, or a missing file, is named and the script exits 1. Trains
nothing. Writes figures/base_learning.{png,pdf} and {data}/base_learning.{csv,md}.

    python replication/base_learning.py [--data DIR] [--figures DIR]
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from shipcolav.analysis import load, study_statistics
from shipcolav.report import plotting
from shipcolav.runs import atomic, results
from shipcolav.runs.random_returns import read_random_returns
from shipcolav.sim.scenarios import CASES
from shipcolav.sim.scripted import FirstTurnThenLookahead, rollout


def first_turn(own_path: list[list[float]]) -> str:
    """Side of the greedy policy's first manoeuvre: where the first decision took the own ship
    relative to its start heading (the Imazu own ship starts heading north, x north, y east)."""
    heading = CASES["base"].own_start[2]
    (x0, y0), (x1, y1) = own_path[0], own_path[1]
    lateral = -(x1 - x0) * math.sin(heading) + (y1 - y0) * math.cos(heading)
    return "starboard" if lateral > 1.0 else "port" if lateral < -1.0 else "straight"


def base_runs(data: Path) -> list[tuple[results.Run, dict]]:
    """(run, greedy.json) of the base run of every seed of the grid manifest under ``data``;
    exits 1 naming each seed whose run or greedy episode is missing."""
    if not (data / results.GRID_FILE).is_file():
        sys.exit(f"base_learning: no {results.GRID_FILE} under {data}: the grid writes it, and the "
                 "base seeds are the ones it names (python -m shipcolav grid)")
    try:
        seeds = load.read_grid(data).seeds
    except load.StudyDataError as exc:
        sys.exit(f"base_learning: {exc}")
    loaded, problems = [], []
    for seed in seeds:
        directory = results.run_dir(data, "base", "baseline", "0", seed)
        try:
            run = results.load_run(directory)
            greedy = json.loads((directory / "greedy.json").read_text(encoding="utf-8"))
        except (results.IncompleteRunError, OSError, ValueError) as exc:
            problems.append(f"seed {seed}: {exc}")  # exc names the file
            continue
        loaded.append((run, greedy))
    if problems:
        sys.exit(f"base_learning: the grid has {len(seeds)} base seeds; missing or unfinished:\n  "
                 + "\n  ".join(problems))
    return loaded


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__).parse_args(argv)
    data = args.data
    try:
        random_returns = read_random_returns(data / "base")
    except ValueError as exc:
        sys.exit(f"base_learning: {exc}")
    runs, rows = [], []
    for run, greedy in base_runs(data):
        runs.append(run)
        rows.append({"seed": run.config["seed"], "episodes": len(run.curve["reward"]),
                     "decisions": int(run.curve["decisions"].sum()),
                     "final_mean_reward":
                         float(study_statistics.final_mean(run.curve["reward"][None])[0]),
                     "greedy_outcome": greedy["outcome"], "greedy_return": greedy["return"],
                     "greedy_decisions": greedy["decisions"],
                     "first_turn": first_turn(greedy["own_path"])})
    lengths = {len(r.curve["reward"]) for r in runs}
    if len(lengths) != 1:
        sys.exit(f"base_learning: runs of different lengths {sorted(lengths)}")
    curves = np.stack([r.curve["reward"] for r in runs])
    random_mean = statistics.fmean(random_returns)
    scripted = rollout("base", FirstTurnThenLookahead(6))["return"]

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    smoothed = plotting.smooth(curves)
    episodes = np.arange(curves.shape[1])
    for row in smoothed:
        ax.plot(episodes, row, color="0.75", lw=0.7)
    mean, std = smoothed.mean(0), smoothed.std(0)
    ax.plot(episodes, mean, color="C0", lw=2, label=f"baseline, mean of {len(runs)} seeds")
    ax.fill_between(episodes, mean - std, mean + std, color="C0", alpha=0.2, label="± 1 std")
    ax.axhline(random_mean, color="C3", ls="--", label=f"uniform random policy ({random_mean:.0f})")
    ax.axhline(scripted, color="C2", ls=":", label=f"scripted: turn right early ({scripted:.0f})")
    ax.set_xlabel("episode")
    ax.set_ylabel("cumulated reward per episode")
    ax.set_title("Base case: baseline learning curves (moving average, "
                 f"{plotting.SMOOTHING_WINDOW} episodes; grey: single seeds)")
    ax.legend(loc="lower right", fontsize=8)
    plotting.save(fig, "base_learning", args.figures)

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic.atomic_write_text(data / "base_learning.csv", buffer.getvalue())
    goals = sum(r["greedy_outcome"] == "goal" for r in rows)
    md = ["| seed | episodes | decisions | mean reward, last 20 % | greedy outcome | greedy return "
          "| first turn |", "|---|---|---|---|---|---|---|"]
    md += [f"| {r['seed']} | {r['episodes']} | {r['decisions']} | {r['final_mean_reward']:.0f} | "
           f"{r['greedy_outcome']} | {r['greedy_return']:.0f} | {r['first_turn']} |" for r in rows]
    md.append(f"\nGreedy policy reaches the waypoint for {goals} of {len(rows)} seeds. Uniform "
              f"random policy: {random_mean:.0f}; scripted turn-right policy: {scripted:.0f}.")
    atomic.atomic_write_text(data / "base_learning.md", "\n".join(md) + "\n")
    print(f"wrote {args.figures / 'base_learning.png'} and {data / 'base_learning.csv'}: "
          f"{goals}/{len(rows)} greedy goals")


if __name__ == "__main__":
    main()
