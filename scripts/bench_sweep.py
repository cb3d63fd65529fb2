"""Sweep throughput and scaling (issue 6), all measured in one run on this machine.

    python scripts/bench_sweep.py [--episodes 300] [--duration 10] [--memory-episodes 2000]

Prints and writes JSON (bench_sweep.json): per-episode cost alone (in-process, warm twin),
episodes/s for the local pool with 1 and 2 workers and for Ray with 2 CPUs (each including its
start-up, as a user sees it), the scaling efficiency rate(2)/(2 rate(1)), the per-episode cost
in the 1-worker sweep over the cost alone, and a worker's resident memory over a long run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from twin.sweep import SweepSpec, run_sweep, run_task
from twin.sweep_backends import local, ray_tasks


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def timed_sweep(backend, spec: SweepSpec, **kw) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run_sweep(Path(d) / "s", spec, backend, progress=False, **kw)
        return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--controller", default="lqr")
    ap.add_argument("--memory-episodes", type=int, default=2000)
    ap.add_argument("--skip-ray", action="store_true")
    ap.add_argument("-o", "--output", type=Path, default=Path("bench_sweep.json"))
    args = ap.parse_args(argv)
    spec = SweepSpec((args.controller,), args.episodes, 0, args.duration)
    tasks = spec.tasks()
    run_task(tasks[0])  # build the twin: "alone" means a warm process, as a CLI run after import
    t0 = time.perf_counter()
    for task in tasks[:20]:
        run_task(task)
    alone = (time.perf_counter() - t0) / 20
    first20 = SweepSpec(spec.controllers, 20, 0, args.duration)
    sweep20 = timed_sweep(local, first20, workers=1) / 20
    out = {"episodes": args.episodes, "duration_s": args.duration, "controller": args.controller,
           "alone_s_per_episode": alone, "cores": os.cpu_count()}
    print(f"alone: {alone * 1e3:.1f} ms/episode; the same 20 in a 1-worker sweep: "
          f"{sweep20 * 1e3:.1f} ms/episode ({sweep20 / alone:.2f}x, start-up included)",
          flush=True)
    out["sweep_over_alone_20"] = sweep20 / alone
    for workers in (1, 2):
        wall = timed_sweep(local, spec, workers=workers)
        out[f"local_{workers}_eps_per_s"] = args.episodes / wall
        print(f"local {workers} worker(s): {args.episodes / wall:.2f} episodes/s", flush=True)
    out["sweep_over_alone"] = (1 / out["local_1_eps_per_s"]) / alone
    out["scaling_efficiency_2"] = out["local_2_eps_per_s"] / (2 * out["local_1_eps_per_s"])
    print(f"per-episode cost in the 1-worker sweep / alone: {out['sweep_over_alone']:.2f}x; "
          f"scaling efficiency on 2 workers: {out['scaling_efficiency_2']:.2f}", flush=True)
    if not args.skip_ray:
        wall = timed_sweep(ray_tasks, spec, workers=2)
        out["ray_2_eps_per_s"] = args.episodes / wall
        print(f"ray, 2 CPUs: {args.episodes / wall:.2f} episodes/s (Ray start-up included)",
              flush=True)
    if args.memory_episodes:
        long = SweepSpec(spec.controllers, args.memory_episodes, 1, min(args.duration, 5.0))
        marks = {}
        for i, task in enumerate(long.tasks(), 1):
            run_task(task)
            if i in (100, args.memory_episodes // 2, args.memory_episodes):
                marks[i] = rss_mb()
                print(f"  worker RSS after {i} episodes: {marks[i]:.1f} MB", file=sys.stderr,
                      flush=True)
        out["rss_mb"] = marks
        out["rss_growth"] = marks[args.memory_episodes] / marks[100] - 1
        print(f"RSS over {args.memory_episodes} episodes: {marks[100]:.1f} -> "
              f"{marks[args.memory_episodes]:.1f} MB ({out['rss_growth']:+.1%})", flush=True)
    args.output.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
