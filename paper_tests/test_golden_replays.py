"""The per-CPU golden replays (``shipcolav.study.golden``): keyed by the CPU's identity, recorded
only where the committed run does not repeat, refused from a dirty tree. No training: the
retraining is replaced by a planted run (the replays themselves are test_golden's and
test_bf16's)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from shipcolav.runs import provenance, results
from shipcolav.study import golden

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


def test_the_committed_digests_are_the_committed_files():
    assert golden.committed("fp32") == golden.digests(golden.REPLAYS["fp32"])
    stored = json.loads((golden.REPLAYS["bf16"] / results.RESULT_FILE).read_text(encoding="utf-8"))
    assert golden.committed("bf16")["model_sha256"] == stored["model_sha256"]
