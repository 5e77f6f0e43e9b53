"""run_all.sh regenerates everything generated: every replication script runs in it, claims.py
before the scripts that read what it writes."""
from __future__ import annotations

import re

from shipcolav import paths

RUN_ALL = paths.REPO_ROOT / "run_all.sh"


def _called() -> list[str]:
    """The replication scripts run_all.sh runs, in order (from its `for name in ...` loops)."""
    text = RUN_ALL.read_text(encoding="utf-8").replace("\\\n", " ")
    order: list[str] = []
    loop = r"for name in ([^;]+); do\s*\n[^\n]*\n\s*\"\$PY\" \"replication/\$name\.py\""
    for names in re.findall(loop, text):
        order += names.split()
    return order


def test_every_replication_script_runs_in_run_all():
    scripts = sorted(p.stem for p in (paths.REPO_ROOT / "replication").glob("*.py")
                     if not p.name.startswith("_"))  # _prose.py: a helper the scripts import
    called = _called()
    assert called, "no replication loop found in run_all.sh"
    assert sorted(set(called)) == scripts, (
        f"left out of run_all.sh: {sorted(set(scripts) - set(called))}; "
        f"named but absent: {sorted(set(called) - set(scripts))}")
    assert len(called) == len(set(called)), "a script runs twice"


def test_the_claims_report_comes_before_what_reads_it():
    called = _called()
    for later in ("forest", "similarity", "summary", "power", "template_settled"):
        assert called.index("claims") < called.index(later), later
