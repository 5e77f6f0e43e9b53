"""What the benchmarks share: the row format, the learner's state built as ``dqn.train`` builds it,
replay filled with real frames, and a clock on the gradient steps of a real training run.

A row is ``{"name", "value", "unit", "target", "met"}`` (``benchmarks.sim`` set the format), plus
an optional ``"note"``. ``value`` is a number, or a string where there is no number ("not
installed"); ``met`` is True/False against ``target``, or None where there is no target.
"""

from __future__ import annotations

import contextlib
import copy
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def row(name: str, value: Any, unit: str = "", target: str = "", met: bool | None = None,
        note: str = "") -> dict[str, Any]:
    """One benchmark figure in the suite's row format."""
    out: dict[str, Any] = {"name": name, "value": value, "unit": unit, "target": target,
                           "met": met}
    if note:
        out["note"] = note
    return out


def median(values: list[float]) -> float:
    return float(statistics.median(values))


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a benchmark subprocess: this one's, plus the source tree on the path,
    no display, one OpenMP thread, and ``extra``."""
    env = dict(os.environ)
    paths = [str(REPO / "src"), str(REPO)]
    if env.get("PYTHONPATH"):
        paths.append(env["PYTHONPATH"])
    env.update(PYTHONPATH=os.pathsep.join(paths), SDL_VIDEODRIVER="dummy", OMP_NUM_THREADS="1")
    env.update(extra)
    return env


def run_child(module: str, args: list[str], timeout: float = 300.0, **extra_env: str) -> str:
    """stdout of ``python -m module *args`` in a fresh interpreter; raises with its stderr."""
    proc = subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=REPO,
        env=child_env(**extra_env), timeout=timeout, check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{module} {' '.join(args)} failed: {proc.stderr.strip()[-800:]}")
    return proc.stdout


def random_env_steps(case: str, decisions: int, seed: int = 0) -> tuple[float, int]:
    """Wall seconds and simulation steps of ``decisions`` ``env.step`` calls in ``case`` under a
    uniform random policy over Table 1's actions (numpy ``default_rng(seed)``), from
    ``reset(seed=seed)`` and reset whenever an episode ends.

    One step (keep course) before the clock starts keeps pygame's first render out of the timing.
    The loop calls ``env.step`` bare, not through ``rollout.Episode``, whose bookkeeping (paths,
    reward terms) would be timed with the simulator.
    """
    from shipcolav.architecture import N_ACTIONS
    from shipcolav.sim.config import KEEP_COURSE_ACTION
    from shipcolav.sim.env import ShipEnv

    env, rng = ShipEnv(case), np.random.default_rng(seed)
    env.reset(seed=seed)
    env.step(KEEP_COURSE_ACTION)
    env.reset(seed=seed)
    steps = 0
    t0 = time.perf_counter()
    for _ in range(decisions):
        _, _, terminated, truncated, info = env.step(int(rng.integers(N_ACTIONS)))
        steps += info["sim_steps"]
        if terminated or truncated:
            env.reset()
    wall = time.perf_counter() - t0
    env.close()
    return wall, steps


@dataclass
class LearnerState:
    """The pieces ``dqn.train`` steps, built the same way (baseline network)."""

    q_network: Any
    target_network: Any
    optimizer: Any
    trainable: list[Any]
    cfg: Any


def learner_state(seed: int = 0, fused_adam: bool = True,
                  prepare: Callable[[Any], None] | None = None,
                  precision: str = "fp32") -> LearnerState:
    """Q-network, target network, Adam and config as ``dqn.train`` makes them for a baseline run
    in ``precision``; ``prepare(q_network)`` may change the network (e.g. its memory format)
    before the copy."""
    from shipcolav.agent import bf16, transfer
    from shipcolav.agent.dqn import make_optimizer
    from shipcolav.runs.run_config import DQNConfig

    cfg = DQNConfig(case="base", seed=seed, fused_adam=fused_adam, precision=precision)
    q_network = transfer.build_network("baseline", "0", None, None, seed)
    if precision == "bf16":  # laid out as dqn.train lays it out
        q_network = bf16.prepare_network(q_network)
    if prepare is not None:
        prepare(q_network)
    target_network = copy.deepcopy(q_network).requires_grad_(False)
    trainable = transfer.trainable_parameters(q_network)
    return LearnerState(q_network, target_network, make_optimizer(trainable, cfg), trainable, cfg)


def filled_replay(transitions: int, seed: int = 0, capacity: int | None = None) -> Any:
    """A ReplayBuffer holding ``transitions`` real base-case transitions of a random policy."""
    from shipcolav.agent.replay import ReplayBuffer
    from shipcolav.sim.env import ACTIONS, ShipEnv
    from shipcolav.sim.rollout import Episode

    rng = np.random.default_rng(seed)
    replay = ReplayBuffer(capacity or transitions, np.random.default_rng(seed + 1))
    env = ShipEnv("base")
    added, first = 0, True
    while added < transitions:
        for step in Episode(env, lambda _obs: int(rng.integers(len(ACTIONS))),
                            seed=seed if first else None):
            replay.add(step.obs, step.action, step.reward, step.next_obs, step.terminated)
            added += 1
            if added == transitions:
                break
        first = False
    env.close()
    return replay


def bare_step_ms(state: LearnerState, batches: list[Any], steps: int,
                 context: Callable[[], contextlib.AbstractContextManager[Any]] | None = None
                 ) -> float:
    """Mean milliseconds of ``steps`` gradient steps as ``dqn.train`` takes them in
    ``state.cfg``'s precision (``dqn.td_update``, which runs bf16's in bf16) on pre-sampled
    ``batches`` (cycled), inside ``context()`` when given."""
    from shipcolav.agent.dqn import td_update

    ctx = context() if context is not None else contextlib.nullcontext()
    with ctx:
        t0 = time.perf_counter()
        for i in range(steps):
            td_update(state.q_network, state.target_network, state.optimizer, state.trainable,
                      batches[i % len(batches)], state.cfg)
        return 1e3 * (time.perf_counter() - t0) / steps


class StepClock:
    """Times a real ``dqn.train``: wraps the gradient step ``train`` calls,
    ``shipcolav.agent.dqn.td_update`` (either precision), and keeps the start time of every
    gradient step.

    One training decision = the interval between two consecutive gradient steps of one run (one
    step per decision, train_frequency 1): the step, the action choice, the environment, replay,
    the occasional target sync. ``ms_per_decision`` averages those intervals (never one spanning
    two runs; the first WARM_STEPS of each run left out).
    """

    WARM_STEPS = 2
    """Gradient steps per run left out of the intervals: the first ones set up Adam's moments and
    oneDNN's kernels."""

    def __init__(self) -> None:
        self.intervals: list[float] = []
        self.steps = 0
        self._optimizer: Any = None
        self._last: float | None = None
        self._run_steps = 0

    @contextlib.contextmanager
    def installed(self) -> Iterator[StepClock]:
        import shipcolav.agent.dqn as dqn

        original = dqn.td_update

        def timed(q_network: Any, target_network: Any, optimizer: Any, *args: Any) -> float:
            now = time.perf_counter()
            if optimizer is not self._optimizer:
                self._optimizer, self._run_steps = optimizer, 0
            if self._run_steps > self.WARM_STEPS:
                self.intervals.append(now - self._last)
            self._last = now
            self._run_steps += 1
            self.steps += 1
            return original(q_network, target_network, optimizer, *args)

        dqn.td_update = timed
        try:
            yield self
        finally:
            dqn.td_update = original
            self._optimizer = None

    @property
    def ms_per_decision(self) -> float:
        if not self.intervals:
            raise RuntimeError("no two consecutive gradient steps were timed")
        return 1e3 * sum(self.intervals) / len(self.intervals)


def train_quietly(cfg: Any, out: Path) -> tuple[Path, float]:
    """``dqn.train(cfg, out)`` without a progress bar; (run directory, wall seconds of the call)."""
    from shipcolav.agent.dqn import train

    t0 = time.perf_counter()
    run = train(cfg, out, progress=False)
    return run, time.perf_counter() - t0


_warm = False


def warm_up() -> None:
    """One tiny ``dqn.train`` (discarded), once per process: a process's first training call pays
    about a second of one-off set-up (oneDNN kernels, pygame), which no figure should carry."""
    global _warm
    if _warm:
        return
    import tempfile

    from shipcolav.runs.run_config import DQNConfig

    with tempfile.TemporaryDirectory(prefix="bench-warm-") as tmp:
        train_quietly(DQNConfig(case="base", episodes=2, learning_starts=4), Path(tmp))
    _warm = True


def run_decisions(run: Path) -> int:
    """Decisions of a finished run (the sum of its curve's per-episode decisions)."""
    from shipcolav.runs import results

    return int(sum(results.load_run(run).curve["decisions"]))
