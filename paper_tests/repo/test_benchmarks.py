"""The benchmark suite runs end to end and reports every figure (``python -m benchmarks``). Slow
(about a minute): ``python -m benchmarks --quick`` in full. It never asserts a speed: a test that
fails on a busy machine tests the machine."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from shipcolav.sim.cases import CASE_NAMES

REPO = Path(__file__).resolve().parents[2]

EXPECTED_ROWS = (
    *(f"sim/{case}/{figure}" for case in CASE_NAMES
      for figure in ("ms_per_decision", "sim_steps_per_s", "speedup_vs_solve_ivp")),
    "sim/solve_ivp/sim_steps_per_s", "sim/render/ms_per_frame",
    "learner/decisions_per_s_whole_run", "learner/ms_per_training_decision",
    "learner/ms_per_bare_td_update", "learner/decision_over_bare_step",
    "learner/ms_forward_batch1", "learner/ms_env_step", "learner/ms_replay_sample",
    "learner/ms_unexplained",
    "peer/sb3_check_env", "peer/ours_decisions_per_s", "peer/sb3_decisions_per_s",
    "peer/ours_over_sb3", "peer/ours_whole_run_decisions_per_s",
    "peer/sb3_whole_run_decisions_per_s",
    "grid/runs_per_hour_1_job", "grid/runs_per_hour_2_jobs", "grid/scaling_2_jobs",
    "grid/seconds_per_tiny_run", "grid/seconds_per_episode_tiny_run",
    "grid/decisions_per_episode", "grid/ms_per_training_decision",
    "grid/paper_projected_hours", "grid/paper_projected_hours_at_5000_decisions",
    *(f"real/{name}" for name in (
        "matmul_gflops", "step_gflop", "step_floor_ms", "ms_per_bare_td_update",
        "bare_td_update_over_floor", "runs_per_hour_1_job", "runs_per_hour_2_jobs",
        "scaling_2_jobs_real", "ms_per_decision", "ms_per_decision_floor",
        "ms_per_decision_over_floor", "grid_mean_decisions_per_run", "paper_projected_hours",
        "paper_floor_hours", "paper_projected_over_floor")),
    *(f"real/seed={seed}/{name}" for seed in (1, 2) for name in (
        "seconds_1_job", "seconds_2_jobs", "decisions", "gradient_steps", "ms_per_decision",
        "floor_s", "seconds_over_floor")),
    "memory/peak_rss_small_training_run_mb", "memory/peak_rss_full_replay_mb",
    "memory/replay_full_mb", "memory/bytes_per_transition",
    "memory/bytes_per_transition_measured",
    "variants/default_ms_per_step", "variants/nchw_contiguous", "variants/plain_adam",
    "variants/threads_2", "variants/bf16_autocast", "variants/mkldnn_off",
    "variants/malloc_arena_max_2", "variants/jemalloc", "variants/tcmalloc",
    *(f"bf16/{name}" for name in (
        "supported", "amx_executions", "step_ms_fp32", "step_ms_autocast", "step_ms_bf16",
        "step_autocast_over_fp32", "step_bf16_over_fp32", "decision_ms_fp32",
        "decision_ms_bf16", "decision_bf16_over_fp32", "forward_batch1_ms_fp32",
        "forward_batch1_ms_bf16", "recast_ms", "ours_decisions_per_s", "sb3_decisions_per_s",
        "ours_over_sb3", "stored_grid_decisions", "paper_projected_hours_fp32",
        "paper_projected_hours_bf16", "paper_measured_hours_bf16", "profile_convolutions_ms",
        "profile_matrix_products_ms", "profile_adam_ms", "profile_grad_norm_clip_ms",
        "profile_casts_copies_ms", "profile_relu_ms", "profile_other_ms")),
)
"""Every row the suite reports; a peer row says "not installed" without Stable-Baselines3, and
an allocator row "not available" without its library, but the row is there."""


@pytest.mark.slow
def test_quick_suite_writes_every_figure(tmp_path):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(REPO / "src"), str(REPO),
                                           os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--quick", "--out", str(tmp_path)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]

    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    names = [r["name"] for r in rows]
    assert sorted(names) == sorted(EXPECTED_ROWS)
    assert not [n for n in names if n.endswith("/error")]
    assert all(r["value"] != "" for r in rows)
    assert {r["met"] for r in rows} <= {"True", "False", ""}

    results_md = (tmp_path / "RESULTS.md").read_text()
    assert "- CPU: " in results_md and "- cores: " in results_md  # the machine is named
    assert "torch: " in results_md and "load average before" in results_md
    for name in EXPECTED_ROWS:
        assert f"`{name}`" in results_md
    assert not list(tmp_path.glob("*.tmp"))  # written atomically, nothing left over
