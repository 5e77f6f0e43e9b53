"""Real runs: what a user's grid costs, timed on the runs it is made of, each beside its floor.

The ``grid`` benchmark times tiny, mostly exploring runs; this one times real ones. In one run:

* **The floor.** The matmul rate of this CPU at one torch thread (fp32 GFLOP/s of a large
  ``torch.mm``, median of repeats) and the FLOPs of one training step of the paper's network at
  batch 32 (``dqn.td_update`` of the reference learner: the online and target forward passes as
  the learner takes them, the backward, Adam), counted by ``torch.utils.flop_counter.
  FlopCounterMode``, which counts the matrix products and convolutions (forward and backward) and
  leaves the element-wise work (ReLU, the loss, Adam's update, the clip) out. Floor = FLOPs /
  rate, in ms per step; the bare ``td_update`` is timed against it.
* **Real runs.** ``runs`` base-case runs of the paper profile (400 episodes, every setting the
  stored base run's, ``data/runs/base/baseline/layers=0/seed=0/config.json``, but the seed: 1,
  2, ...) through the grid's own ``grid.run_one`` on joblib's loky backend as
  ``benchmarks.grid`` runs it, each into a temporary folder: first one at a time (1 job), then
  the same runs two at once (2 jobs). Per run: wall seconds (``run_one``'s report: training,
  greedy evaluation, result files), its decisions and gradient steps (from its curve and
  config), ms per decision and its floor (gradient steps x the step's floor) with wall / floor.
  ``scaling_2_jobs_real`` = rate(2 jobs) / rate(1 job).
* **The paper grid from real runs.** The stored grid's mean decisions per run (``decisions`` of
  every ``data/runs/**/result.json``) x the paper profile's runs x the real runs' ms per decision
  / the real scaling, in hours; its floor is every stored run's gradient steps x the step's floor
  on 2 cores (the baseline network's step for every run: a transfer run with frozen layers does
  less, so its floor is lower still).

This is the figure that answers "how long does the grid take". With --quick the runs are a few
episodes with an early ``learning_starts`` (so they train), and every figure is rough.
Run: ``python -m benchmarks.real_runs [--quick]``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from benchmarks.common import (
    REPO,
    bare_step_ms,
    filled_replay,
    learner_state,
    median,
    row,
    run_decisions,
    warm_up,
)

FULL = {"runs": 2, "episodes": None, "learning_starts": None, "mm_size": 2048, "mm_repeats": 7,
        "bare_steps": 40}
QUICK = {"runs": 2, "episodes": 6, "learning_starts": 16, "mm_size": 768, "mm_repeats": 3,
         "bare_steps": 6}
"""``episodes`` / ``learning_starts`` None: the paper profile's (400, and DQNConfig's 300)."""
BATCH_SIZE = 32
CORES = 2
SCALING_TARGET = 1.8
HOURS_TARGET = 3.0
STORED_RUNS = REPO / "data" / "runs"


def matmul_gflops(n: int, repeats: int) -> float:
    """fp32 GFLOP/s of ``torch.mm`` of two n x n matrices at this process's torch threads (one),
    median over ``repeats`` after one untimed product."""
    gen = torch.Generator().manual_seed(0)
    a, b = torch.randn(n, n, generator=gen), torch.randn(n, n, generator=gen)
    out = torch.empty(n, n)
    torch.mm(a, b, out=out)
    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        torch.mm(a, b, out=out)
        seconds.append(time.perf_counter() - t0)
    return 2.0 * n**3 / median(seconds) / 1e9


def step_flops(state: Any, batch: Any) -> int:
    """FLOPs of one ``dqn.td_update`` on ``batch`` as FlopCounterMode counts them (after one
    uncounted step, so that Adam's moments exist)."""
    from torch.utils.flop_counter import FlopCounterMode

    from shipcolav.agent.dqn import td_update

    td_update(state.q_network, state.target_network, state.optimizer, state.trainable, batch,
              state.cfg)
    counter = FlopCounterMode(display=False)
    with counter:
        td_update(state.q_network, state.target_network, state.optimizer, state.trainable,
                  batch, state.cfg)
    return int(counter.get_total_flops())


def gradient_steps(decisions: int, config: dict[str, Any]) -> int:
    """Gradient steps of a run of ``decisions`` decisions under ``config`` (a DQNConfig as a dict):
    one at every decision d > learning_starts with d % train_frequency == 0, as ``dqn.train``
    takes them."""
    starts, every = int(config["learning_starts"]), int(config["train_frequency"])
    return max(0, decisions // every - starts // every)


def stored_grid() -> list[tuple[int, int]]:
    """(decisions, gradient steps) of every stored run of the reference grid, base included."""
    out = []
    for result in sorted(STORED_RUNS.glob("*/*/layers=*/seed=*/result.json")):
        decisions = int(json.loads(result.read_text(encoding="utf-8"))["decisions"])
        config = json.loads((result.parent / "config.json").read_text(encoding="utf-8"))
        out.append((decisions, gradient_steps(decisions, config["config"])))
    return out


def _profile(sizes: dict[str, Any]) -> Any:
    from shipcolav.study import grid_plan

    paper = grid_plan.PROFILES["paper"]
    changes: dict[str, Any] = {"name": "bench-real", "seeds": sizes["runs"] + 1,
                               "description": "benchmark: real base runs"}
    if sizes["episodes"] is not None:
        changes.update(episodes=sizes["episodes"], base_episodes=sizes["episodes"])
    if sizes["learning_starts"] is not None:
        changes["learning_starts"] = sizes["learning_starts"]
    return dataclasses.replace(paper, **changes)


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Every real-run figure as rows (the sizes of FULL / QUICK)."""
    from joblib.externals.loky import get_reusable_executor

    from benchmarks.grid import _key, _timed_grid
    from shipcolav.runs import results
    from shipcolav.study import grid_plan

    sizes = QUICK if quick else FULL
    rough = "rough (--quick: tiny runs); " if quick else ""
    torch.set_num_threads(1)
    warm_up()

    rate = matmul_gflops(sizes["mm_size"], sizes["mm_repeats"])
    replay = filled_replay(64)
    batches = [replay.sample(BATCH_SIZE) for _ in range(8)]
    state = learner_state(seed=0)
    flops = step_flops(state, batches[0])
    floor_ms = 1e3 * flops / (rate * 1e9)
    bare_step_ms(state, batches, 2)
    bare_ms = bare_step_ms(state, batches, sizes["bare_steps"])

    profile = _profile(sizes)
    specs = [s for s in grid_plan.base_runs(profile) if s.seed != grid_plan.BASE_SEED]
    walls: dict[int, float] = {}
    seconds: dict[int, dict[int, float]] = {1: {}, 2: {}}
    counts: dict[int, tuple[int, int]] = {}
    try:
        with tempfile.TemporaryDirectory(prefix="bench-real-") as tmp:
            for jobs in (1, 2):
                out = Path(tmp) / f"j{jobs}"
                walls[jobs], reports = _timed_grid(jobs, specs, profile, out)
                for spec, report in zip(specs, reports, strict=True):
                    seconds[jobs][spec.seed] = float(report["seconds"])
                    if jobs == 1:
                        run_dir = results.run_dir(out, *_key(spec))
                        decisions = run_decisions(run_dir)
                        config = json.loads((run_dir / results.CONFIG_FILE).read_text(
                            encoding="utf-8"))["config"]
                        counts[spec.seed] = (decisions, gradient_steps(decisions, config))
    finally:
        get_reusable_executor().shutdown(wait=True)

    rows = [
        row("real/matmul_gflops", rate, "GFLOP/s",
            note=f"fp32 torch.mm {sizes['mm_size']} x {sizes['mm_size']}, 1 thread, median of "
            f"{sizes['mm_repeats']}"),
        row("real/step_gflop", flops / 1e9, "GFLOP",
            note=f"one dqn.td_update, batch {BATCH_SIZE}, baseline network (FlopCounterMode: "
            "matrix products and convolutions, forward and backward)"),
        row("real/step_floor_ms", floor_ms, "ms", note="step_gflop / matmul_gflops"),
        row("real/ms_per_bare_td_update", bare_ms, "ms",
            note="dqn.td_update alone, pre-sampled batches"),
        row("real/bare_td_update_over_floor", bare_ms / floor_ms, "x",
            note="1 would be the step at the large matmul's rate"),
    ]
    episodes = profile.base_episodes
    for spec in specs:
        decisions, steps = counts[spec.seed]
        run_floor = steps * floor_ms / 1e3
        alone = seconds[1][spec.seed]
        name = f"real/seed={spec.seed}"
        rows += [
            row(f"{name}/seconds_1_job", alone, "s",
                note=rough + f"run_one, {episodes} episodes, alone"),
            row(f"{name}/seconds_2_jobs", seconds[2][spec.seed], "s",
                note=rough + "the same run beside another"),
            row(f"{name}/decisions", decisions, "1", note="from its curve.csv"),
            row(f"{name}/gradient_steps", steps, "1",
                note="decisions past learning_starts (config.json)"),
            row(f"{name}/ms_per_decision", 1e3 * alone / decisions, "ms", note="alone"),
            row(f"{name}/floor_s", run_floor, "s", note="gradient_steps x step_floor_ms"),
            row(f"{name}/seconds_over_floor",
                alone / run_floor if run_floor else float("nan"), "x", note="alone"),
        ]

    total_decisions = sum(d for d, _ in counts.values())
    total_steps = sum(s for _, s in counts.values())
    ms_decision = 1e3 * sum(seconds[1].values()) / total_decisions
    ms_decision_floor = total_steps * floor_ms / total_decisions
    run_rate = {jobs: 3600.0 * len(specs) / wall for jobs, wall in walls.items()}
    scaling = run_rate[2] / run_rate[1]

    stored = stored_grid()
    paper = grid_plan.PROFILES["paper"]
    paper_runs = len(grid_plan.base_runs(paper)) + len(grid_plan.expected_runs(paper))
    mean_decisions = sum(d for d, _ in stored) / len(stored)
    mean_steps = sum(s for _, s in stored) / len(stored)
    hours = paper_runs * mean_decisions * ms_decision / 1e3 / scaling / 3600.0
    floor_hours = paper_runs * mean_steps * floor_ms / 1e3 / CORES / 3600.0
    size = f"{len(specs)} runs x {episodes} episodes"
    rows += [
        row("real/runs_per_hour_1_job", run_rate[1], "1/h", note=rough + size + ", one at a time"),
        row("real/runs_per_hour_2_jobs", run_rate[2], "1/h", note=rough + size + ", two at once"),
        row("real/scaling_2_jobs_real", scaling, "x", f">= {SCALING_TARGET}",
            scaling >= SCALING_TARGET, note=rough + "rate(2 jobs) / rate(1 job), same runs"),
        row("real/ms_per_decision", ms_decision, "ms",
            note=rough + "sum of the 1-job runs' seconds / their decisions (greedy evaluation "
            "and result files included)"),
        row("real/ms_per_decision_floor", ms_decision_floor, "ms",
            note="their gradient steps x step_floor_ms / their decisions"),
        row("real/ms_per_decision_over_floor", ms_decision / ms_decision_floor, "x"),
        row("real/grid_mean_decisions_per_run", mean_decisions, "1",
            note=f"{len(stored)} stored runs (data/runs/**/result.json, base included); "
            f"{mean_steps:,.0f} gradient steps on average"),
        row("real/paper_projected_hours", hours, "h", f"< {HOURS_TARGET}", hours < HOURS_TARGET,
            note=rough + f"{paper_runs} runs x {mean_decisions:,.0f} decisions x ms_per_decision"
            " / scaling_2_jobs_real: how long the paper grid takes here"),
        row("real/paper_floor_hours", floor_hours, "h",
            note=f"{paper_runs} runs x {mean_steps:,.0f} gradient steps x step_floor_ms / "
            f"{CORES} cores"),
        row("real/paper_projected_over_floor", hours / floor_hours, "x"),
    ]
    return rows


if __name__ == "__main__":
    for r_ in run(quick="--quick" in sys.argv[1:]):
        value = r_["value"]
        shown = f"{value:>12.3f}" if isinstance(value, float) else f"{value!s:>12}"
        print(f"{r_['name']:<42} {shown} {r_['unit']:<7} {r_['target']}")
