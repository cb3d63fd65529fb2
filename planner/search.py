"""Path search on the configuration-space lattice: best-first (Eqs. 13-19), A*, and BFS.

Best-first expands the open node of least F = a1 d1 + a2 d2 + a3 d3 (Eq. 13):

* d1 -- straight-line distance from the node to the goal [m] (approachability);
* d2 -- distance of the node from the straight line through start and goal [m]
  (Eqs. 14-16, here in 3-D: the path should not stray from that line);
* d3 -- the angle [rad] between the edge that reached the node and the edge before it,
  Eqs. 17-19's cos d3 of two lines through the parent (a change of direction costs).

A* uses the path length so far plus the straight-line distance to the goal (admissible for
straight edges), so its path is the shortest on the lattice; BFS answers only "is there one".
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from planner.cspace import CSpace

#: Best-first weights a1, a2, a3. A grid over a2 in {0, 0.3, 1}, a3 in {0 .. 3} on 10 moves in the
#: example yards found none within 10 % of A*'s path length: the best, these, reach 19 % on long
#: moves of the 40 ft block, where greedy search hops over stacks instead of rising once.
DEFAULT_WEIGHTS = (1.0, 0.3, 0.05)
_OFFSETS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)])


@dataclass
class SearchResult:
    nodes: list[tuple[int, int, int]]
    expanded: int
    algorithm: str

    @property
    def found(self) -> bool:
        return bool(self.nodes)


def _neighbours(space: CSpace, node: tuple[int, int, int]) -> list[tuple[int, int, int]]:
    shape = np.array(space.free.shape)
    cand = np.array(node) + _OFFSETS
    ok = np.all((cand >= 0) & (cand < shape), axis=1)
    cand = cand[ok]
    cand = cand[space.free[cand[:, 0], cand[:, 1], cand[:, 2]]]
    if len(cand) == 0:
        return []
    a = np.repeat(space.point(node)[None], len(cand), axis=0)
    b = np.stack([space.xs[cand[:, 0]], space.ys[cand[:, 1]], space.zs[cand[:, 2]]], axis=1)
    lo, hi = np.minimum(a, b).min(axis=0), np.maximum(a, b).max(axis=0)
    clear = space.near(lo, hi).segments_clear(a, b)
    return [tuple(int(v) for v in c) for c in cand[clear]]


def _line_distance(p, a, b) -> float:
    """Distance of point p from the line through a and b (plain floats: it runs per node)."""
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ap = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    n = ab[0] ** 2 + ab[1] ** 2 + ab[2] ** 2
    if n == 0:
        return math.hypot(*ap)
    s = (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / n
    return math.hypot(ap[0] - s * ab[0], ap[1] - s * ab[1], ap[2] - s * ab[2])


def _angle(u, v) -> float:
    """Angle between directions u and v (Eq. 19)."""
    nu, nv = math.hypot(*u), math.hypot(*v)
    if nu == 0 or nv == 0:
        return 0.0
    dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    return math.acos(max(-1.0, min(1.0, dot / (nu * nv))))


def _walk_back(parent: dict, node) -> list:
    path = [node]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    return path[::-1]


def best_first(space: CSpace, start: tuple[int, int, int], goal: tuple[int, int, int],
               weights: tuple[float, float, float] = DEFAULT_WEIGHTS) -> SearchResult:
    """Greedy best-first search on F of Eq. 13."""
    a1, a2, a3 = weights
    ps, pg = space.point(start).tolist(), space.point(goal).tolist()
    parent = {start: None}
    counter = itertools.count()
    open_heap = [(0.0, next(counter), start)]
    expanded = 0
    while open_heap:
        _, _, node = heapq.heappop(open_heap)
        expanded += 1
        if node == goal:
            return SearchResult(_walk_back(parent, node), expanded, "best-first")
        p = space.point(node).tolist()
        before = parent[node]
        prev = space.point(before).tolist() if before is not None else None
        incoming = [p[i] - prev[i] for i in range(3)] if prev else [pg[i] - p[i] for i in range(3)]
        for nb in _neighbours(space, node):
            if nb in parent:
                continue
            parent[nb] = node
            q = (space.xs[nb[0]], space.ys[nb[1]], space.zs[nb[2]])
            f = (a1 * math.dist(pg, q) + a2 * _line_distance(q, ps, pg)
                 + a3 * _angle(incoming, [q[i] - p[i] for i in range(3)]))
            heapq.heappush(open_heap, (f, next(counter), nb))
    return SearchResult([], expanded, "best-first")


def astar(space: CSpace, start: tuple[int, int, int], goal: tuple[int, int, int]) -> SearchResult:
    """A* with edge length as cost and the straight-line distance as heuristic."""
    pg = space.point(goal)
    g = {start: 0.0}
    parent = {start: None}
    counter = itertools.count()
    open_heap = [(float(np.linalg.norm(space.point(start) - pg)), next(counter), start)]
    closed = set()
    expanded = 0
    while open_heap:
        _, _, node = heapq.heappop(open_heap)
        if node in closed:
            continue
        closed.add(node)
        expanded += 1
        if node == goal:
            return SearchResult(_walk_back(parent, node), expanded, "astar")
        p = space.point(node)
        for nb in _neighbours(space, node):
            if nb in closed:
                continue
            q = space.point(nb)
            cost = g[node] + float(np.linalg.norm(q - p))
            if cost < g.get(nb, math.inf) - 1e-12:
                g[nb] = cost
                parent[nb] = node
                heapq.heappush(open_heap, (cost + float(np.linalg.norm(pg - q)), next(counter), nb))
    return SearchResult([], expanded, "astar")


def reachable(space: CSpace, start: tuple[int, int, int], goal: tuple[int, int, int]) -> bool:
    """Breadth-first search: is the goal connected to the start at all?"""
    seen = {start}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        if node == goal:
            return True
        for nb in _neighbours(space, node):
            if nb not in seen:
                seen.add(nb)
                queue.append(nb)
    return False
