"""From a yard and two slots to a collision-free path of knots (Sec. 3), and its timed reference.

The carried container leaves the top of its source stack straight up, travels the lattice, and
comes straight down onto the destination stack. The straight up/down legs are checked against
every other stack; the container's own stack below it is the one thing it may touch (it sits on
it at the first and last instant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers.trajectory import Trapezoid
from planner.cspace import CSpace, build, grown_boxes
from planner.search import DEFAULT_WEIGHTS, SearchResult, astar, best_first
from planner.yard import Yard, YardError

ALGORITHMS = ("best-first", "astar")


@dataclass
class Plan:
    knots: list[list[float]]
    algorithm: str
    nodes_expanded: int
    yard: Yard  # the yard while the container is carried (source stack one lower)
    source: tuple[int, int, int]
    destination: tuple[int, int, int]
    weights: tuple[float, float, float] | None = None
    sections: list[str] = field(default_factory=list)

    @property
    def length_m(self) -> float:
        k = np.asarray(self.knots)
        return float(np.sum(np.linalg.norm(np.diff(k, axis=0), axis=1)))

    def as_json(self) -> dict[str, Any]:
        return {
            "knots": [[round(v, 6) for v in k] for k in self.knots],
            "sections": self.sections,
            "length_m": round(self.length_m, 6),
            "nodes_expanded": self.nodes_expanded,
            "algorithm": self.algorithm,
            "weights": list(self.weights) if self.weights else None,
            "container": list(self.yard.container),
            "clearance_m": self.yard.clearance,
            "obstacles": [[round(v, 6) for v in b] for b in self.yard.stack_boxes()],
            "from": list(self.source),
            "to": list(self.destination),
        }


def _column_entry(space: CSpace, point: np.ndarray, others: CSpace, what: str) -> tuple[int, int, int]:
    """Lowest free lattice node straight above a slot position, reached by a clear vertical leg."""
    i = int(np.argmin(np.abs(space.xs - point[0])))
    j = int(np.argmin(np.abs(space.ys - point[1])))
    for k in np.flatnonzero(space.zs > point[2] + 1e-9):
        if not space.free[i, j, k]:
            continue
        top = space.point((i, j, int(k)))
        if others.segments_clear(point[None], top[None])[0]:
            return (i, j, int(k))
        break
    raise YardError(f"{what}: no clear way straight up from the slot; the gap to a neighbouring "
                    "stack is narrower than the container plus clearance")


def _others(space: CSpace, yard: Yard, slot: tuple[int, int]) -> CSpace:
    """The C-space without the stack of ``slot`` (the one the container sits on)."""
    x, y = yard.slot_xy(*slot)
    centre = lambda b: ((b[0] + b[3]) / 2, (b[1] + b[4]) / 2)  # grown boxes keep their centre
    keep = [b for b in space.boxes if math.dist(centre(b), (x, y)) > 1e-6]
    return CSpace(space.xs, space.ys, space.zs, np.array(keep).reshape(-1, 6), space.free)


def _simplify(knots: list[np.ndarray]) -> list[np.ndarray]:
    """Drop knots in the middle of straight runs."""
    out = [knots[0]]
    for a, b in zip(knots[1:-1], knots[2:]):
        u, v = a - out[-1], b - a
        if np.linalg.norm(np.cross(u, v)) > 1e-9 * max(1.0, np.linalg.norm(u) * np.linalg.norm(v)) \
                or float(u @ v) < 0:
            out.append(a)
    out.append(knots[-1])
    return out


def shortcut(space: CSpace, points: list[np.ndarray]) -> list[np.ndarray]:
    """String-pull a lattice path: from each kept knot jump to the farthest later knot the
    straight segment to which is clear in the C-space (exact slab test). A greedy search hops
    over stacks one by one; this turns the hops into single climbs and descents. Ground-standing
    stacks keep the axis-separated legs of each new combined segment clear as well (above a
    free point everything is free)."""
    pts = np.asarray(points, dtype=float)
    out, i = [pts[0]], 0
    while i < len(pts) - 1:
        later = pts[i + 1:]
        clear = space.segments_clear(np.repeat(pts[i][None], len(later), axis=0), later)
        clear[0] = True  # the lattice edge itself is clear by construction
        i = i + 1 + int(np.flatnonzero(clear)[-1])
        out.append(pts[i])
    return out


def section_names(knots: np.ndarray) -> list[str]:
    """Fig. 2's label of each segment: AB hoist up, BC combined up, CD traverse, DE combined
    down, EF lower."""
    names = []
    for a, b in zip(knots[:-1], knots[1:]):
        dz = b[2] - a[2]
        flat = math.hypot(b[0] - a[0], b[1] - a[1])
        if flat < 1e-9:
            names.append("AB" if dz > 0 else "EF")
        elif abs(dz) < 1e-9:
            names.append("CD")
        else:
            names.append("BC" if dz > 0 else "DE")
    return names


def plan_move(yard: Yard, source: tuple, destination: tuple, algorithm: str = "best-first",
              weights: tuple[float, float, float] = DEFAULT_WEIGHTS,
              lift_margin: float = 0.0) -> Plan:
    """Plan the move of the top container of ``source`` onto ``destination``.

    ``source``/``destination`` are (bay, row) or (bay, row, tier); a given tier must be the top
    container / the next free tier. Raises :class:`YardError` naming the slot on bad input.
    """
    if algorithm not in ALGORITHMS:
        raise YardError(f"--algorithm: '{algorithm}' is not one of {', '.join(ALGORITHMS)}")
    sb, sr, *st = source
    db, dr, *dt = destination
    src_tier = yard.pick_tier(sb, sr, st[0] if st else None)
    if (sb, sr) == (db, dr):
        raise YardError(f"destination slot {db},{dr}: is the source slot")
    tiers = yard.tiers.copy()
    tiers[sb, sr] -= 1
    carried = yard.with_tiers(tiers)
    dst_tier = carried.place_tier(db, dr, dt[0] if dt else None)
    space = build(carried, lift_margin)
    start = np.array(carried.slot_centre(sb, sr, src_tier))
    goal = np.array(carried.slot_centre(db, dr, dst_tier))
    from_others, to_others = _others(space, carried, (sb, sr)), _others(space, carried, (db, dr))
    for what, p, others in (("source", start, from_others), ("destination", goal, to_others)):
        if others.inside(p[None])[0]:
            raise YardError(f"{what} slot: the container plus clearance {yard.clearance} m does "
                            "not fit between the neighbouring stacks")
    s = _column_entry(space, start, from_others, f"source slot {sb},{sr}")
    g = _column_entry(space, goal, to_others, f"destination slot {db},{dr}")
    result: SearchResult = best_first(space, s, g, weights) if algorithm == "best-first" \
        else astar(space, s, g)
    if not result.found:
        raise YardError(f"destination slot {db},{dr}: unreachable from {sb},{sr} at the crane's "
                        "hoist height; raise reach.z_max or clear a way")
    # both algorithms are string-pulled alike, so their comparison stays like for like
    lattice = shortcut(space, [space.point(n) for n in result.nodes])
    knots = _simplify([start] + lattice + [goal])
    return Plan([k.tolist() for k in knots], algorithm, result.expanded, carried,
                (sb, sr, src_tier), (db, dr, dst_tier),
                tuple(weights) if algorithm == "best-first" else None,
                section_names(np.array(knots)))


class TimedPath:
    """The knots as a rest-to-rest reference: each segment is a straight-line trapezoid in arc
    length under the travel/traverse (v_max, a_max) and hoist (hoist_v_max, hoist_a_max) limits,
    stopping at every knot, so the container follows the collision-free polyline exactly."""

    def __init__(self, knots, v_max: float, a_max: float, hoist_v_max: float,
                 hoist_a_max: float, t0: float = 0.0):
        self.knots = np.asarray(knots, dtype=float)
        self.legs: list = []  # (start time, start point, unit direction, profile in arc length)
        t = t0
        for a, b in zip(self.knots[:-1], self.knots[1:]):
            d = b - a
            length = float(np.linalg.norm(d))
            u = d / length
            flat, vert = math.hypot(u[0], u[1]), abs(u[2])
            v = min(v_max / flat if flat else math.inf, hoist_v_max / vert if vert else math.inf)
            acc = min(a_max / flat if flat else math.inf, hoist_a_max / vert if vert else math.inf)
            prof = Trapezoid(0.0, length, v, acc, t)
            self.legs.append((t, a, u, prof))
            t += prof.duration
        self.duration = t - t0
        self.t0 = t0

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of the container centre at time t."""
        for t_start, a, u, prof in reversed(self.legs):
            if t >= t_start:
                s, sd, sdd = prof.sample(t)
                return a + s * u, sd * u, sdd * u
        return self.knots[0].copy(), np.zeros(3), np.zeros(3)

    def breakpoints(self) -> list[float]:
        return sorted(b for _, _, _, prof in self.legs for b in prof.breakpoints())


def clearance_along(path: TimedPath, yard: Yard, source: tuple, destination: tuple,
                    dt: float = 0.01, lift_margin: float = 0.0) -> float:
    """Smallest gap [m] between the carried container and any stack over the whole motion.

    The stacks under the source and destination slots are left out: the container sits on them
    at the first and last instant. ``lift_margin`` deepens the container's bottom (tilt). The gap between two axis-aligned boxes is their largest
    per-axis separation (negative: they overlap).
    """
    sx, sy, sz = yard.container
    own = [yard.slot_xy(*s[:2]) for s in (source, destination)]
    stacks = [b for b in yard.stack_boxes()
              if all(math.dist(((b[0] + b[3]) / 2, (b[1] + b[4]) / 2), xy) > 1e-6 for xy in own)]
    if not stacks:
        return math.inf
    boxes = np.array(stacks)
    times = np.arange(path.t0, path.t0 + path.duration + dt, dt)
    pts = np.array([path.sample(t)[0] for t in times])
    half = np.array([sx, sy, sz]) / 2
    lo, hi = pts - half - [0, 0, lift_margin], pts + half
    gaps = np.maximum.reduce([boxes[None, :, 0] - hi[:, None, 0], lo[:, None, 0] - boxes[None, :, 3],
                              boxes[None, :, 1] - hi[:, None, 1], lo[:, None, 1] - boxes[None, :, 4],
                              boxes[None, :, 2] - hi[:, None, 2], lo[:, None, 2] - boxes[None, :, 5]])
    return float(gaps.min())


__all__ = ["Plan", "TimedPath", "plan_move", "clearance_along", "grown_boxes", "ALGORITHMS"]
