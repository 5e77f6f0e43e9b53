"""The figure scripts of the study (Figs. 2, 3, 4, 7, 8): they draw from stored results, and a
script whose data is missing names what is missing and exits non-zero, never skipping a seed.

The scripts run in this process with ``paths.DATA`` and ``paths.FIGURES`` pointed at tmp_path,
on fake runs written by ``_fake_study`` (never into the repository's data/).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from _fake_study import write_greedy, write_study
from shipcolav import paths, study
from shipcolav.results import run_dir

REPLICATION = Path(__file__).resolve().parents[1] / "replication"


@pytest.fixture
def figures(tmp_path, monkeypatch) -> Path:
    out = tmp_path / "figures"
    monkeypatch.setattr(paths, "FIGURES", out)
    monkeypatch.setattr(paths, "DATA", tmp_path / "data")
    monkeypatch.syspath_prepend(str(REPLICATION))  # fig8 imports fig7, as when run as a script
    return out


def script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPLICATION / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules.setdefault(name, module)
    return module


def drew(figures: Path, name: str) -> bool:
    return all((figures / f"{name}.{ext}").stat().st_size > 1000 for ext in ("png", "pdf"))


@pytest.mark.parametrize("name", ["fig7", "fig8"])
def test_learning_curves_refuse_missing_data_by_name(figures, name):
    data = write_study(paths.DATA, seeds=(0, 1), episodes=3, cases=("case1", "case3"),
                       profile="quick")
    missing_case = "case2" if name == "fig7" else "case4"
    with pytest.raises(SystemExit, match=rf"{missing_case}/baseline/layers=0/seed=0: missing"):
        script(name).main(["--data", str(data)])
    assert not (figures / f"{name}.png").exists()


def test_learning_curves_are_drawn_from_every_seed(figures):
    write_study(paths.DATA, seeds=(0, 1, 2), episodes=12, cases=("case1", "case2"),
                profile="quick")
    script("fig7").main([])
    assert drew(figures, "fig7")


def test_fig4_names_the_missing_rollouts(figures):
    write_greedy(paths.DATA / "base", [[-11112, 0], [0, 2000]], [[[0, 11112], [0, 0]]])
    with pytest.raises(SystemExit) as info:
        script("fig4").main([])
    message = str(info.value)
    for case in ("case1", "case2", "case3", "case4"):
        assert str(run_dir(paths.DATA, case, "baseline", "0", 0) / "greedy.json") in message
    assert "base/greedy.json" not in message


def test_fig4_draws_every_case(figures):
    from shipcolav.scenarios import CASES

    for case in ("base", *study.TARGET_CASES):
        targets = [[[ts.x, ts.y], [ts.x, ts.y - 5000]] for ts in CASES[case].target_ships]
        directory = (paths.DATA / "base" if case == "base"
                     else run_dir(paths.DATA, case, "baseline", "0", 0))
        write_greedy(directory, [[-11112, 0], [0, 3000], [11000, 0]], targets)
    script("fig4").main([])
    assert drew(figures, "fig4")


def test_fig3_and_fig2_need_no_results(figures):
    script("fig3").main()
    script("fig2").main()
    assert drew(figures, "fig3") and drew(figures, "fig2")


def test_fig2_traces_one_real_action_whose_steps_sum_to_r_a():
    fig2 = script("fig2")
    start, trace = fig2.traced_action()
    assert start["time"] > 0  # target ship 1 was reached first
    assert len(trace) >= 3
    assert sum(s["reward"] for s in trace) == pytest.approx(
        sum(trace[-1][f"cum_{k}"] for k in ("goal", "col", "colregs", "dist", "dev")))
    assert trace[-1]["cum_colregs"] > 0  # giving way to starboard inside R is rewarded
