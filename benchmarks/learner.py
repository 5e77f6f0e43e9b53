"""Learner speed: a decision of a real training run against the bare gradient step it contains.

A real run is ``dqn.train`` in the base case with a small ``learning_starts`` (one torch thread,
every other setting the default). Its time per decision is the interval between two consecutive
gradient steps (``common.StepClock``): one ``td_update``, the epsilon-greedy action choice, one
``env.step``, the replay insert and sample, the periodic target sync. The bare step is
``dqn.td_update`` alone, the very function ``train`` calls, on the same network and batch size
with batches sampled beforehand from a replay buffer of real frames.

Target: decision / bare step at most 1.1 (everything around the step small beside it,
docs/guide/decisions.md#the-machines). The parts around the step are timed alone too, so the
overhead is explained: the batch-1 forward of the action choice, the environment step,
``replay.sample``. Run:
``python -m benchmarks.learner [--quick]``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from benchmarks.common import (
    StepClock,
    bare_step_ms,
    filled_replay,
    learner_state,
    median,
    random_env_steps,
    row,
    run_decisions,
    train_quietly,
    warm_up,
)

FULL = {"repeats": 3, "episodes": 60, "learning_starts": 50, "bare_steps": 40, "parts": 200}
QUICK = {"repeats": 2, "episodes": 12, "learning_starts": 32, "bare_steps": 8, "parts": 40}
BATCH_SIZE = 32  # DQNConfig's default, used by both the real run and the bare step
RATIO_TARGET = 1.1


def _time_parts(replay: Any, n: int) -> dict[str, float]:
    """Milliseconds of one batch-1 greedy forward, one env step, one replay.sample(32)."""
    state = learner_state(seed=0)
    obs_tensor = torch.from_numpy(replay.obs[:1].copy())
    with torch.no_grad():
        for _ in range(5):
            state.q_network(obs_tensor)
        t0 = time.perf_counter()
        for _ in range(n):
            int(state.q_network(obs_tensor).argmax(dim=1))
        forward = (time.perf_counter() - t0) / n

    t0 = time.perf_counter()
    for _ in range(n):
        replay.sample(BATCH_SIZE)
    sample = (time.perf_counter() - t0) / n

    env_step = random_env_steps("base", n)[0] / n
    return {"forward": 1e3 * forward, "sample": 1e3 * sample, "env": 1e3 * env_step}


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Every learner figure as rows, medians over the repeats of the sizes in FULL / QUICK."""
    from shipcolav.runs.run_config import DQNConfig

    sizes = QUICK if quick else FULL
    torch.set_num_threads(1)
    warm_up()
    replay = filled_replay(64)
    batches = [replay.sample(BATCH_SIZE) for _ in range(8)]

    decision_ms, bare_ms, rates, decisions, steps = [], [], [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-learner-") as tmp:
        for r in range(sizes["repeats"]):
            cfg = DQNConfig(case="base", seed=r, episodes=sizes["episodes"],
                            learning_starts=sizes["learning_starts"], batch_size=BATCH_SIZE)
            clock = StepClock()
            with clock.installed():
                run_dir, wall = train_quietly(cfg, Path(tmp) / f"r{r}")
            decision_ms.append(clock.ms_per_decision)
            decisions.append(run_decisions(run_dir))
            steps.append(clock.steps)
            rates.append(decisions[-1] / wall)

            state = learner_state(seed=r)
            bare_step_ms(state, batches, 2)  # Adam's first step allocates its moments
            bare_ms.append(bare_step_ms(state, batches, sizes["bare_steps"]))
    parts = _time_parts(replay, sizes["parts"])

    decision, bare = median(decision_ms), median(bare_ms)
    ratio = decision / bare
    unexplained = decision - bare - parts["forward"] - parts["sample"] - parts["env"]
    size_note = (f"{median(decisions):.0f} decisions, {median(steps):.0f} gradient steps per run, "
                 f"learning_starts {sizes['learning_starts']}, {sizes['repeats']} runs")
    return [
        row("learner/decisions_per_s_whole_run", median(rates), "1/s",
            note="whole dqn.train call, warm-up decisions (no gradient step) included; "
            + size_note),
        row("learner/ms_per_training_decision", decision, "ms",
            note="interval between consecutive gradient steps of the real run"),
        row("learner/ms_per_bare_td_update", bare, "ms",
            note=f"dqn.td_update alone, batch {BATCH_SIZE}, 1 thread, pre-sampled batches"),
        row("learner/decision_over_bare_step", ratio, "x", f"<= {RATIO_TARGET}",
            ratio <= RATIO_TARGET),
        row("learner/ms_forward_batch1", parts["forward"], "ms",
            note="greedy action choice; runs on the (1 - epsilon) share of decisions"),
        row("learner/ms_env_step", parts["env"], "ms", note="one decision of ShipEnv, random"),
        row("learner/ms_replay_sample", parts["sample"], "ms", note=f"batch {BATCH_SIZE}"),
        row("learner/ms_unexplained", unexplained, "ms",
            note="decision - bare step - forward - env step - sample (insert, sync, bookkeeping, "
            "noise; negative where epsilon skipped forwards)"),
    ]


if __name__ == "__main__":
    for r_ in run(quick="--quick" in sys.argv[1:]):
        print(f"{r_['name']:<42} {r_['value']:>10.3f} {r_['unit']:<4} {r_['target']}")
