"""The population study's registration numbers (docs/record/population_study.md), computed before
any of its runs exists and committed with the registration as ``data/population/registration.json``.

* **Power**: the registered nested bootstrap's spread of (a) and (b) (primary measure, CKA at the
  transferred layer) at the Imazu study's 21 distinct situations and at the population's 81, each
  resample drawing that many situations from the Imazu study's 21 and, within them, the seeds
  (``cases_bootstrap.spread``): the interval widths to expect if the generated situations vary as
  Imazu's do; and from them the chance of each registered verdict at the Imazu study's point
  estimates, and of the equivalence verdict on (b) if there is no depth-specific dependence.
* **Zero-shot returns**: the base network's greedy episode in each of the 81 situations (no run
  needed), computed in fp32 arithmetic on the bf16 base network's weights (this runs on any CPU;
  the study measures it again in bf16 on its own CPU kind), with Imazu's stored bf16 return
  (``data/imazu/similarity.json``) beside it.
* **The case files' SHA-256**, so that a test shows the study trains the files registered.

    python -m shipcolav.study.population_numbers [--check]

``--check`` recomputes and compares with the stored file (exit 1 on a difference), writing
nothing. ``replication/population_registration.py`` writes the document's section and figure from
the file.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

from scipy import stats

from shipcolav.analysis import cases_bootstrap
from shipcolav.analysis import imazu_similarity as imazu
from shipcolav.runs import atomic
from shipcolav.study import population

DIGITS = 6


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def zero_shot() -> dict[str, dict[str, object]]:
    """Situation -> the base network's greedy episode (fp32 arithmetic), with Imazu's stored
    bf16 one beside it."""
    from shipcolav.cases import case_files
    from shipcolav.study import cases_measures, probing

    net = probing.load_network(population.BASE)
    stored = json.loads((imazu.ROOT / imazu.MEASURES_FILE).read_text(encoding="utf-8"))
    stored = stored.get("situations", stored)
    out: dict[str, dict[str, object]] = {}
    for name, text in zip(population.names(), population.case_arguments(), strict=True):
        episode = cases_measures.zero_shot(net, case_files.case_argument(text), "fp32")
        row: dict[str, object] = {"set": "imazu" if name in population.IMAZU else "generated",
                                  "outcome": episode["outcome"],
                                  "return": round(float(episode["return"]), DIGITS)}
        if name in stored:
            row["stored_bf16_return"] = round(float(stored[name]["zero_shot"]["return"]), DIGITS)
        out[name] = row
    return out


def power() -> dict[str, object]:
    """The spread at 21 and 81 situations, and the chances of each verdict."""
    loaded = imazu.load_runs()
    sits = [s for s in imazu.situations(imazu.read_situations(), loaded)
            if s.case in population.IMAZU]
    point = cases_bootstrap.run(sits, reps=0).measures[cases_bootstrap.PRIMARY]
    n_total = len(population.names())
    out: dict[str, object] = {"imazu_21": {"a": round(point.a.value, DIGITS),
                                           "b": round(point.b.value, DIGITS)}}
    for n in (len(sits), n_total):
        sp = cases_bootstrap.spread(sits, n)
        sd_a, sd_b, half90_b = sp.sd["a"], sp.sd["b"], sp.width90["b"] / 2
        z = stats.norm.ppf(0.975)
        out[str(n)] = {
            "sd": {k: round(v, DIGITS) for k, v in sp.sd.items()},
            "width95": {k: round(v, DIGITS) for k, v in sp.width95.items()},
            "width90": {k: round(v, DIGITS) for k, v in sp.width90.items()},
            # Normal approximations at the Imazu study's point estimates (21 distinct situations).
            "p_a_supported": round(float(stats.norm.cdf(point.a.value / sd_a - z)), DIGITS),
            "p_b_contradicted": round(float(stats.norm.cdf(-point.b.value / sd_b - z)), DIGITS),
            "p_b_equivalent_if_zero": round(max(0.0, float(
                2 * stats.norm.cdf((population.EQUIVALENCE_BOUND - half90_b) / sd_b) - 1)), DIGITS),
        }
    out["reps"], out["seed"] = cases_bootstrap.REPS, cases_bootstrap.SEED
    return out


def registration() -> dict[str, object]:
    files = population.generated_files()
    return {
        "what": "the population study's registration numbers (replication/"
                "population_registration.py; docs/record/population_study.md)",
        "generator": {"seed": population.GENERATOR_SEED, "n": population.GENERATED,
                      "command": "python -m shipcolav cases generate --n "
                                 f"{population.GENERATED} --seed {population.GENERATOR_SEED} "
                                 "--out data/population/cases"},
        "situations": list(population.names()),
        "case_files_sha256": {p.stem: _sha256(p) for p in files},
        "power": power(),
        "zero_shot": zero_shot(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="recompute and compare with data/population/registration.json")
    args = parser.parse_args(argv)
    reg = json.loads(json.dumps(registration()))
    if args.check:
        stored = json.loads(population.REGISTRATION.read_text(encoding="utf-8"))
        if stored != reg:
            diff = sorted(k for k in reg if reg[k] != stored.get(k))
            print(f"{population.REGISTRATION} differs from its recomputation in {diff}",
                  file=sys.stderr)
            return 1
        print(f"{population.REGISTRATION}: recomputed, the same")
        return 0
    atomic.write_json(population.REGISTRATION, reg)
    print(f"wrote {population.REGISTRATION}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
