"""Sweep throughput and scaling (issue 6), all measured in one run on this machine.

    python scripts/bench_sweep.py [--episodes 300] [--duration 10] [--memory-episodes 2000]

Prints and writes JSON (bench_sweep.json): per-episode cost alone (in-process, warm twin),
episodes/s for the local pool with 1 and 2 workers (alternating, median of --repeats) and for
Ray with 2 CPUs (each including its start-up, as a user sees it), the scaling efficiency
rate(2)/(2 rate(1)) beside what two bare processes get side by side on this shared machine,
the per-episode cost in the 1-worker sweep over the cost alone, and the resident memory of the
worker's code path (run_task in this process) over a long run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from twin.sweep import SweepSpec, run_sweep, run_task
from twin.sweep_backends import local, ray_tasks


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


CEILING = """
import sys, time
from twin.sweep import SweepSpec, run_task
tasks = SweepSpec(("{c}",), {n}, 0, {d}).tasks()
run_task(tasks[0])
t0 = time.perf_counter()
for task in tasks:
    run_task(task)
print((time.perf_counter() - t0) / len(tasks))
"""


def machine_ceiling(controller: str, n: int, duration: float) -> float:
    """Per-episode time of one bare process alone over that of two running side by side: what
    two cores give two independent processes on this machine, with no pool at all."""
    code = CEILING.format(c=controller, n=n, d=duration)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}

    def run(k):
        procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                                  text=True, env=env) for _ in range(k)]
        return [float(p.communicate()[0]) for p in procs]

    alone = run(1)[0]
    pair = run(2)
    return alone / max(pair)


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
    ap.add_argument("--repeats", type=int, default=3,
                    help="1- and 2-worker sweeps alternate this often; the median is reported")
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
    rates = {1: [], 2: []}
    for rep in range(args.repeats):  # alternate, so drifting machine load hits both alike
        for workers in (1, 2):
            wall = timed_sweep(local, spec, workers=workers)
            rates[workers].append(args.episodes / wall)
            print(f"  run {rep + 1}: local {workers} worker(s) {rates[workers][-1]:.2f} "
                  "episodes/s", file=sys.stderr, flush=True)
    effs = [r2 / (2 * r1) for r1, r2 in zip(rates[1], rates[2])]
    for workers in (1, 2):
        out[f"local_{workers}_eps_per_s"] = float(np.median(rates[workers]))
        print(f"local {workers} worker(s): {out[f'local_{workers}_eps_per_s']:.2f} episodes/s "
              f"(median of {args.repeats})", flush=True)
    out["sweep_over_alone"] = (1 / out["local_1_eps_per_s"]) / alone
    out["scaling_efficiency_2"] = float(np.median(effs))
    out["scaling_efficiency_2_runs"] = effs
    out["machine_ceiling_2"] = machine_ceiling(args.controller, 40, args.duration)
    print(f"per-episode cost in the 1-worker sweep / alone: {out['sweep_over_alone']:.2f}x; "
          f"scaling efficiency on 2 workers: {out['scaling_efficiency_2']:.2f} (runs: "
          f"{', '.join(f'{e:.2f}' for e in effs)}); two bare processes side by side, no pool: "
          f"{out['machine_ceiling_2']:.2f}", flush=True)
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
