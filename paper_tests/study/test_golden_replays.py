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
