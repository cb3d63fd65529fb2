"""Configuration space of the carried container (Sec. 3.2 steps 1-2) on a 3-D lattice.

Every stack is grown by half the carried container plus the clearance on each side (and on top),
so the container shrinks to its centre point: a point outside every grown box is a container
that touches nothing with the clearance to spare. The lattice has a node at every slot centre and
every mid-point between slots in x and y, and at every tier-centre height lifted by the
clearance in z, plus the crane's highest hoist position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.yard import Yard


@dataclass(frozen=True)
class CSpace:
    xs: np.ndarray
    ys: np.ndarray
    zs: np.ndarray
    boxes: np.ndarray  # (B, 6) grown obstacles [x0, y0, z0, x1, y1, z1]
    free: np.ndarray  # (nx, ny, nz) bool

    def point(self, node: tuple[int, int, int]) -> np.ndarray:
        i, j, k = node
        return np.array([self.xs[i], self.ys[j], self.zs[k]])

    def near(self, lo: np.ndarray, hi: np.ndarray) -> "CSpace":
        """The same space with only the boxes that overlap the region [lo, hi] (a fast pre-filter
        for segment tests inside that region)."""
        b = self.boxes
        keep = np.all(b[:, :3] <= hi, axis=1) & np.all(b[:, 3:] >= np.minimum(lo, hi), axis=1)
        return CSpace(self.xs, self.ys, self.zs, b[keep], self.free)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Which points (n, 3) lie strictly inside any grown box."""
        if len(self.boxes) == 0:
            return np.zeros(len(points), dtype=bool)
        p = points[:, None, :]
        b = self.boxes[None, :, :]
        return np.any(np.all((p > b[..., :3] + 1e-9) & (p < b[..., 3:] - 1e-9), axis=-1), axis=1)

    def segments_clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Which segments a[i] -> b[i] (n, 3) cross no grown box (exact slab test)."""
        if len(self.boxes) == 0:
            return np.ones(len(a), dtype=bool)
        d = (b - a)[:, None, :]
        lo, hi = self.boxes[None, :, :3], self.boxes[None, :, 3:]
        a3 = a[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - a3) / d
            t2 = (hi - a3) / d
        tmin = np.where(d == 0, np.where((a3 > lo) & (a3 < hi), -np.inf, np.inf), np.minimum(t1, t2))
        tmax = np.where(d == 0, np.where((a3 > lo) & (a3 < hi), np.inf, -np.inf), np.maximum(t1, t2))
        enter = np.max(tmin, axis=-1)
        leave = np.min(tmax, axis=-1)
        # overlap of the open box with the segment's parameter range [0, 1], by more than rounding
        hit = (np.minimum(leave, 1.0) - np.maximum(enter, 0.0)) > 1e-9
        return ~np.any(hit, axis=1)


def grown_boxes(yard: Yard, lift_margin: float = 0.0) -> np.ndarray:
    """Stacks grown by half the container plus the clearance (and ``lift_margin`` on top)."""
    sx, sy, sz = yard.container
    c = yard.clearance
    grow = np.array([sx / 2 + c, sy / 2 + c, 0.0])
    out = []
    for x0, y0, z0, x1, y1, z1 in yard.stack_boxes():
        out.append([x0 - grow[0], y0 - grow[1], z0, x1 + grow[0], y1 + grow[1],
                    z1 + sz / 2 + c + lift_margin])
    return np.array(out, dtype=float).reshape(-1, 6)


def _levels(lo: float, hi: float, start: float, step: float) -> np.ndarray:
    """start + k step/2 inside [lo, hi], both ends included."""
    k0 = int(np.ceil((lo - start) / (step / 2) - 1e-9))
    k1 = int(np.floor((hi - start) / (step / 2) + 1e-9))
    vals = start + np.arange(k0, k1 + 1) * step / 2
    return np.unique(np.concatenate([[lo], vals, [hi]]))


def build(yard: Yard, lift_margin: float = 0.0) -> CSpace:
    """The lattice and grown obstacles; ``lift_margin`` [m] raises every stack's grown top, for
    a load that tilts as it swings (its ends dip by half its length times the sway angle)."""
    sz, c = yard.container[2], yard.clearance + lift_margin
    xs = _levels(*yard.reach_x, yard.origin[0], yard.bay_pitch)
    ys = _levels(*yard.reach_y, yard.origin[1], yard.row_pitch)
    zs = [(k + 0.5) * sz + c * 1.001 for k in range(yard.max_tiers + 1)]
    zs = np.unique(np.array([z for z in zs if z <= yard.z_max] + [yard.z_max]))
    boxes = grown_boxes(yard, lift_margin)
    free = np.ones((len(xs), len(ys), len(zs)), dtype=bool)
    eps = 1e-9
    for x0, y0, z0, x1, y1, z1 in boxes:  # rasterise each box: nodes strictly inside it
        i = slice(np.searchsorted(xs, x0 + eps, "right"), np.searchsorted(xs, x1 - eps, "left"))
        j = slice(np.searchsorted(ys, y0 + eps, "right"), np.searchsorted(ys, y1 - eps, "left"))
        k = slice(np.searchsorted(zs, z0 + eps, "right"), np.searchsorted(zs, z1 - eps, "left"))
        free[i, j, k] = False
    return CSpace(xs, ys, zs, boxes, free)
