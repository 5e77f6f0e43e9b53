"""The ``template`` reading's cost, measured before its runs: what one decision, one
greedy action and one gradient step of its learner cost in bf16, and the grid's projected hours.

A scratch configuration, NOT the registered reading: the template's learner (its network, Double
DQN, squared error, soft update, per-decision epsilon, a step every 4 decisions, no clip, bf16)
on ``--episodes`` episodes (default 300) of the base case, with ``learning_starts`` 300 and
``exploration_decisions`` 600 so that the short run holds random decisions, greedy decisions and
gradient steps. ``dqn.choose_action``, the learner's gradient step (``dqn.td_update``) and
``dqn.soft_update`` are timed where ``dqn.train`` calls them; the rest of the run's wall
time, per decision, is the environment and the replay. Prints one JSON object: the three costs
(ms) and ``template.template_grid_hours`` at them (the reading's text quotes
``template.TEMPLATE_COST_MS``, one such measurement).

    python -m benchmarks.template_cost [--episodes N]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from shipcolav import readings  # noqa: E402 (after the environment settings)
from shipcolav.agent import dqn  # noqa: E402 (after the environment settings)
from shipcolav.readings import template  # noqa: E402
from shipcolav.runs.run_config import DQNConfig  # noqa: E402


def scratch_config(episodes: int) -> DQNConfig:
    """The template's learner on a short run (see the module docstring)."""
    template = dict(readings.READINGS["template"].dqn)
    template.update(episodes=episodes, learning_starts=300, exploration_decisions=600)
    return DQNConfig(**template)


def measure(episodes: int) -> dict[str, object]:
    timers = {name: [0.0, 0] for name in ("greedy_action", "random_action", "gradient_step",
                                          "soft_update")}
    choose, step, soft = dqn.choose_action, dqn.td_update, dqn.soft_update

    def timed(name: str, call, *args, **kwargs):
        start = time.perf_counter()
        value = call(*args, **kwargs)
        timers[name][0] += time.perf_counter() - start
        timers[name][1] += 1
        return value

    def timed_choose(q_network, obs, epsilon, rng, *args, **kwargs):
        state = rng.bit_generator.state  # peek at the draw choose_action is about to make
        greedy = rng.random() >= epsilon
        rng.bit_generator.state = state
        return timed("greedy_action" if greedy else "random_action", choose, q_network, obs,
                     epsilon, rng, *args, **kwargs)

    dqn.choose_action = timed_choose
    dqn.td_update = lambda *a, **k: timed("gradient_step", step, *a, **k)
    dqn.soft_update = lambda *a, **k: timed("soft_update", soft, *a, **k)
    try:
        with tempfile.TemporaryDirectory() as out:
            run = dqn.train(scratch_config(episodes), out, progress=False)
            result = json.loads((run / "result.json").read_text())
    finally:
        dqn.choose_action, dqn.td_update, dqn.soft_update = choose, step, soft
    timed_total = sum(seconds for seconds, _ in timers.values())
    per_call = {name: 1000 * seconds / max(count, 1) for name, (seconds, count) in timers.items()}
    cost = {
        "decision": 1000 * (result["wall_time_s"] - timed_total) / result["decisions"]
        + per_call["random_action"],
        "greedy_action": per_call["greedy_action"],
        "gradient_step": per_call["gradient_step"] + per_call["soft_update"],
    }
    saved = dict(template.TEMPLATE_COST_MS)
    template.TEMPLATE_COST_MS.update(cost)
    try:
        hours = {"all_cases": template.template_grid_hours(readings.TARGET_CASES,
                                                            template.TEMPLATE_DQN),
                 "case1_case4": template.template_grid_hours(template.TEMPLATE_CASES,
                                                              template.TEMPLATE_DQN)}
    finally:
        template.TEMPLATE_COST_MS.update(saved)
    return {"episodes": episodes, "decisions": result["decisions"],
            "calls": {name: count for name, (_, count) in timers.items()},
            "ms": {**per_call, **{f"per_{k}": v for k, v in cost.items()}},
            "cost_ms": cost, "projected_hours": hours,
            "load_average": os.getloadavg()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=300)
    print(json.dumps(measure(parser.parse_args().episodes), indent=1))


if __name__ == "__main__":
    main()
