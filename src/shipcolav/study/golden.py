"""The golden replays on every CPU: base seed 0 retrained bit for bit, in fp32 and in bf16.

The golden replays (``paper_tests/study/test_golden.py``) retrain a committed base run,
``REPLAYS``: ``fp32`` the reference's (``data/base``), ``bf16`` the bf16 reading's base run.
A run repeats bit for bit only where torch's kernels sum and round as they did when it was made.
The committed fp32 run repeats on the project's first AMD EPYC and on the Intel Xeon with
AMX-BF16; the bf16 run, made on that Xeon, needs its AMX-BF16 kernels. On an AMD EPYC of family
26 the fp32 kernels sum otherwise too (the retrained curve leaves the committed one at episode 69),
and the model name and flags that runs record (``provenance.cpu_info``) do not tell that CPU from
the first EPYC.

So a CPU whose kernels cannot repeat a committed run gets its own replay, ``FILE``: the digests of
curve.csv and model.pt that the code made there, keyed by ``provenance.machine_kind`` (vendor,
family, model, stepping, and the instruction sets the kernels effectively run on, so that a CPU
emulated with ``ONEDNN_MAX_CPU_ISA`` / ``ATEN_CPU_CAPABILITY`` is a kind of its own) and the torch
version. It is recorded (``record``) only from a commit
whose training code has passed the committed replays on a CPU they repeat on, and the entry names
that commit, so it pins the same behaviour. A replay then compares a retraining with this CPU kind's
recorded digests where it has them, else, on a CPU the committed run is known to repeat on
(``COMMITTED_KINDS``), with the committed run. On a CPU kind known to neither it cannot run: the
test skips in one line that names the kind and says how to record it, and the portable check
(``shipcolav.study.portable``), which needs no recorded replay, guards the learner there.

    python -m shipcolav.study.golden --record   # retrain both here and record this CPU's replays
    python -m shipcolav.study.golden --record --only fp32 --into /tmp/replays.json  # a trial
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.runs import atomic, provenance, results

REPLAYS = {
    "fp32": paths.PAPER_DATA / "base",
    "bf16": paths.PAPER_DATA / "bf16_base" / "runs" / "base" / "baseline" / "layers=0" / "seed=0",
}
"""Replay name -> the committed run it retrains."""
FILE = paths.PAPER_DATA / "golden_replays.json"


EMULATION_VARIABLES = provenance.EMULATION_VARIABLES

COMMITTED_KINDS = ({"model": "Intel(R) Xeon(R) Processor",
                    "flags": ["avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"]},)
"""The CPUs (``provenance.cpu_info``, unemulated) the committed replay runs are known to repeat on:
the Intel Xeon with AMX-BF16 that made the bf16 base run and repeated the fp32 one. (The project's
first AMD EPYC repeated the fp32 run too, but no run of it records its identity.)"""


def emulated() -> bool:
    """Whether an emulation variable (``provenance.EMULATION_VARIABLES``) is set here."""
    return bool(provenance.emulated())


def identity() -> dict[str, Any]:
    """What a recorded replay is keyed by: this CPU (``provenance.cpu_identity``), the instruction
    sets torch's kernels effectively run on (``provenance.effective_isa``: an emulated CPU is a
    kind of its own) and torch."""
    import torch

    kind = provenance.machine_kind()
    return {**kind, "torch": torch.__version__}


def _same_kind(entry: dict[str, Any], key: dict[str, Any]) -> bool:
    """Whether a recorded entry's identity is this machine's ``key``. Entries recorded before the
    instruction sets were part of the key name none: they were recorded unemulated, so they are
    this machine's only where no emulation variable is set."""
    if "isa" not in entry:
        return not emulated() and entry == {k: key[k] for k in ("cpu", "torch")}
    return entry == key


def describe(key: dict[str, Any] | None = None) -> str:
    """A machine kind in words with its torch: "AuthenticAMD family 23 model 1 stepping 2
    (oneDNN AVX2, ATen AVX2), torch 2.13.0+cpu"."""
    key = identity() if key is None else key
    return f"{provenance.kind_label(key)}, torch {key['torch']}"


def digests(run: Path) -> dict[str, str]:
    """The sha256 of a run's curve.csv and model.pt."""
    return {"curve_sha256": results.file_sha256(run / results.CURVE_FILE),
            "model_sha256": results.file_sha256(run / results.MODEL_FILE)}


def committed(name: str) -> dict[str, str]:
    """The committed run's digests (its model.pt's from result.json where it is not committed)."""
    run = REPLAYS[name]
    if (run / results.MODEL_FILE).is_file():
        return digests(run)
    stored = json.loads((run / results.RESULT_FILE).read_text(encoding="utf-8"))
    return {"curve_sha256": results.file_sha256(run / results.CURVE_FILE),
            "model_sha256": stored["model_sha256"]}


def _entries(path: Path = FILE) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    return json.loads(path.read_text(encoding="utf-8"))["replays"]


def recorded(name: str, path: Path = FILE) -> dict[str, str] | None:
    """This CPU kind's recorded digests of replay ``name``, or None where it has none."""
    key = identity()
    for entry in _entries(path):
        if entry["name"] == name and _same_kind(entry["identity"], key):
            return entry["digests"]
    return None


def expected(name: str, path: Path = FILE) -> dict[str, str] | None:
    """The digests replay ``name`` must give on this machine: its kind's recorded ones, else the
    committed run's on a CPU the committed run is known to repeat on (``COMMITTED_KINDS``,
    unemulated); None on a CPU kind that is known to neither (``unknown``)."""
    own = recorded(name, path)
    if own is not None:
        return own
    if not emulated() and provenance.cpu_info() in COMMITTED_KINDS:
        return committed(name)
    return None


def unknown(name: str) -> str:
    """The one line a replay prints where this CPU kind has no replay (``expected`` None)."""
    return (f"the {name} golden replay cannot run here: no replay is recorded for this CPU kind "
            f"({describe()}); record one from a clean checkout of a commit whose training code "
            "passed it elsewhere with python -m shipcolav.study.golden --record (until then "
            "the portable check, shipcolav.study.portable, guards the learner here)")


def retrain(name: str, out: Path) -> Path:
    """Retrain the committed run of replay ``name`` into ``out``; returns the new run's folder."""
    from shipcolav.agent import dqn
    from shipcolav.runs.run_config import DQNConfig, config_hash

    stored = json.loads((REPLAYS[name] / results.CONFIG_FILE).read_text(encoding="utf-8"))
    cfg = DQNConfig.from_dict(stored["config"])
    if config_hash(cfg) != stored["config_hash"]:
        raise ValueError(f"the code's configuration hash for the {name} replay differs from the "
                         "committed one: a constant or a setting changed")
    return dqn.train(cfg, out, progress=False)


def record(names: tuple[str, ...], commit: str, path: Path = FILE) -> dict[str, str]:
    """Retrain each replay here and record this CPU's digests where they differ from the
    committed run's (replacing an earlier entry of this CPU); returns name -> what was done."""
    done, entries, key = {}, _entries(path), identity()
    for name in names:
        with tempfile.TemporaryDirectory() as work:
            made = digests(retrain(name, Path(work)))
        entries = [e for e in entries
                   if not (e["name"] == name and _same_kind(e["identity"], key))]
        if made == committed(name):
            done[name] = "repeats the committed run here: nothing recorded"
            continue
        entries.append({"name": name, "identity": key, "digests": made, "commit": commit,
                        "cpu_label": provenance.cpu_label(provenance.cpu_info())})
        done[name] = f"recorded this CPU's replay ({made['curve_sha256'][:12]})"
    atomic.write_json(path, {"about": "shipcolav.study.golden: the golden replays of CPUs whose "
                             "kernels cannot repeat the committed runs", "replays": entries})
    return done


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--record", action="store_true", required=True,
                        help="retrain both replays here and record this CPU's digests")
    parser.add_argument("--only", choices=sorted(REPLAYS), help="one replay only")
    parser.add_argument("--into", type=Path, default=FILE, metavar="FILE",
                        help=f"the replays file recorded into (default: the committed {FILE.name}"
                             "; another file to try the recording without touching it)")
    args = parser.parse_args(argv)
    commit, dirty = provenance.git_commit()
    if commit is None or dirty:
        print(f"error: record from a clean checkout of a commit (commit {commit}, dirty {dirty})",
              file=sys.stderr)
        return 2
    if args.into.exists() and not args.into.is_file():
        print(f"error: --into {args.into} is not a file", file=sys.stderr)
        return 2
    names = (args.only,) if args.only else tuple(REPLAYS)
    for name, outcome in record(names, commit, args.into).items():
        print(f"{name}: {outcome}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
