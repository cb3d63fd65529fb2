"""Planning time across the realistic 40 ft block (a benchmark, not a test).

    python scripts/bench_plan.py [--repeats 5]

Best of N for each algorithm, the same move, in one process; prints ms, path length and nodes
expanded, and the best-first / A* ratios.
"""

from __future__ import annotations

import argparse
import json
import time

from planner.plan import plan_move
from planner.yard import load_yard
from twin.model import MODELS_DIR

MOVES = [((2, 0), (29, 5)), ((0, 1), (27, 4)), ((10, 3), (12, 3))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    yard = load_yard(MODELS_DIR / "yards" / "block-40ft.toml")
    rows = []
    for src, dst in MOVES:
        row = {"from": src, "to": dst}
        for alg in ("best-first", "astar"):
            best = float("inf")
            for _ in range(args.repeats):
                t = time.perf_counter()
                plan = plan_move(yard, src, dst, alg)
                best = min(best, time.perf_counter() - t)
            row[alg] = {"ms": round(best * 1000, 1), "length_m": round(plan.length_m, 2),
                        "nodes_expanded": plan.nodes_expanded}
        row["length_ratio"] = round(row["best-first"]["length_m"] / row["astar"]["length_m"], 3)
        row["expanded_ratio"] = round(row["best-first"]["nodes_expanded"] / row["astar"]["nodes_expanded"], 3)
        rows.append(row)
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
