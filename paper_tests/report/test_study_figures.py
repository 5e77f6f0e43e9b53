"""The figure scripts of the study (Figs. 2, 3, 4, 7, 8, the base case's learning): they draw
from stored results, and a script whose data is missing names what is missing and exits non-zero,
never skipping a seed.

The scripts run in this process with ``paths.DATA`` and ``paths.FIGURES`` pointed at tmp_path,
on fake runs written by ``_fake_study`` (never into the repository's data/).
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import pytest

from _fake_study import write_greedy, write_grid, write_run, write_study
from _scripts import load_script
from shipcolav import paths
from shipcolav.report import plotting
from shipcolav.runs import atomic, random_returns, results
from shipcolav.runs.results import run_dir
from shipcolav.sim.cases import TARGET_CASES

REPLICATION = Path(__file__).resolve().parents[2] / "replication"


@pytest.fixture
def figures(tmp_path, monkeypatch) -> Path:
    out = tmp_path / "figures"
    monkeypatch.setattr(paths, "FIGURES", out)
    monkeypatch.setattr(paths, "DATA", tmp_path / "data")
    return out


def script(name: str):
    return load_script(name)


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


@pytest.fixture
def saved(monkeypatch) -> list:
    """The matplotlib figures the scripts save, in order (saved as usual as well)."""

    figs = []
    original = plotting.save

    def save(fig, name, *args, **kwargs):
        figs.append(fig)
        return original(fig, name, *args, **kwargs)

    monkeypatch.setattr(plotting, "save", save)
    return figs


def panel_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_partial_learning_curves_draw_only_complete_lines_and_mark_the_panels(figures, saved):
    data = write_study(paths.DATA, seeds=(0, 1), episodes=6, cases=("case1", "case2"),
                       profile="quick")
    (run_dir(data, "case2", "finetune", "3", 1) / "result.json").unlink()  # still training
    with pytest.raises(SystemExit, match=r"case2/finetune/layers=3/seed=1: no result.json"):
        script("fig7").main([])  # without --partial: refused, by name
    assert not (figures / "fig7.png").exists()
    script("fig7").main(["--partial"])
    assert drew(figures, "fig7")
    (ft1, fe1, ft2, fe2) = saved[-1].axes[:4]
    assert len(ft1.get_lines()) == 6 and len(fe1.get_lines()) == 5  # baseline + levels
    assert len(ft2.get_lines()) == 5 and len(fe2.get_lines()) == 5  # 3 conv left out whole
    assert "runs missing: 1" in panel_texts(ft2)
    assert not any("missing" in t for ax in (ft1, fe1, fe2) for t in panel_texts(ax))
    assert any("PARTIAL GRID (39 of 40 runs)" in t.get_text() for t in saved[-1].texts)


def test_partial_fig8_draws_case3_while_case4_has_not_started(figures, saved):
    write_study(paths.DATA, seeds=(0, 1), episodes=6, cases=("case3",), profile="quick")
    script("fig8").main(["--partial"])
    assert drew(figures, "fig8")
    (ft3, fe3, ft4, fe4) = saved[-1].axes[:4]
    assert len(ft3.get_lines()) == 6 and len(fe3.get_lines()) == 5
    assert not ft4.get_lines() and not fe4.get_lines()
    assert "runs missing: 12" in panel_texts(ft4)  # (baseline + 5 levels) x 2 seeds
    assert "runs missing: 10" in panel_texts(fe4)


def test_fig4_names_the_missing_rollouts(figures):
    write_greedy(paths.DATA / "base", [[-11112, 0], [0, 2000]], [[[0, 11112], [0, 0]]])
    with pytest.raises(SystemExit) as info:
        script("fig4").main([])
    message = str(info.value)
    for case in ("case1", "case2", "case3", "case4"):
        assert str(run_dir(paths.DATA, case, "baseline", "0", 0) / "greedy.json") in message
    assert "base/greedy.json" not in message


def write_played_greedy(directory: Path, case: str, actions: list[int]) -> dict:
    """A greedy.json the environment reproduces (fig4 replays it): ``actions``, cycled, played
    to the episode's end and stored as the grid stores a greedy episode."""
    from shipcolav.sim.env import ShipEnv

    env = ShipEnv(case)
    _, info = env.reset(seed=0)
    own, targets = [info["own_ship"][:2]], [[t[:2]] for t in info["target_ships"]]
    total, steps = 0.0, 0
    for action in itertools.cycle(actions):
        _, reward, terminated, truncated, info = env.step(action)
        total, steps = total + reward, steps + info["sim_steps"]
        own.append(info["own_ship"][:2])
        for path, ship in zip(targets, info["target_ships"], strict=True):
            path.append(ship[:2])
        if terminated or truncated:
            break
    write_greedy(directory, own, targets, outcome=info["outcome"], ret=total, sim_steps=steps)
    return {"decisions": len(own) - 1, "sim_steps": steps}


def test_fig4_draws_every_case_along_the_simulated_track(figures, saved):
    episodes = {}
    for case in ("base", *TARGET_CASES):
        directory = run_dir(paths.DATA, case, "baseline", "0", 0)  # base: the base network's run
        episodes[case] = write_played_greedy(directory, case, [6, 3, 3, 0, 3])
    script("fig4").main([])
    assert drew(figures, "fig4")
    for ax, case in zip(saved[-1].axes, episodes, strict=False):
        lines = {line.get_label(): line for line in ax.get_lines()}
        track = lines["own ship after training (every 20 s step)"].get_xdata()
        marks = lines["own ship at each decision"].get_xdata()
        assert len(track) == episodes[case]["sim_steps"] + 1  # every step, not the decisions
        assert len(marks) == episodes[case]["decisions"] + 1


def test_fig4_refuses_a_rollout_it_cannot_replay(figures):
    for case in ("base", *TARGET_CASES):
        write_played_greedy(run_dir(paths.DATA, case, "baseline", "0", 0), case, [6, 3])
    tampered = run_dir(paths.DATA, "case3", "baseline", "0", 0) / "greedy.json"
    data = json.loads(tampered.read_text(encoding="utf-8"))
    data["return"] += 5.0
    tampered.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(SystemExit, match=r"case3/baseline/layers=0/seed=0/greedy.json \(case3\): "
                       r"the replay ends"):
        script("fig4").main([])
    assert not (figures / "fig4.png").exists()


def test_fig3_and_fig2_need_no_results(figures):
    script("fig3").main([])
    script("fig2").main([])
    assert drew(figures, "fig3") and drew(figures, "fig2")


def test_fig2_traces_one_real_action_whose_steps_sum_to_r_a():
    fig2 = script("fig2")
    start, trace = fig2.traced_action()
    assert start["time"] > 0  # target ship 1 was reached first
    assert len(trace) >= 3
    assert sum(s["reward"] for s in trace) == pytest.approx(
        sum(trace[-1][f"cum_{k}"] for k in ("goal", "col", "colregs", "dist", "dev")))
    assert trace[-1]["cum_colregs"] > 0  # giving way to starboard inside R is rewarded


def _help(name: str, entry: str, cwd: Path, capsys) -> str:
    """``replication/NAME.py --help``'s text: its ``main`` in this process, or the script run
    as a program from ``cwd``."""
    if entry == "in_process":
        with pytest.raises(SystemExit) as done:
            script(name).main(["--help"])
        assert done.value.code == 0, name
        return capsys.readouterr().out
    return subprocess.run([sys.executable, str(REPLICATION / f"{name}.py"), "--help"],
                          capture_output=True, text=True, cwd=cwd, check=True).stdout


@pytest.mark.parametrize("entry", ["in_process",
                                   pytest.param("python_script", marks=pytest.mark.slow)])
def test_every_figure_script_shares_the_data_and_figures_options(tmp_path, capsys, entry):
    """``--data`` and ``--figures`` come from ``plotting.arguments`` in every script that reads
    stored results; run as programs (slow), each runs from anywhere, importing no other script."""
    for name in ("fig4", "fig7", "fig8", "base_learning"):
        shown = _help(name, entry, tmp_path, capsys)
        assert "--data" in shown and "--figures" in shown, name
    for name in ("fig1", "fig2", "fig3", "fig5", "fig6"):  # drawn from the configuration only
        shown = _help(name, entry, tmp_path, capsys)
        assert "--figures" in shown and "--data" not in shown, name


def test_fig8_writes_into_the_figures_folder_it_is_given(tmp_path, figures):
    write_study(paths.DATA, seeds=(0, 1), episodes=6, cases=("case3", "case4"), profile="quick")
    elsewhere = tmp_path / "elsewhere"
    script("fig8").main(["--figures", str(elsewhere)])
    assert drew(elsewhere, "fig8") and not (figures / "fig8.png").exists()


# -- The base case's learning curves (replication/base_learning.py) -------------------------------


def write_base_runs(data: Path, seeds: tuple[int, ...], grid_seeds: int) -> None:
    """Base runs of ``seeds``, their greedy episodes, grid.json naming ``grid_seeds`` seeds and
    stored random returns."""
    for seed in seeds:
        directory = write_run(data, "base", "baseline", "0", seed,
                              [10.0 * seed + e for e in range(12)])
        atomic.write_json(directory / "greedy.json", {
            "outcome": "goal", "return": 900.0, "decisions": 5, "sim_steps": 60,
            "own_path": [[-11112.0, 0.0], [-10000.0, 500.0]], "target_paths": []})
    write_grid(data, "quick", grid_seeds, 12)
    (data / "base").mkdir(parents=True, exist_ok=True)
    atomic.write_json(data / "base" / random_returns.RANDOM_RETURNS_FILE,
                       {"case": "base", "episodes": 2, "seed": 0, "returns": [40.0, 60.0]})


def test_base_learning_draws_every_seed_of_the_grid_with_the_stored_random_level(figures, saved):
    write_base_runs(paths.DATA, (0, 1, 2), grid_seeds=3)
    script("base_learning").main([])
    assert drew(figures, "base_learning")
    labels = [line.get_label() for line in saved[-1].axes[0].get_lines()]
    assert "baseline, mean of 3 seeds" in labels
    assert "uniform random policy (50)" in labels  # the stored returns' mean, not a replay
    assert (paths.DATA / "base_learning.md").read_text().count("| goal |") == 3


def test_base_learning_names_a_seed_of_the_grid_that_is_missing(figures):
    write_base_runs(paths.DATA, (0, 2), grid_seeds=3)
    with pytest.raises(SystemExit, match=r"seed 1: .*base/baseline/layers=0/seed=1"):
        script("base_learning").main([])
    assert not (figures / "base_learning.png").exists()


def test_base_learning_needs_the_grid_manifest_and_the_random_returns(figures):
    write_base_runs(paths.DATA, (0,), grid_seeds=1)
    (paths.DATA / "base" / random_returns.RANDOM_RETURNS_FILE).unlink()
    with pytest.raises(SystemExit, match=r"random_returns.json is missing"):
        script("base_learning").main([])
    (paths.DATA / results.GRID_FILE).unlink()
    write_base_runs(paths.DATA, (0,), grid_seeds=1)
    (paths.DATA / results.GRID_FILE).unlink()
    with pytest.raises(SystemExit, match=r"no grid.json under"):
        script("base_learning").main([])
