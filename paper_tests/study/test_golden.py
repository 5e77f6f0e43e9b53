"""The golden replay: base seed 0 retrained by the code on main is the committed run, bit for bit.

This is the test that catches any behavioural drift of the environment, the reward, the renderer,
the network or the learner: the committed ``data/base/curve.csv`` (every episode's reward,
decisions, outcome and COLREG terms) and ``data/base/model.pt`` (the network every transfer run
starts from) must come out of ``dqn.train`` identical, byte for byte; on a CPU whose kernels sum
otherwise, its own replay recorded by ``shipcolav.study.golden`` must. On a CPU kind known to no
replay (an emulated CPU is a kind of its own) it skips in one line naming the kind, and the
portable check (``test_portable.py``) guards the learner there. It must pass before and after
any refactor; a change of behaviour is made on purpose, as a new reading
(docs/guide/decisions.md#readings).

About 70 s on one core (2,102 decisions, ~1,800 gradient steps), hence ``slow``; CI runs it.
"""

from __future__ import annotations

import json

import pytest
import torch

from shipcolav import paths
from shipcolav.agent import dqn
from shipcolav.runs import results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.study import golden

BASE = paths.PAPER_DATA / "base"
ELSEWHERE = ("on a CPU whose kernels cannot repeat the committed run, record its own replay from "
             "a commit that passed it elsewhere: python -m shipcolav.study.golden --record")


@pytest.mark.data
@pytest.mark.slow
def test_retraining_base_seed_0_gives_the_committed_curve_and_network(tmp_path) -> None:
    for name in (results.CONFIG_FILE, results.CURVE_FILE, results.MODEL_FILE):
        if not (BASE / name).is_file():
            pytest.fail(f"{BASE / name} is missing: the golden replay needs the committed base run")
    stored = json.loads((BASE / results.CONFIG_FILE).read_text(encoding="utf-8"))
    cfg = DQNConfig.from_dict(stored["config"])
    assert config_hash(cfg) == stored["config_hash"], (
        "the code's configuration hash for the base run differs from the committed one: a "
        "constant or a setting changed")
    expected = golden.expected("fp32")
    if expected is None:  # a CPU kind known to no replay: one line, and test_portable guards
        pytest.skip(golden.unknown("fp32"))
    run = dqn.train(cfg, tmp_path, progress=False)
    if expected != golden.committed("fp32"):  # this CPU's kernels sum otherwise: its own replay
        assert golden.digests(run) == expected, (
            f"the fp32 replay drifted from this CPU kind's recorded one ({golden.FILE.name}, "
            f"{golden.describe()})")
        return

    new_curve = (run / results.CURVE_FILE).read_bytes().splitlines()
    old_curve = (BASE / results.CURVE_FILE).read_bytes().splitlines()
    first = next((i for i, (a, b) in enumerate(zip(new_curve, old_curve, strict=False)) if a != b),
                 None)
    assert first is None and len(new_curve) == len(old_curve), (
        f"curve.csv drifted ({ELSEWHERE}); first differing line {first}:\n"
        f"  committed {old_curve[first]!r}\n"
        f"  retrained {new_curve[first]!r}" if first is not None else
        f"curve.csv has {len(new_curve)} lines, the committed one {len(old_curve)}")

    new = torch.load(run / results.MODEL_FILE, weights_only=True)
    old = torch.load(BASE / results.MODEL_FILE, weights_only=True)
    moved = [k for k in old["state_dict"] if not torch.equal(new["state_dict"][k],
                                                             old["state_dict"][k])]
    assert not moved, f"model.pt drifted in {moved}"
    assert (run / results.MODEL_FILE).read_bytes() == (BASE / results.MODEL_FILE).read_bytes()
