"""How a run is checked to reproduce: the one surface of the checks, strongest first, each with
what it needs (docs/guide/reproducing.md).

1. **The freeze** (``freeze_differences``): the simulator still does what it did when the stored
   runs were made. Scripted and seeded random episodes in every case give the returns, outcomes,
   actions and frames recorded in ``FREEZE`` (``identity.behaviour_fingerprint``), and a run's
   configuration hash (``config_hash``) reads every declared simulator constant and DQN setting,
   so a stored run whose inputs moved is named stale. Any CPU (``paper_tests/data/test_freeze.py``).
2. **The machine kind** (``machine_kind``, ``kind_label``): which kernels a run's bits come from
   (vendor, family, model, stepping, the instruction sets torch effectively runs on). Every run
   records it, and it decides which of the checks below can be bitwise here.
3. **The golden replay** (``golden``): base seed 0 retrained here in fp32 and in bf16 and
   compared byte for byte with the committed run, or with this CPU kind's recorded replay; on a
   CPU kind known to neither it cannot run, and says so in one line
   (``python -m shipcolav.study.golden --record`` records one).
4. **The portable check** (``portable_differences``): the learner's update and the simulator's
   rollout pinned within a tolerance measured across kernel sets, so it guards the learner on any
   CPU, including one without a golden replay.
5. **verify** (``verify``, ``python -m shipcolav verify``): stored runs retrained and compared
   byte for byte where this CPU can repeat them (``repeat_obstacle`` says why not), and, on any
   CPU, by distribution: ``--lines N`` (every seed of N lines, paired tests and equivalence
   within the registered margin) and ``--claim ID`` (one claim's runs, its verdict recomputed).
6. **The study from scratch** (``fresh``, ``bash run_all.sh --fresh DIR``): every stored results
   root retrained into DIR, then ``verify --against DIR``.

``checks_here`` says which of them this machine gets; ``python -m shipcolav.study.reproduce``
prints it. Importing this module imports no torch.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from shipcolav import paths
from shipcolav.runs.identity import behaviour_fingerprint, config_hash, fingerprint_differences
from shipcolav.runs.provenance import kind_label, machine_kind
from shipcolav.study import fresh, golden, portable, verify
from shipcolav.study.verify import repeat_obstacle

__all__ = ["FREEZE", "checks_here", "config_hash", "freeze_differences", "fresh", "golden",
           "kind_label", "machine_kind", "portable", "portable_differences", "repeat_obstacle",
           "verify"]

FREEZE = paths.PAPER_DATA / "base" / "FREEZE.json"
"""The freeze, committed beside the base network: its commit, the base run's configuration hash,
the hash version and the simulator's behavioural fingerprint."""


def freeze_differences(path: Path = FREEZE) -> list[str]:
    """What the simulator does now that it did not at the freeze (``path``): one line a quantity
    that moved; empty when it behaves as frozen."""
    stored = json.loads(path.read_text(encoding="utf-8"))["behaviour_fingerprint"]
    return fingerprint_differences(stored, behaviour_fingerprint())


def portable_differences() -> list[str]:
    """The portable check here (``portable.check``): one line a quantity outside the tolerance;
    empty when the learner behaves as recorded."""
    return portable.check()


def checks_here() -> list[str]:
    """Which checks this machine gets, one line each (docs/guide/reproducing.md tabulates them)."""
    kind = machine_kind()
    lines = [f"machine kind: {kind_label(kind)}",
             "freeze: any CPU (python -m pytest paper_tests/data/test_freeze.py)"]
    for name in golden.REPLAYS:
        if golden.recorded(name) is not None:
            how = "bitwise, against this CPU kind's recorded replay"
        elif golden.expected(name) is not None:
            how = "bitwise, against the committed run"
        else:
            how = "cannot run here: no replay recorded for this CPU kind"
        lines.append(f"golden replay {name}: {how}")
    lines.append("portable check: any CPU (python -m shipcolav.study.portable)")
    fp32 = ("bitwise for fp32 runs made on another CPU kind"
            if verify.fp32_repeats_here(verify.cpu_flags())
            else "bitwise only for runs made on this CPU kind; the others by distribution "
                 "(verify --lines N, verify --claim ID)")
    lines.append(f"verify: {fp32}")
    return lines


def main() -> int:
    for line in checks_here():
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
