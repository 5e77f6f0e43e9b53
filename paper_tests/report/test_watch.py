"""Seeing an episode: stored rollouts replayed through the environment, the viewer's
frames (``render()``'s, at every decision), the window's keys under SDL's dummy driver, saved
GIFs and MP4s, the ``watch`` command's errors, and the README's committed GIFs."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script
from shipcolav import cli, paths
from shipcolav.report import watch
from shipcolav.runs import stored_rollout
from shipcolav.sim import rollout
from shipcolav.sim.env import ShipEnv
from shipcolav.sim.scenarios import get_case

BASE_ROLLOUT = paths.PAPER_DATA / "base" / "greedy.json"
CASE2_ROLLOUT = paths.PAPER_DATA / "runs/case2/baseline/layers=0/seed=0/greedy.json"


@pytest.fixture(scope="module")
def base_moments() -> list[rollout.Moment]:
    return stored_rollout.replay(stored_rollout.read_rollout(BASE_ROLLOUT))


@pytest.fixture(scope="module")
def frame_maker() -> watch.FrameMaker:
    return watch.FrameMaker(get_case("base"), "test")


def stored_json() -> dict:
    return json.loads(BASE_ROLLOUT.read_text(encoding="utf-8"))


def write_rollout(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "greedy.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# -- the environment's hook and the replay -----------------------------------------------------
def test_record_trace_changes_nothing_but_adds_the_steps() -> None:
    actions = [6, 3, 0, 3, 2]
    plain, traced = ShipEnv("case4"), ShipEnv("case4")
    traced.record_trace = True
    for env in (plain, traced):
        env.reset(seed=0)
    for a in actions:
        obs_p, r_p, term_p, trunc_p, info_p = plain.step(a)
        obs_t, r_t, term_t, trunc_t, info_t = traced.step(a)
        trace = info_t.pop("trace")
        assert "trace" not in info_p
        assert (obs_p == obs_t).all() and r_p == r_t and (term_p, trunc_p) == (term_t, trunc_t)
        assert info_p == info_t
        assert len(trace) == info_t["sim_steps"]
        last = trace[-1]
        assert [last["x"], last["y"], last["heading"]] == info_t["own_ship"]
        assert last["target_ships"] == info_t["target_ships"]
        assert last["colregs"] == info_t["colregs"]
        if term_t or trunc_t:
            break


@pytest.mark.data
def test_a_stored_rollout_replays_to_its_stored_return(base_moments) -> None:
    data = stored_json()
    last = base_moments[-1]
    assert last.outcome == data["outcome"] == "goal"
    assert last.reward == pytest.approx(data["return"], rel=1e-9)
    assert (last.decision, last.step) == (data["decisions"], data["sim_steps"])
    at_decisions = [m.own_ship[:2] for m in base_moments if m.at_decision]
    assert np.allclose(at_decisions, data["own_path"], atol=stored_rollout.POSITION_TOLERANCE)
    # Between decisions, the track the stored path cannot show: one moment per 20 s step.
    assert len(base_moments) == data["sim_steps"] + 1
    assert np.allclose(np.diff([m.time for m in base_moments])[:-1], 20.0)


def test_the_running_reward_adds_up_to_each_step_return() -> None:
    env = ShipEnv("case2")
    env.reset(seed=0)
    returns, done = [], False
    actions = itertools.cycle([6, 0, 3])
    while not done:
        _, r, terminated, truncated, _ = env.step(next(actions))
        returns.append(r)
        done = terminated or truncated
    actions = itertools.cycle([6, 0, 3])
    moments = list(rollout.play(ShipEnv("case2"), stored_rollout.replay_policy(actions)))
    assert moments[-1].outcome is not None
    ends = [m for m in moments if m.at_decision][1:]
    assert [m.reward for m in ends] == pytest.approx(np.cumsum(returns).tolist(), rel=1e-12)


@pytest.mark.data
@pytest.mark.parametrize("change, message", [
    (lambda d: d.update({"return": d["return"] + 1.0}), "the replay ends goal with return"),
    (lambda d: d.update({"outcome": "collision"}), "the stored rollout collision"),
    (lambda d: d["own_path"][2].__setitem__(1, d["own_path"][2][1] + 500.0),
     "at decision 2 no single action reaches the stored position"),
    (lambda d: d.update({"own_path": d["own_path"] + [[0.0, 0.0]]}), "the replay ended (goal)"),
    (lambda d: d.pop("own_path"), "lacks own_path"),
])
def test_a_rollout_the_environment_does_not_reproduce_fails_in_one_line(tmp_path, change,
                                                                         message) -> None:
    data = stored_json()
    change(data)
    path = write_rollout(tmp_path, data)
    pattern = message.replace("(", r"\(").replace(")", r"\)")
    with pytest.raises(stored_rollout.ReplayError, match=pattern):
        stored_rollout.replay(stored_rollout.read_rollout(path, "base"))


@pytest.mark.data
def test_the_case_comes_from_the_run_or_the_caller(tmp_path) -> None:
    path = write_rollout(tmp_path, stored_json())  # no config.json beside it
    with pytest.raises(stored_rollout.ReplayError, match="pass --case"):
        stored_rollout.read_rollout(path)
    with pytest.raises(stored_rollout.ReplayError, match="does not start as case2"):
        stored_rollout.read_rollout(path, "case2")
    assert stored_rollout.read_rollout(BASE_ROLLOUT).case == "base"  # from data/base/config.json


@pytest.mark.data
def test_a_last_action_that_parts_by_centimetres_is_still_told_apart() -> None:
    # This run reaches the goal one 20 s step into its 8th action, where actions 0, 1 and 2 end
    # 6 cm apart (a tolerance of metres would call it ambiguous).
    stored = stored_rollout.read_rollout(
        paths.PAPER_DATA / "runs/case1/finetune/layers=2/seed=7/greedy.json")
    actions = stored_rollout.recover_actions(stored)
    assert len(actions) == len(stored.own_path) - 1 and actions[-1] == 0


@pytest.mark.data
@pytest.mark.slow
def test_every_stored_rollout_replays() -> None:
    files = sorted(paths.PAPER_DATA.glob("runs/*/*/*/*/greedy.json"))
    assert files
    for path in files:
        stored_rollout.recover_actions(stored_rollout.read_rollout(path))


# -- frames and the window ---------------------------------------------------------------------
@pytest.mark.data
def test_frames_are_render_frames_at_every_decision(base_moments, frame_maker) -> None:
    env = ShipEnv("base", render_mode="rgb_array")
    env.reset(seed=0)
    actions = [m.action for m in base_moments if m.at_decision and m.action is not None]
    decisions = [m for m in base_moments if m.at_decision]
    assert (frame_maker.scene(decisions[0]) == env.render()).all()
    for a, moment in zip(actions, decisions[1:], strict=True):
        env.step(a)
        frame = frame_maker(moment)
        assert frame.shape == (600, 896, 3) and frame_maker.size == (896, 600)
        assert (frame[:, :600] == env.render()).all()  # the scene, untouched by the overlay
    env.close()


@pytest.mark.data
def test_the_overlay_says_what_the_moment_is(base_moments) -> None:
    case = get_case("base")
    texts = [" ".join(part for part in line[:2] if part) for line in
             watch.panel_lines(base_moments[20], case, "label")]
    assert "time 400 s" in texts and "decision 1" in texts and "action +25 deg" in texts
    assert "target ship 1 zone colreg" in texts and "crossing give-way" in texts
    assert any(t.startswith("reward ") for t in texts)
    assert [t.split()[0] for t in texts if t.startswith("   R_")] == [
        "R_goal", "R_col", "R_colregs", "R_dist", "R_dev"]
    final = [" ".join(line[:2]) for line in watch.panel_lines(base_moments[-1], case)]
    assert "outcome goal" in final


def post_keys(*keys: int) -> None:
    import pygame

    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))


@pytest.mark.data
def test_window_keys_pause_step_and_quit(base_moments, frame_maker) -> None:
    import pygame

    on_screen = {}

    def on_frame(index: int, frame: np.ndarray) -> None:
        screen = pygame.surfarray.array3d(pygame.display.get_surface()).transpose(1, 0, 2)
        on_screen[index] = (screen == frame).all()
        if index == 0:
            post_keys(pygame.K_SPACE, pygame.K_RIGHT, pygame.K_RIGHT, pygame.K_q)

    shown = watch.show(base_moments, frame_maker, fps=1000, on_frame=on_frame)
    assert shown == [0, 1, 2]  # space paused before the first tick; two steps; q
    assert all(on_screen.values()) and sorted(on_screen) == [0, 1, 2]


@pytest.mark.data
def test_right_arrow_while_playing_steps_and_pauses(base_moments, frame_maker) -> None:
    import pygame

    def on_frame(index: int, frame: np.ndarray) -> None:
        if index == 3:
            post_keys(pygame.K_RIGHT)
            # q after 0.3 s; at 1000 fps, unpaused playback would have reached the end by then.
            pygame.time.set_timer(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q), 300, 1)

    assert watch.show(base_moments, frame_maker, fps=1000, on_frame=on_frame) == [0, 1, 2, 3, 4]


@pytest.mark.data
def test_window_plays_to_the_end_under_the_dummy_driver(base_moments, frame_maker) -> None:
    shown = watch.show(base_moments[:12], frame_maker, fps=1000)
    assert shown == list(range(12))


@pytest.mark.data
def test_window_resumes_after_a_second_space(base_moments, frame_maker) -> None:
    import pygame

    def on_frame(index: int, frame: np.ndarray) -> None:
        if index == 0:
            post_keys(pygame.K_SPACE, pygame.K_RIGHT, pygame.K_SPACE)
        if index == 5:
            post_keys(pygame.K_q)

    assert watch.show(base_moments, frame_maker, fps=1000, on_frame=on_frame) == list(range(6))


# -- files -------------------------------------------------------------------------------------
@pytest.mark.data
def test_saved_gif_has_one_exact_frame_per_moment(tmp_path, base_moments, frame_maker) -> None:
    from PIL import Image

    path = tmp_path / "out" / "base.gif"
    count = watch.save(base_moments[:9], frame_maker, path, fps=10, progress=False)
    with Image.open(path) as gif:
        assert count == gif.n_frames == 9
        assert gif.size == frame_maker.size == (896, 600)
        assert gif.info["duration"] == 100 and gif.info["loop"] == 0
        for i in (0, 8):
            gif.seek(i)
            assert (np.asarray(gif.convert("RGB")) == frame_maker(base_moments[i])).all()
    assert not list(path.parent.glob("*.tmp*"))


@pytest.mark.data
def test_saved_mp4_has_one_frame_per_moment(tmp_path, base_moments, frame_maker) -> None:
    import imageio.v2 as imageio

    path = tmp_path / "base.mp4"
    assert watch.save(base_moments[:6], frame_maker, path, fps=10, progress=False) == 6
    with imageio.get_reader(path, format="FFMPEG") as reader:
        frames = [frame for frame in reader.iter_data()]  # (list(reader) asks len(): inf)
    assert len(frames) == 6 and frames[0].shape == (600, 896, 3)
    # Lossy, but the picture is the one drawn: mean error of a few grey levels.
    assert np.abs(frames[0].astype(int) - frame_maker(base_moments[0])).mean() < 4


@pytest.mark.data
def test_save_refuses_other_formats(tmp_path, base_moments, frame_maker) -> None:
    with pytest.raises(ValueError, match=r"\.gif or an \.mp4"):
        watch.save(base_moments[:2], frame_maker, tmp_path / "x.avi", progress=False)


# -- the command -------------------------------------------------------------------------------
def run(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        code = cli.main(["watch", *argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "error:" in line]


def bad_argvs(tmp_path: Path) -> list[tuple[list[str], str]]:
    not_a_model = tmp_path / "model.pt"
    not_a_model.write_text("weights", encoding="utf-8")
    not_json = tmp_path / "greedy.json"
    not_json.write_text("{", encoding="utf-8")
    a_directory = tmp_path / "folder.gif"
    a_directory.mkdir()
    base = str(BASE_ROLLOUT)
    return [
        ([], "--model --rollout"),
        (["--model", str(tmp_path / "missing.pt")], "missing.pt does not exist"),
        (["--model", str(not_a_model)], "not a shipcolav checkpoint"),
        (["--rollout", str(tmp_path / "missing.json")], "missing.json does not exist"),
        (["--rollout", str(not_json)], "is not valid JSON"),
        (["--rollout", base, "--case", "case9"], "case9"),
        (["--rollout", base, "--case", "case2"], "does not start as case2"),
        (["--rollout", base, "--model", "m.pt"], "not allowed with argument"),
        (["--rollout", base, "--fps", "0"], "'0'"),
        (["--rollout", base, "--save", str(tmp_path / "base.avi")], ".gif or an .mp4"),
        (["--rollout", base, "--save", str(a_directory)], "is a directory"),
        (["--rollout", base, "--reading", "bogus"], "unknown reading 'bogus'"),
        # The head-on reading judges case 2's target ship 2 otherwise: same track, another return.
        (["--rollout", str(CASE2_ROLLOUT), "--reading", "head-on"],
         "(case2, reading head-on): the replay ends goal with return"),
    ]


@pytest.mark.data
def test_watch_errors_are_one_line(tmp_path, capsys) -> None:
    for argv, expected in bad_argvs(tmp_path):
        code, out, err = run(argv, capsys)
        lines = error_lines(err)
        assert code == 2, (argv, err)
        assert len(lines) == 1 and expected in lines[0], (argv, err)
        assert "Traceback" not in err
    assert [p.name for p in tmp_path.glob("*.gif")] == ["folder.gif"]  # nothing written


@pytest.mark.data
def test_watch_saves_the_base_rollout(tmp_path, capsys) -> None:
    from PIL import Image

    target = tmp_path / "base.gif"
    code, out, err = run(["--rollout", str(BASE_ROLLOUT), "--save", str(target),
                          "--no-progress"], capsys)
    assert code == 0, err
    stored = stored_json()
    assert f"goal, return {stored['return']:.1f}, 5 decisions, 74 simulation steps" in out
    assert "reproduced" in out and f"wrote {target}: 75 frames of 896 x 600 px" in out
    with Image.open(target) as gif:
        assert gif.n_frames == stored["sim_steps"] + 1


@pytest.mark.data
def test_watch_replays_under_a_reading_that_keeps_the_simulator(tmp_path, capsys) -> None:
    code, out, err = run(["--rollout", str(BASE_ROLLOUT), "--reading", "exploit-early",
                          "--save", str(tmp_path / "b.gif"), "--no-progress"], capsys)
    assert code == 0, err
    assert "in base (reading exploit-early): goal" in out and "reproduced" in out


@pytest.mark.data
def test_watch_plays_a_network(tmp_path, capsys) -> None:
    target = tmp_path / "model.gif"
    code, out, err = run(["--model", str(paths.BASE_CHECKPOINT), "--case", "case4",
                          "--save", str(target), "--no-progress"], capsys)
    assert code == 0, err
    assert " in case4: " in out and "(greedy policy)" in out and target.is_file()


# -- the README's GIFs -------------------------------------------------------------------------
def gifs_script():
    return load_script("gifs", register=True)


@pytest.mark.data
@pytest.mark.parametrize("case", ["base", "case1", "case2", "case3", "case4",
                                  "imazu-01", "imazu-05", "imazu-17"])
def test_readme_gifs_are_small_current_and_shown(case) -> None:
    """Each GIF is the stored rollout drawn now; an Imazu situation's exactly when the study's
    runs of it are in data/imazu (before, there is no GIF of it)."""
    from PIL import Image

    from shipcolav.sim.encounters import builtin_case

    gifs = gifs_script()
    path = paths.REPO_ROOT / "figures" / f"watch_{case}.gif"
    if case in gifs.IMAZU and case not in gifs.imazu_landed(paths.PAPER_DATA):
        assert not path.exists(), f"{path}: a GIF of a situation whose runs are not landed"
        return
    stored = stored_rollout.read_rollout(gifs.greedy_file(paths.PAPER_DATA, case), case)
    moments = stored_rollout.replay(stored)
    shown = gifs.frames_of(moments)
    label = (gifs.RUNS | gifs.IMAZU)[case][2]
    make_frame = watch.FrameMaker(builtin_case(case), label, scale=gifs.SCALE)
    with Image.open(path) as gif:
        assert gif.n_frames == len(shown)
        assert gif.size == make_frame.size
        for i in (0, len(shown) // 2, len(shown) - 1):  # current: rerun replication/gifs.py
            gif.seek(i)
            assert (np.asarray(gif.convert("RGB")) == make_frame(shown[i])).all(), (case, i)
    assert path.stat().st_size < 500_000  # "well under 1 MB each"
    assert f"figures/watch_{case}.gif" in (paths.REPO_ROOT / "README.md").read_text()
