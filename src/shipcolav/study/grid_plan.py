"""What the study's grid runs (§3.3, §5): its profiles, its runs and each run's configuration.

A profile (``PROFILES``) says how much of the study to run: seeds per configuration, episodes per
run. Its runs (``RunSpec``, named as their directories are) are the base runs (the baseline in the
base case, one per seed; ``BASE_SEED``'s network is the base network every transfer starts from)
and, per target case, the ten configurations of ``architecture.CONFIGURATIONS`` for every seed.
``make_config`` gives each run its ``DQNConfig`` (``run_settings``: the profile's settings under
its reading). ``shipcolav.study.grid`` trains them; this module imports no torch, so tests and
tools can name a grid's runs and their hashes without training.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shipcolav import readings
from shipcolav.architecture import BASELINE_LEVEL, CONFIGURATIONS
from shipcolav.runs import results
from shipcolav.sim.cases import BASE_CASE, TARGET_CASES

BASE_SEED = 0  # the base network is the base run of this seed (chosen before any run, not best)


@dataclass(frozen=True)
class Profile:
    """How much of the study to run: seeds per configuration and episodes per run."""

    name: str
    seeds: int
    episodes: int
    base_episodes: int
    description: str
    learning_starts: int | None = None
    """Decisions before the first gradient step; None keeps ``DQNConfig``'s (the paper's 300). A
    profile whose runs are too short to reach 300 sets a smaller one, so that it still trains."""
    precision: str = "fp32"
    """``DQNConfig.precision`` of every run (``--precision``): fp32 is the reference; a bf16 grid
    is another set of runs, compared only with bf16 runs."""
    reading: str = "reference"
    """The reading of the paper the grid runs (``shipcolav.readings``): its DQN changes are
    set in every run's configuration (``run_settings``), its simulator changes reach the
    environment."""
    settings: tuple[tuple[str, Any], ...] = ()
    """(field, value) of ``DQNConfig`` set in every run over the profile's and the reading's
    (``grid --set``): a grid explored without registering a reading, into a scratch ``--out``."""


PROFILES: dict[str, Profile] = {
    "paper": Profile(
        "paper", seeds=10, episodes=400, base_episodes=400,
        description="the whole grid: 10 seeds x 10 configurations x 4 cases + 10 base runs",
    ),
    "quick": Profile(
        "quick", seeds=2, episodes=100, base_episodes=100,
        description="the same pipeline, 2 seeds and 100 episodes (~600 decisions, so about "
        "300 gradient steps after learning_starts): minutes",
    ),
    "smoke": Profile(
        "smoke", seeds=1, episodes=2, base_episodes=2, learning_starts=4,
        description="CI's end-to-end check: 1 seed, 2 episodes per run (about 10 decisions), "
        "learning from the 5th decision on so that every run takes gradient steps",
    ),
}


@dataclass(frozen=True, order=True)
class RunSpec:
    """One run of the grid, named as its directory is."""

    case: str
    method: str
    level: str
    seed: int

    @property
    def label(self) -> str:
        return results.run_label(self.case, self.method, self.level, self.seed)


def get_profile(name: str) -> Profile:
    """The profile called ``name``; a clear error naming it when there is none."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def base_runs(profile: Profile) -> list[RunSpec]:
    """The baseline in the base case, one run per seed: the base case must learn
    (docs/guide/decisions.md#findings-and-the-freeze)."""
    return [RunSpec(BASE_CASE, "baseline", BASELINE_LEVEL, seed) for seed in range(profile.seeds)]


def expected_runs(profile: Profile, cases: tuple[str, ...] = TARGET_CASES) -> list[RunSpec]:
    """Every transfer-study run of ``profile`` in ``cases``, in a fixed order."""
    return [RunSpec(case, method, level, seed) for case in cases
            for method, level in CONFIGURATIONS for seed in range(profile.seeds)]


def base_checkpoint(out: Path) -> Path:
    """Where the grid publishes its own base network: ``{out}/base/model.pt``."""
    return out / "base" / results.MODEL_FILE


def default_base(out: Path) -> Path:
    """The base network transfers start from: the committed data/base/model.pt when it exists
    (so quick and smoke profiles transfer from the paper's base network), else the grid's own."""
    from shipcolav import paths

    return paths.BASE_CHECKPOINT if paths.BASE_CHECKPOINT.exists() else base_checkpoint(out)


def run_settings(profile: Profile, case: str) -> dict[str, Any]:
    """The ``DQNConfig`` settings ``profile`` gives its runs in ``case``: their length, precision
    and learning_starts, with the settings of its reading over them (``Reading.apply``) and its
    own ``settings`` over both (kept, for ``DQNConfig`` to refuse one that is not the reading's,
    as ``train`` does)."""
    settings = {} if profile.learning_starts is None else {
        "learning_starts": profile.learning_starts}
    settings["precision"] = profile.precision  # every run of a grid in one arithmetic
    settings["episodes"] = profile.base_episodes if case == BASE_CASE else profile.episodes
    settings.update(profile.settings)
    return readings.apply(profile.reading, settings, keep=dict(profile.settings))


def profile_record(profile: Profile) -> dict[str, Any]:
    """``profile`` as grid.json records it: its fields, less ``settings`` when there are none (so
    a grid of the study's own records what it always did)."""
    record = dataclasses.asdict(profile)
    if not profile.settings:
        del record["settings"]
    return record


def make_config(spec: RunSpec, profile: Profile, base: Path) -> Any:
    """The DQNConfig of ``spec``; transfer runs start from the base network at ``base``."""
    from shipcolav.runs.run_config import DQNConfig

    settings = run_settings(profile, spec.case)
    if spec.case == BASE_CASE:
        return DQNConfig(case=BASE_CASE, seed=spec.seed, **settings)
    transfer_run = spec.method != "baseline"
    reading = readings.get_reading(profile.reading)
    if transfer_run and reading is not None and reading.base == "per-seed":
        base = per_seed_base(base.parent.parent, spec.seed)  # base is {out}/base/model.pt
    return DQNConfig(
        case=spec.case, method=spec.method, level=spec.level, seed=spec.seed,
        checkpoint=str(base) if transfer_run else None, **settings,
    )


def per_seed_base(out: Path, seed: int) -> Path:
    """The base network a ``per-seed`` reading's target seed ``seed`` transfers from: the grid's
    own base run of that seed."""
    return results.run_dir(out, BASE_CASE, "baseline", BASELINE_LEVEL, seed) / results.MODEL_FILE


# --- Seeds beyond a grid's own, of some of its lines (thirty seeds, docs/record/thirty_seeds.md) --


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"10-29"`` (inclusive) or ``"10,12,15"`` -> the seeds, sorted; a ValueError naming
    ``text`` otherwise."""
    try:
        if "-" in text:
            first, last = (int(part) for part in text.split("-"))
            seeds = tuple(range(first, last + 1))
        else:
            seeds = tuple(sorted({int(part) for part in text.split(",")}))
    except ValueError:
        raise ValueError(f"--seeds {text!r} is neither FIRST-LAST nor a comma list of seeds"
                         ) from None
    if not seeds or min(seeds) < 0:
        raise ValueError(f"--seeds {text!r} names no seed >= 0")
    return seeds


def parse_line(text: str) -> tuple[str, str, str]:
    """``"case1:finetune:3"`` -> (case, method, level), a target case and one of
    ``CONFIGURATIONS``; a ValueError naming ``text`` otherwise."""
    parts = tuple(text.split(":"))
    if len(parts) != 3 or parts[0] not in TARGET_CASES or parts[1:] not in CONFIGURATIONS:
        raise ValueError(f"--lines {text!r} is not CASE:METHOD:LEVEL with a target case "
                         f"({', '.join(TARGET_CASES)}) and a configuration of the grid, e.g. "
                         "case1:finetune:3 or case2:baseline:0")
    return parts  # type: ignore[return-value]


def extra_runs(lines: list[tuple[str, str, str]], seeds: tuple[int, ...]) -> list[RunSpec]:
    """The runs of ``seeds`` of every line of ``lines`` (each once), line by line."""
    return [RunSpec(case, method, level, seed)
            for case, method, level in dict.fromkeys(lines) for seed in seeds]
