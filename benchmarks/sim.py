"""Simulator speed: decisions and simulation steps per second under a random policy, against the
same Eq. 6-10 dynamics stepped with ``scipy.integrate.solve_ivp`` as the reference.

A decision is a whole ``env.step``: the action simulated to completion plus one 84 x 84 render.
Target: at most 1 ms per decision, so the learner, not the simulator, sets the
pace. Run: ``python -m benchmarks.sim [--quick]``.
"""

from __future__ import annotations

import math
import statistics
import time

from benchmarks.common import random_env_steps
from shipcolav.sim import config
from shipcolav.sim.cases import CASE_NAMES
from shipcolav.sim.dynamics import BASE_SHIP, nomoto_rhs, rudder_command

REPEATS = 5
QUICK = {"repeats": 3, "decisions": 100, "ivp_steps": 100}  # --quick: about a second in all


def random_policy_rate(case: str, decisions: int = 400, seed: int = 0) -> dict[str, float]:
    """Decisions/s and simulation steps/s of ``case`` under a uniform random policy."""
    wall, steps = random_env_steps(case, decisions, seed)
    return {"decisions_per_s": decisions / wall, "sim_steps_per_s": steps / wall,
            "ms_per_decision": 1e3 * wall / decisions, "sim_steps_per_decision": steps / decisions}


def solve_ivp_rate(steps: int = 300) -> float:
    """Simulation steps/s of the own ship's Eq. 6-10 under Eq. 11, one solve_ivp call per SIM_DT."""
    from scipy.integrate import solve_ivp

    commanded = math.radians(25.0)

    def rhs(_t: float, x: list[float]) -> list[float]:
        return nomoto_rhs(x, rudder_command(commanded - x[1], BASE_SHIP.rudder_gain), BASE_SHIP)

    x = [0.0, 0.0, 0.0, 0.0, config.SPEED]
    t0 = time.perf_counter()
    for _ in range(steps):
        x = solve_ivp(rhs, (0.0, config.SIM_DT), x, rtol=1e-6, atol=1e-9).y[:, -1].tolist()
    return steps / (time.perf_counter() - t0)


def frame_ms(draws: int = 200) -> float:
    """Milliseconds per 84 x 84 frame of the observation renderer, one target ship in view (was a
    timed test in paper_tests/sim/test_render.py; speed belongs here)."""
    from shipcolav.sim.render import Renderer

    renderer = Renderer(config.OBS_SIZE)
    state = ((0.0, 0.0, 0.0), [(-3 * config.NM, 3 * config.NM, 4.7)], (6 * config.NM, 0.0))
    renderer.draw(*state)  # the first draw initialises pygame
    t0 = time.perf_counter()
    for _ in range(draws):
        renderer.draw(*state)
    wall = time.perf_counter() - t0
    renderer.close()
    return 1e3 * wall / draws


def run(quick: bool = False) -> list[dict[str, object]]:
    """Every simulator figure as rows (name, value, unit, target, met), medians over REPEATS
    (over QUICK's smaller sizes with ``quick``)."""
    repeats = QUICK["repeats"] if quick else REPEATS
    decisions = QUICK["decisions"] if quick else 400
    ivp_steps = QUICK["ivp_steps"] if quick else 300
    rows: list[dict[str, object]] = []
    per_case = {c: [random_policy_rate(c, decisions, seed=s) for s in range(repeats)]
                for c in CASE_NAMES}
    ref = statistics.median(solve_ivp_rate(ivp_steps) for _ in range(repeats))
    for case, runs in per_case.items():
        ms = statistics.median(r["ms_per_decision"] for r in runs)
        sps = statistics.median(r["sim_steps_per_s"] for r in runs)
        rows.append({"name": f"sim/{case}/ms_per_decision", "value": ms, "unit": "ms",
                     "target": "<= 1", "met": ms <= 1.0})
        rows.append({"name": f"sim/{case}/sim_steps_per_s", "value": sps, "unit": "1/s",
                     "target": "", "met": None})
        rows.append({"name": f"sim/{case}/speedup_vs_solve_ivp", "value": sps / ref, "unit": "x",
                     "target": "", "met": None})
    rows.append({"name": "sim/solve_ivp/sim_steps_per_s", "value": ref, "unit": "1/s",
                 "target": "reference", "met": None})
    frame = statistics.median(frame_ms(50 if quick else 200) for _ in range(repeats))
    rows.append({"name": "sim/render/ms_per_frame", "value": frame, "unit": "ms",
                 "target": "<= 0.5", "met": frame <= 0.5,
                 "note": "84 x 84 observation, one target ship; small beside a training step"})
    return rows


if __name__ == "__main__":
    import sys

    for row in run(quick="--quick" in sys.argv[1:]):
        print(f"{row['name']:<40} {row['value']:>12.3f} {row['unit']:<4} {row['target']}")
