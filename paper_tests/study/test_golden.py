"""One configuration and seed give one run, bit for bit, and the committed runs are what the code
on main makes: the golden replays.

Same seed, same run: a tiny run trained twice gives the same curve.csv and model.pt bytes, in
fp32 and in bf16; another seed gives another run (§5: the seeds are what varies between the 10
samples of a curve). Uses the real environment.

The golden replay is the test that catches any behavioural drift of the environment, the reward,
the renderer, the network or the learner: base seed 0 retrained must give the committed
``data/base/curve.csv`` (every episode's reward, decisions, outcome and COLREG terms) and
``data/base/model.pt`` (the network every transfer run starts from) byte for byte, and the bf16
base seed 0 the stored bf16 run; on a CPU whose kernels sum otherwise, its own replay recorded by
``shipcolav.study.golden`` must. On a CPU kind known to no replay (an emulated CPU is a kind of its
own) it skips in one line naming the kind, and the portable check (``study/test_portable.py``)
guards the learner there. It must pass before and after any refactor; a change of behaviour is
made on purpose, as a new reading (docs/guide/decisions.md#readings). About 70 s on one core
(2,102 decisions, ~1,800 gradient steps) each, hence ``slow``; CI runs them.

The per-CPU replays themselves (no training: the retraining is replaced by a planted run) are
keyed by the CPU's identity, recorded only where the committed run does not repeat, and refused
from a dirty tree. The whole grid's runs are compared with a fresh retraining by ``verify``
(study/test_verify.py).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from shipcolav import paths
from shipcolav.agent import bf16, dqn
from shipcolav.agent.checkpoint import load_checkpoint
from shipcolav.runs import provenance, results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.study import golden

BASE = paths.PAPER_DATA / "base"
ELSEWHERE = ("on a CPU whose kernels cannot repeat the committed run, record its own replay from "
             "a commit that passed it elsewhere: python -m shipcolav.study.golden --record")

needs_bf16 = pytest.mark.skipif(bf16.bf16_unavailable() is not None,
                                reason=f"no bf16 on this machine: {bf16.bf16_unavailable()}")

# Small enough for seconds, large enough that gradient steps and a target sync happen.
TINY = DQNConfig(case="base", seed=0, episodes=3, learning_starts=5, batch_size=8, target_sync=10)
TINY_BF16 = DQNConfig(case="base", seed=3, episodes=3, learning_starts=4, batch_size=4,
                      precision="bf16")


# --- Same seed, same run ------------------------------------------------------------------------


def state_dict(run) -> dict[str, torch.Tensor]:
    return torch.load(run / results.MODEL_FILE, weights_only=True)["state_dict"]


@pytest.mark.slow  # trains three tiny runs
def test_same_seed_same_run_other_seed_other_run(tmp_path):
    first = dqn.train(TINY, tmp_path / "a", progress=False)
    again = dqn.train(TINY, tmp_path / "b", progress=False)
    other = dqn.train(DQNConfig(**{**TINY.to_dict(), "seed": 1}), tmp_path / "c", progress=False)

    curve = (first / results.CURVE_FILE).read_bytes()
    assert curve == (again / results.CURVE_FILE).read_bytes()
    assert sum(results.load_run(first).curve["decisions"]) > TINY.learning_starts  # it trained
    a, b = state_dict(first), state_dict(again)
    assert all(torch.equal(a[k], b[k]) for k in a)

    assert curve != (other / results.CURVE_FILE).read_bytes()
    c = state_dict(other)
    assert not torch.equal(a["fc_advantage.weight"], c["fc_advantage.weight"])
    # Seeds share the configuration hash: they are samples of one configuration.
    assert results.load_run(first).config_hash == results.load_run(other).config_hash


@needs_bf16
def test_bf16_training_is_reproducible_and_stores_the_usual_run(tmp_path):
    first = dqn.train(TINY_BF16, tmp_path / "a", progress=False)
    second = dqn.train(TINY_BF16, tmp_path / "b", progress=False)
    for name in (results.CURVE_FILE, results.MODEL_FILE):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    run = results.load_run(first)
    assert run.config["precision"] == "bf16" and run.config_hash == config_hash(TINY_BF16)
    checkpoint = load_checkpoint(first / results.MODEL_FILE, config_hash(TINY_BF16))
    for name, value in checkpoint["state_dict"].items():  # fp32 masters, as every model.pt
        assert value.dtype == torch.float32 and value.is_contiguous(), name


# --- The golden replays: the committed runs retrained --------------------------------------------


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
    if expected is None:  # a CPU kind known to no replay: one line; test_portable guards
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


@pytest.mark.data
@pytest.mark.slow
@needs_bf16
def test_retraining_bf16_seed_0_gives_the_stored_bf16_run(tmp_path):
    """The bf16 golden replay: the stored bf16 base runs are what this code makes (about 60 s).
    bf16 sums are only reproducible on the same kernels: on a CPU of the stored runs' kind
    (AMX-BF16, torch 2.13.0) the stored run, elsewhere this CPU's recorded replay
    (``shipcolav.study.golden``)."""
    stored_dir = paths.PAPER_DATA / "bf16_base" / "runs" / "base" / "baseline" / "layers=0" / \
        "seed=0"
    stored = json.loads((stored_dir / results.CONFIG_FILE).read_text(encoding="utf-8"))
    cfg = DQNConfig.from_dict(stored["config"])
    assert cfg.precision == "bf16" and config_hash(cfg) == stored["config_hash"]
    assert stored_dir == golden.REPLAYS["bf16"]
    expected = golden.expected("bf16")
    if expected is None:  # a CPU kind known to no bf16 replay: one line
        pytest.skip(golden.unknown("bf16"))
    run = dqn.train(cfg, tmp_path, progress=False)
    if expected != golden.committed("bf16"):  # this CPU's bf16 kernels: its own recorded replay
        assert golden.digests(run) == expected, (
            f"the bf16 replay drifted here ({golden.describe()})")
        return
    assert (run / results.CURVE_FILE).read_bytes() == (stored_dir / results.CURVE_FILE).read_bytes()
    # model.pt is not committed (.gitignore); result.json keeps its digest
    assert golden.digests(run)["model_sha256"] == expected["model_sha256"]


# --- The per-CPU replays, on planted runs --------------------------------------------------------

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
stepping\t: 1
flags\t\t: fpu avx2 avx512f avx512_bf16

processor\t: 1
vendor_id\t: GenuineIntel
cpu family\t: 6
"""


def test_the_cpu_identity_and_info_are_the_first_processor_s(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text(CPUINFO, encoding="utf-8")
    assert provenance.cpu_identity(path) == {
        "vendor": "AuthenticAMD", "family": "26", "model": "2", "stepping": "1",
        "model_name": "AMD EPYC"}
    assert set(provenance.cpu_identity(tmp_path / "none").values()) == {None}
    assert provenance.cpu_info(path) == {"model": "AMD EPYC",
                                         "flags": ["avx2", "avx512f", "avx512_bf16"]}


def _planted(monkeypatch, tmp_path, *, same_as_committed: bool) -> Path:
    """A fake retraining: a copy of the committed fp32 run, its curve changed unless
    ``same_as_committed``; returns the replay file's path."""

    def retrain(name, out):
        run = Path(out) / "run"
        run.mkdir()
        for f in (results.CURVE_FILE, results.MODEL_FILE):
            shutil.copy(golden.REPLAYS["fp32"] / f, run / f)
        if not same_as_committed:
            with (run / results.CURVE_FILE).open("a", encoding="utf-8") as fh:
                fh.write("drift\n")
        return run

    monkeypatch.setattr(golden, "retrain", retrain)
    return tmp_path / "golden_replays.json"


def test_a_cpu_that_repeats_the_committed_run_records_nothing(monkeypatch, tmp_path):
    path = _planted(monkeypatch, tmp_path, same_as_committed=True)
    assert "nothing recorded" in golden.record(("fp32",), "abc", path)["fp32"]
    assert golden.recorded("fp32", path) is None


def test_a_cpu_whose_kernels_differ_gets_its_own_replay_and_only_it(monkeypatch, tmp_path):
    path = _planted(monkeypatch, tmp_path, same_as_committed=False)
    assert "recorded" in golden.record(("fp32",), "abc", path)["fp32"]
    own = golden.recorded("fp32", path)
    assert own is not None and own != golden.committed("fp32")
    assert golden.recorded("bf16", path) is None
    entry = json.loads(path.read_text(encoding="utf-8"))["replays"][0]
    assert entry["commit"] == "abc" and entry["identity"] == golden.identity()
    golden.record(("fp32",), "def", path)  # recorded again: replaced, not added
    assert len(json.loads(path.read_text(encoding="utf-8"))["replays"]) == 1
    other = dict(golden.identity(), torch="0.0")
    monkeypatch.setattr(golden, "identity", lambda: other)
    assert golden.recorded("fp32", path) is None  # another CPU or torch: not this replay


def test_recording_from_a_dirty_tree_is_refused(monkeypatch, capsys):
    monkeypatch.setattr(provenance, "git_commit", lambda: ("abc", True))
    monkeypatch.setattr(golden, "record", lambda *a, **k: pytest.fail("recorded"))
    assert golden.main(["--record"]) == 2
    assert "clean checkout" in capsys.readouterr().err


def test_into_records_a_trial_into_another_file_than_the_committed_one(monkeypatch, tmp_path,
                                                                         capsys):
    path = _planted(monkeypatch, tmp_path, same_as_committed=False)
    monkeypatch.setattr(provenance, "git_commit", lambda: ("abc", False))
    before = golden.FILE.read_bytes()
    assert golden.main(["--record", "--only", "fp32", "--into", str(path)]) == 0
    assert golden.recorded("fp32", path) is not None and golden.FILE.read_bytes() == before
    assert capsys.readouterr().out.startswith("fp32: recorded this CPU's replay")
    assert golden.main(["--record", "--into", str(tmp_path)]) == 2  # a folder: refused


def test_the_committed_digests_are_the_committed_files():
    assert golden.committed("fp32") == golden.digests(golden.REPLAYS["fp32"])
    stored = json.loads((golden.REPLAYS["bf16"] / results.RESULT_FILE).read_text(encoding="utf-8"))
    assert golden.committed("bf16")["model_sha256"] == stored["model_sha256"]


def test_the_effective_instruction_set_is_the_cpu_s_best_capped_by_the_emulation():
    zen5 = {"flags": ["avx2", "avx512f", "avx512_bf16"]}
    xeon = {"flags": ["avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"]}
    assert provenance.effective_isa(zen5, {})["onednn"] == "AVX512_CORE_BF16"
    assert provenance.effective_isa(xeon, {})["onednn"] == "AVX512_CORE_AMX"
    assert provenance.effective_isa({"flags": ["avx2"]}, {})["onednn"] == "AVX2"
    capped = {"ONEDNN_MAX_CPU_ISA": "avx2"}
    assert provenance.effective_isa(xeon, capped)["onednn"] == "AVX2"
    assert provenance.effective_isa({"flags": ["avx2"]}, {"ONEDNN_MAX_CPU_ISA": "AVX512_CORE"}
                                    )["onednn"] == "AVX2"  # a cap above the CPU changes nothing
    assert set(provenance.machine_kind()) == {"cpu", "isa"}


def test_an_emulated_cpu_is_a_kind_of_its_own(monkeypatch, tmp_path):
    key = golden.identity()
    path = tmp_path / "golden_replays.json"
    old_style = {"cpu": key["cpu"], "torch": key["torch"]}  # recorded before the ISA was keyed
    other_isa = {**key, "isa": {"onednn": "SSE41", "aten": "DEFAULT"}}
    path.write_text(json.dumps({"replays": [
        {"name": "fp32", "identity": old_style, "digests": {"curve_sha256": "old"}},
        {"name": "bf16", "identity": other_isa, "digests": {"curve_sha256": "sse"}}]}))
    for name in golden.EMULATION_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert golden.recorded("fp32", path) == {"curve_sha256": "old"}  # unemulated: this kind's
    assert golden.recorded("bf16", path) is None  # another instruction set
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX2")
    assert golden.recorded("fp32", path) is None  # emulated: not the entry recorded natively
    assert "python -m shipcolav.study.golden --record" in golden.unknown("fp32")
    assert golden.describe() in golden.unknown("fp32")


def test_the_committed_run_is_expected_only_on_the_kinds_it_repeats_on(monkeypatch, tmp_path):
    none = tmp_path / "none.json"
    for name in golden.EMULATION_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(provenance, "cpu_info", lambda *a: dict(golden.COMMITTED_KINDS[0]))
    assert golden.expected("fp32", none) == golden.committed("fp32")
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    assert golden.expected("fp32", none) is None
    monkeypatch.delenv("ATEN_CPU_CAPABILITY")
    monkeypatch.setattr(provenance, "cpu_info", lambda *a: {"model": "AMD EPYC", "flags": ["avx2"]})
    assert golden.expected("fp32", none) is None
