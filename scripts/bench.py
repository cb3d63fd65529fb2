"""Closed-loop cost over bare physics for one `transfer` episode (a benchmark, not a test).

Both are measured in this process, alternating, best of N repeats each, so machine noise hits
both alike: the ratio is what to compare across machines, never the absolute times.

    python scripts/bench.py [--repeats 5] [--task transfer] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import mujoco

import controllers
from twin import crane, runner
from twin.config import preset


def bare_physics_seconds(task: str, steps: int, seed: int) -> float:
    """Wall time of ``steps`` mj_step calls on the same model, holding the load (no Python loop
    work besides the call itself)."""
    env = crane.load(task, preset("paper"), seed)
    env.reset()
    m, d = env.physics.model.ptr, env.physics.data.ptr
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return time.perf_counter() - start


def closed_loop_seconds(task: str, seed: int, workdir: Path, i: int) -> tuple[float, int, float]:
    log = workdir / f"bench_{i}.mcap"
    start = time.perf_counter()
    result = runner.run_episode(task, controllers.make("pid"), preset("paper"), seed, log)
    wall = time.perf_counter() - start
    log.unlink()
    return wall, result.steps, result.sim_time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="transfer")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    cfg = preset("paper")
    substeps = cfg.sim.substeps
    loop, bare = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            wall, steps, sim_time = closed_loop_seconds(args.task, 0, Path(tmp), i)
            loop.append(wall)
            bare.append(bare_physics_seconds(args.task, steps * substeps, 0))
    result = {
        "task": args.task,
        "control_steps": steps,
        "physics_steps": steps * substeps,
        "sim_time_s": round(sim_time, 3),
        "closed_loop_s_best": round(min(loop), 4),
        "bare_mj_step_s_best": round(min(bare), 4),
        "ratio_closed_loop_over_bare": round(min(loop) / min(bare), 2),
        "real_time_factor_closed_loop": round(sim_time / min(loop), 1),
        "repeats": args.repeats,
        "note": "closed loop = controller + dm_control task + MCAP logging",
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result.items():
            print(f"{k:32s} {v}")


if __name__ == "__main__":
    main()
