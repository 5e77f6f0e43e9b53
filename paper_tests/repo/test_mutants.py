"""Every semantic break a reviewer tried on the learner and the stored results fails a test.

Each mutant is one line of the package changed (the breaks a reviewer tried, and two of the
simulator); it is applied alone to a copy of ``src/`` and the tests named for it are run against
that copy (``PYTHONPATH`` first, ``SHIPCOLAV_ROOT`` at this checkout for the data). The test
passes only if every one of those tests now fails: a suite that let a mutant through would be a
suite that cannot see the break.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

PORTABLE = ("study/test_portable.py::test_every_fp32_variant_updates_as_recorded_within_the_"
            "measured_tolerance")
"""The portable golden check, which needs no recorded replay: it must kill every learner mutant
on any CPU (CI runs these mutants under the AVX2 emulation too)."""

# name: (file under src/shipcolav, old text, new text, tests that must fail)
MUTANTS = {
    "no terminal mask": (
        "agent/dqn.py", "cfg.gamma * next_q_values * not_terminated", "cfg.gamma * next_q_values",
        ["agent/test_dqn.py::test_td_update_matches_the_hand_worked_targets_and_loss", PORTABLE]),
    "bootstrap from the online network": (
        "agent/dqn.py", "next_q_values = target_forward(next_obs).amax(dim=1)",
        "next_q_values = q_forward(next_obs).amax(dim=1)",
        ["agent/test_dqn.py::test_td_update_matches_the_hand_worked_targets_and_loss", PORTABLE]),
    "discount 0.5 in code": (
        "agent/dqn.py", "cfg.gamma * next_q_values", "0.5 * next_q_values",
        ["agent/test_dqn.py::test_td_update_uses_the_configured_discount_and_reward_scale",
         PORTABLE]),
    "discount 0.98 in code": (
        "agent/dqn.py", "cfg.gamma * next_q_values", "0.98 * next_q_values", [PORTABLE]),
    "time-limit truncation stored as terminal": (
        "agent/dqn.py", "step.next_obs, step.terminated)",
        "step.next_obs, step.terminated or step.truncated)",
        ["agent/test_dqn.py::test_a_time_limit_truncation_is_stored_as_not_terminal"]),
    "soft update at twice tau": (
        "agent/dqn.py", "soft_update(target_network, q_network, cfg.target_update_tau)",
        "soft_update(target_network, q_network, 2 * cfg.target_update_tau)", [PORTABLE]),
    "soft update towards the target": (
        "agent/dqn.py", "torch._foreach_lerp_(list(target_network.parameters()), "
        "list(q_network.parameters()),", "torch._foreach_lerp_(list(q_network.parameters()), "
        "list(target_network.parameters()),",
        ["readings/test_template.py::test_the_soft_update_moves_the_target_by_tau_and_keeps_shared_"
         "weights_exact", PORTABLE]),
    "soft update on every decision": (
        "agent/dqn.py", "    elif stepped:\n        soft_update(",
        "    elif True:\n        soft_update(",
        ["readings/test_template.py::test_a_short_template_run_trains_with_soft_updates"]),
    "double DQN chooses a' by the target network": (
        "agent/dqn.py", "best_actions = q_forward(next_obs)",
        "best_actions = target_forward(next_obs)",
        ["readings/test_template.py::test_the_double_dqn_squared_error_matches_the_hand_worked_targets",
         PORTABLE]),
    "squared error instead of Huber": (
        "agent/dqn.py",
        "F.huber_loss(current_q_values, targets, delta=cfg.huber_delta)",
        "F.mse_loss(current_q_values, targets)",
        ["agent/test_dqn.py::test_td_update_matches_the_hand_worked_targets_and_loss"]),
    "target network never synced": (
        "agent/dqn.py", "target_network.load_state_dict(q_network.state_dict())", "pass",
        ["agent/test_dqn.py::test_the_target_network_is_the_online_network_at_each_sync_and_only_"
         "then"]),
    "always greedy": (
        "agent/dqn.py", "if rng.random() < epsilon:", "if rng.random() < 0.0:",
        ["agent/test_dqn.py::test_a_training_run_explores_at_its_epsilon"]),
    "feature extraction not frozen": (
        "agent/transfer.py", "params[name].requires_grad_(False)", "pass",
        ["agent/test_dqn.py::test_transferred_layers_after_gradient_steps"]),
    "encounter judged afresh every step": (
        "sim/env.py", "if self._latched[i] is None:", "if True:",
        ["sim/test_colregs.py::test_an_encounter_is_judged_once_when_the_target_enters_r_and_kept",
         "data/test_freeze.py::test_the_simulator_behaves_as_at_the_freeze"]),
    "5.2.2-e measured on case 1": (
        "analysis/paper_claims.py",
        'against_its_panel("final_mean", "case4", "feature_extraction", "4", "less",',
        'against_its_panel("final_mean", "case1", "feature_extraction", "4", "less",',
        ["data/test_claims.py::test_the_stored_claims_table_matches_the_stored_runs_number_for_"
         "number"]),
    "one more integration sub-step": (
        "sim/dynamics.py", "SUBSTEPS = 4", "SUBSTEPS = 5",
        ["data/test_freeze.py::test_every_stored_run_is_what_the_current_code_would_make",
         "data/test_freeze.py::test_the_simulator_behaves_as_at_the_freeze"]),
}


@pytest.mark.parametrize("name", list(MUTANTS))
def test_every_mutant_names_tests_that_exist(name: str) -> None:
    """A test moved to another folder or renamed would leave its mutant running nothing."""
    for test in MUTANTS[name][3]:
        file, _, function = test.partition("::")
        path = REPO / "paper_tests" / file
        assert path.is_file(), f"{name}: {file} is no file under paper_tests/"
        assert f"def {function}(" in path.read_text(encoding="utf-8"), (
            f"{name}: {file} has no test {function}")


@pytest.mark.slow
@pytest.mark.parametrize("name", list(MUTANTS))
def test_the_suite_kills_the_mutant(tmp_path: Path, name: str) -> None:
    module, old, new, tests = MUTANTS[name]
    src = tmp_path / "src"
    shutil.copytree(REPO / "src", src, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    target = src / "shipcolav" / module
    text = target.read_text(encoding="utf-8")
    assert text.count(old) >= 1, f"{name}: {old!r} is no longer in {module}; update the mutant"
    target.write_text(text.replace(old, new, 1), encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(src), "SHIPCOLAV_ROOT": str(REPO),
           "SDL_VIDEODRIVER": "dummy", "OMP_NUM_THREADS": "1"}
    where = subprocess.run([sys.executable, "-c", "import shipcolav; print(shipcolav.__file__)"],
                           env=env, capture_output=True, text=True, timeout=120, check=True)
    assert where.stdout.strip().startswith(str(src)), f"the copy is not imported: {where.stdout}"
    for test in tests:
        done = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
             str(REPO / "paper_tests" / test)], cwd=tmp_path, env=env, capture_output=True,
            text=True, timeout=900, check=False)
        assert done.returncode == 1, (f"mutant {name!r} survived {test} (exit "
                                      f"{done.returncode}):\n{done.stdout[-1500:]}")
