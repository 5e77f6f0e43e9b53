"""The grid on Dask gives the same runs as on this machine's processes
(docs/guide/decisions.md#profiles-and-budget: "on a GPU or a Dask cluster, faster"): the smoke grid
of the base case and case 1 (11 runs) on

- the local backend (loky processes),
- ``backend="dask"`` with no scheduler (the grid starts a ``distributed.LocalCluster`` on
  127.0.0.1 itself),
- ``python -m shipcolav grid --backend dask --scheduler tcp://127.0.0.1:PORT`` against a
  ``distributed.LocalCluster`` this test starts (port chosen by the system),

and every run's curve.csv, greedy.json and model.pt tensors are the same in all three.
"""

from __future__ import annotations

import subprocess

import pytest

from _grid_runs import differences, expected_dirs, grid_argv, subprocess_env
from shipcolav.runs import results
from shipcolav.study import grid, grid_plan

CASES = ("base", "case1")


def _run_in_process(out, **kwargs) -> dict:
    summary = grid.run_grid("smoke", out, jobs=2, cases=CASES, progress=False,
                            base=grid_plan.base_checkpoint(out), **kwargs)
    assert summary["counts"] == {"done": 11, "skipped": 0, "failed": 0}, summary
    return summary


@pytest.mark.slow
def test_the_grid_on_dask_gives_the_runs_of_the_local_backend(tmp_path):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    local, own_cluster, scheduler = (tmp_path / n for n in ("local", "dask", "scheduler"))
    _run_in_process(local)
    assert _run_in_process(own_cluster, backend="dask")["backend"] == "dask"

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      scheduler_port=0, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        done = subprocess.run(
            grid_argv(scheduler, "--cases", *CASES, "--backend", "dask", "--scheduler", address),
            env=subprocess_env(), capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "11 done, 0 skipped, 0 failed" in done.stdout

    dirs = expected_dirs(local, cases=CASES[1:])
    assert len(dirs) == 11
    for directory in dirs:  # the smoke profile trains: the runs compared took gradient steps
        run = results.load_run(directory)
        assert sum(run.curve["decisions"]) > run.config["learning_starts"], directory
    for other in (own_cluster, scheduler):
        assert differences(local, other, [*dirs, local / "base"]) == [], other
