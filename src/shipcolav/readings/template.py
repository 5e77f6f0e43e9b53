"""The ``template`` reading's learner and what it costs: its DQN settings (``TEMPLATE_DQN``, the
Double-Dueling-DQN notebook's), the episode lengths and costs it was planned with, and the
projected course of a run (``template_schedule``) and of its grid (``template_grid_hours``).

The reading itself, with the words each setting rests on, is registered in
``shipcolav.readings``; it quotes the numbers computed here. The functions take the DQN
settings they project (a reading's ``dqn``, or a stored run's configuration) as an argument, so
this module imports nothing of the package.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

TEMPLATE_EPISODES = 7000
"""Episodes per run of the ``template`` reading: enough for its schedule (10,000 random decisions,
then 10,000 of annealing) to finish and for at least as many decisions as the annealing took to
follow at epsilon 0.1 in every case it runs (``template_schedule``; checked by
``paper_tests/readings/test_template.py``)."""

TEMPLATE_DQN: Mapping[str, Any] = {
    "network": "template", "double_dqn": True, "loss": "mse", "target_update_tau": 0.001,
    "train_frequency": 4, "learning_starts": 10_000, "epsilon_schedule": "decisions",
    "exploration_decisions": 10_000, "epsilon_end": 0.1, "buffer_size": 50_000,
    "max_grad_norm": None, "precision": "bf16", "episodes": TEMPLATE_EPISODES,
}
"""The ``template`` reading's ``DQNConfig`` settings (the reading's ``dqn``)."""

TEMPLATE_CASES = ("case1", "case4")
"""The target cases the ``template`` reading was registered on (its ``registered_cases``)."""

TEMPLATE_RANDOM_EPISODE_DECISIONS = {"base": 6.2, "case1": 9.07, "case2": 6.2, "case3": 3.92,
                                     "case4": 3.61}
"""Mean decisions per episode of 200 uniform random episodes per case (numpy default_rng(0), the
first reset seeded 0): the template's first 10,000 decisions are all random. Checked by
``paper_tests/readings/test_template.py``."""

TEMPLATE_LEARNED_EPISODE_DECISIONS = {"base": 4.54, "case1": 7.6, "case2": 6.15, "case3": 5.54,
                                      "case4": 5.64}
"""Mean decisions per episode over the last fifth of the reference runs of each case (their
epsilon 0.05): the episode length of a learned policy. Checked against data/ by
``paper_tests/readings/test_template.py``."""

TEMPLATE_COST_MS = {"decision": 1.15, "greedy_action": 1.16, "gradient_step": 17.27}
"""The template learner's cost in bf16, measured (2026-12-16) by ``python -m
benchmarks.template_cost`` (a scratch configuration: 300 episodes of the base case,
learning_starts 300): per decision the environment and the replay (1.15 ms), per greedy action the
batch-1 forward (1.16 ms), per gradient step the Double-DQN step and the soft update (16.44 +
0.83 ms). Under load (a running 2-job grid and a test suite on the 2 cores, load average about
4.4); two more measurements gave 0.98, 0.96, 14.84 ms and 1.05, 0.80, 13.42 ms (9.4 h for the
whole grid, 5.2 h for cases 1 and 4): the slowest is kept."""

TEMPLATE_CORES = 2


def template_schedule(case: str, dqn: Mapping[str, Any],
                      episodes: int = TEMPLATE_EPISODES) -> dict[str, float]:
    """The expected course of one run of ``case`` under the DQN settings ``dqn`` (the template's:
    ``learning_starts``, ``exploration_decisions``, ``epsilon_end``, ``train_frequency``): episodes
    of the random phase (``learning_starts`` decisions at the random episode length) and of the
    annealing (``exploration_decisions`` at the mean of the random and learned lengths), decisions
    left at ``epsilon_end`` (at the learned length), decisions, greedy actions and gradient steps
    in all, and the seconds they cost at ``TEMPLATE_COST_MS``."""
    random_length = TEMPLATE_RANDOM_EPISODE_DECISIONS[case]
    learned_length = TEMPLATE_LEARNED_EPISODE_DECISIONS[case]
    start, span, end = dqn["learning_starts"], dqn["exploration_decisions"], dqn["epsilon_end"]
    random_episodes = start / random_length
    anneal_episodes = span / ((random_length + learned_length) / 2)
    settled = max(0.0, episodes - random_episodes - anneal_episodes) * learned_length
    decisions = start + span + settled
    greedy = span * (1.0 - (1.0 + end) / 2) + settled * (1.0 - end)
    steps = (decisions - start) / dqn["train_frequency"]
    seconds = (decisions * TEMPLATE_COST_MS["decision"] + greedy * TEMPLATE_COST_MS["greedy_action"]
               + steps * TEMPLATE_COST_MS["gradient_step"]) / 1000.0
    return {"random_episodes": random_episodes, "anneal_episodes": anneal_episodes,
            "settled_decisions": settled, "decisions": decisions, "greedy_actions": greedy,
            "gradient_steps": steps, "seconds": seconds}


def template_settled_decisions(decisions: int, dqn: Mapping[str, Any]) -> int:
    """How many of a run's ``decisions`` (numbered from 1, as ``agent.dqn.epsilon_at_decision``
    numbers them) under the DQN settings ``dqn`` (a stored run's configuration) were taken at
    ``epsilon_end``: those past the random phase and the annealing (``learning_starts +
    exploration_decisions``). The measured counterpart of ``template_schedule``'s
    ``settled_decisions``, read from a stored run's result.json by
    ``replication/template_settled.py``."""
    return max(0, decisions - dqn["learning_starts"] - dqn["exploration_decisions"])


def template_grid_hours(cases: tuple[str, ...], dqn: Mapping[str, Any], seeds: int = 10,
                        configurations: int = 10, episodes: int = TEMPLATE_EPISODES) -> float:
    """Projected wall hours of a grid under the DQN settings ``dqn`` on ``cases``: ``seeds`` base
    runs, then ``seeds`` x ``configurations`` runs per case, on ``TEMPLATE_CORES`` cores (one run
    per core)."""
    seconds = seeds * template_schedule("base", dqn, episodes)["seconds"] + sum(
        seeds * configurations * template_schedule(case, dqn, episodes)["seconds"]
        for case in cases)
    return seconds / TEMPLATE_CORES / 3600.0
