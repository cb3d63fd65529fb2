"""Yard block description: the stack map of Sec. 3.2 (1), read from TOML and validated.

Axes follow the crane twin: bays along x (gantry travel, the long axis), rows along y (trolley
traverse, across the span), tiers up z. A slot (bay, row) holds a stack of ``tiers`` containers;
slot centres sit on a regular grid from ``origin`` with ``bay_pitch`` and ``row_pitch``. All
containers of a yard share one size. Positions are container centres, in metres, in the crane's
world frame (z = 0 the ground).

File format (see ``models/yards/*.toml``)::

    name = "paper-rig"
    [container]
    size = [0.60, 0.24, 0.13]   # x, y, z [m]
    [layout]
    bays = 4
    rows = 2
    bay_pitch = 0.70            # [m], > container size x
    row_pitch = 0.26            # [m], > container size y
    origin = [0.6, 0.14]        # centre of slot (bay 0, row 0) [m]
    max_tiers = 3
    clearance = 0.03            # safety margin kept around every stack [m]
    lanes = []                  # rows that are truck lanes (never stacked)
    [reach]
    x = [0.35, 3.23]            # container centre range the crane reaches [m]
    y = [0.12, 0.42]
    z_max = 0.95                # highest container centre (rope at its shortest) [m]
    [stacks]
    tiers = [[1, 0], [2, 1], [3, 0], [0, 2]]   # tiers[bay][row]
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


class YardError(ValueError):
    """A yard file or slot is unusable; the message names the file, field or slot."""


@dataclass(frozen=True)
class Yard:
    name: str
    container: tuple[float, float, float]
    bays: int
    rows: int
    bay_pitch: float
    row_pitch: float
    origin: tuple[float, float]
    max_tiers: int
    clearance: float
    lanes: tuple[int, ...]
    reach_x: tuple[float, float]
    reach_y: tuple[float, float]
    z_max: float
    tiers: np.ndarray  # (bays, rows) int

    # -- geometry --------------------------------------------------------------------------
    def slot_xy(self, bay: int, row: int) -> tuple[float, float]:
        return (self.origin[0] + bay * self.bay_pitch, self.origin[1] + row * self.row_pitch)

    def slot_centre(self, bay: int, row: int, tier: int) -> tuple[float, float, float]:
        """Centre of the container at ``tier`` (0 = on the ground) of slot (bay, row)."""
        x, y = self.slot_xy(bay, row)
        return (x, y, (tier + 0.5) * self.container[2])

    def stack_boxes(self) -> list[tuple[float, float, float, float, float, float]]:
        """Every non-empty stack as an axis-aligned box [x0, y0, z0, x1, y1, z1] [m]."""
        sx, sy, sz = self.container
        boxes = []
        for bay in range(self.bays):
            for row in range(self.rows):
                n = int(self.tiers[bay, row])
                if n:
                    x, y = self.slot_xy(bay, row)
                    boxes.append((x - sx / 2, y - sy / 2, 0.0, x + sx / 2, y + sy / 2, n * sz))
        return boxes

    def with_tiers(self, tiers: np.ndarray) -> "Yard":
        return Yard(**{**self.__dict__, "tiers": np.array(tiers, dtype=int)})

    # -- slots ---------------------------------------------------------------------------------
    def check_slot(self, bay: int, row: int, what: str) -> None:
        if not (0 <= bay < self.bays and 0 <= row < self.rows):
            raise YardError(f"{what} slot {bay},{row}: outside the yard "
                            f"(bays 0..{self.bays - 1}, rows 0..{self.rows - 1})")
        if row in self.lanes:
            raise YardError(f"{what} slot {bay},{row}: row {row} is a truck lane")

    def pick_tier(self, bay: int, row: int, tier: int | None = None) -> int:
        """The tier a container is lifted from: the top of the stack (checked if given)."""
        self.check_slot(bay, row, "source")
        top = int(self.tiers[bay, row]) - 1
        if top < 0:
            raise YardError(f"source slot {bay},{row}: empty, nothing to lift")
        if tier is not None and tier != top:
            raise YardError(f"source slot {bay},{row},{tier}: only the top container (tier {top}) "
                            "can be lifted")
        return top

    def place_tier(self, bay: int, row: int, tier: int | None = None) -> int:
        """The tier a container is set down on: one above the stack (checked if given)."""
        self.check_slot(bay, row, "destination")
        free = int(self.tiers[bay, row])
        if free >= self.max_tiers:
            raise YardError(f"destination slot {bay},{row}: full ({free} of max_tiers "
                            f"{self.max_tiers})")
        if tier is not None and tier != free:
            raise YardError(f"destination slot {bay},{row},{tier}: the next free tier is {free}")
        return free


def _get(data: dict, path: str, kind: type, source: str) -> Any:
    node: Any = data
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise YardError(f"{source}: missing field '{path}'")
        node = node[key]
    if kind is float and isinstance(node, int) and not isinstance(node, bool):
        node = float(node)
    if not isinstance(node, kind) or isinstance(node, bool) and kind is not bool:
        raise YardError(f"{source}: field '{path}' must be {kind.__name__}, got {node!r}")
    return node


def _pair(data: dict, path: str, source: str) -> tuple[float, float]:
    v = _get(data, path, list, source)
    if len(v) != 2 or not all(isinstance(x, (int, float)) for x in v):
        raise YardError(f"{source}: field '{path}' must be two numbers [a, b]")
    return (float(v[0]), float(v[1]))


def parse_yard(data: dict, source: str = "yard") -> Yard:
    """Validate a parsed yard mapping; every problem names the field."""
    size = _get(data, "container.size", list, source)
    if len(size) != 3 or not all(isinstance(s, (int, float)) and s > 0 for s in size):
        raise YardError(f"{source}: field 'container.size' must be three positive numbers [m]")
    sx, sy, sz = (float(s) for s in size)
    bays = _get(data, "layout.bays", int, source)
    rows = _get(data, "layout.rows", int, source)
    max_tiers = _get(data, "layout.max_tiers", int, source)
    for name, v in (("layout.bays", bays), ("layout.rows", rows), ("layout.max_tiers", max_tiers)):
        if v < 1:
            raise YardError(f"{source}: field '{name}' must be >= 1, got {v}")
    bay_pitch = _get(data, "layout.bay_pitch", float, source)
    row_pitch = _get(data, "layout.row_pitch", float, source)
    clearance = _get(data, "layout.clearance", float, source)
    if clearance < 0:
        raise YardError(f"{source}: field 'layout.clearance' must be >= 0")
    if bay_pitch < sx:
        raise YardError(f"{source}: field 'layout.bay_pitch' {bay_pitch} m is less than the "
                        f"container length {sx} m; containers would overlap")
    if row_pitch < sy:
        raise YardError(f"{source}: field 'layout.row_pitch' {row_pitch} m is less than the "
                        f"container width {sy} m; containers would overlap")
    origin = _pair(data, "layout.origin", source)
    lanes = tuple(int(r) for r in data.get("layout", {}).get("lanes", []))
    if any(not 0 <= r < rows for r in lanes):
        raise YardError(f"{source}: field 'layout.lanes' names a row outside 0..{rows - 1}")
    reach_x, reach_y = _pair(data, "reach.x", source), _pair(data, "reach.y", source)
    z_max = _get(data, "reach.z_max", float, source)
    tiers = np.array(_get(data, "stacks.tiers", list, source), dtype=object)
    if tiers.shape != (bays, rows):
        raise YardError(f"{source}: field 'stacks.tiers' must be {bays} lists of {rows} "
                        f"(tiers[bay][row]), got shape {tiers.shape}")
    try:
        tiers = tiers.astype(int)
    except (TypeError, ValueError):
        raise YardError(f"{source}: field 'stacks.tiers' must hold whole numbers") from None
    if tiers.min() < 0 or tiers.max() > max_tiers:
        raise YardError(f"{source}: field 'stacks.tiers' must lie in 0..{max_tiers} (max_tiers)")
    for r in lanes:
        if tiers[:, r].any():
            raise YardError(f"{source}: field 'stacks.tiers' stacks containers on lane row {r}")
    yard = Yard(str(data.get("name", Path(source).stem)), (sx, sy, sz), bays, rows, bay_pitch,
                row_pitch, origin, max_tiers, clearance, lanes, reach_x, reach_y, z_max, tiers)
    lo_x, _ = yard.slot_xy(0, 0)
    hi_x, hi_y = yard.slot_xy(bays - 1, rows - 1)
    if lo_x < reach_x[0] - 1e-9 or hi_x > reach_x[1] + 1e-9 or origin[1] < reach_y[0] - 1e-9 \
            or hi_y > reach_y[1] + 1e-9:
        raise YardError(f"{source}: field 'reach': the crane cannot reach every slot "
                        f"(slots span x {lo_x:.2f}..{hi_x:.2f}, y {origin[1]:.2f}..{hi_y:.2f} m)")
    if z_max < (max_tiers + 0.5) * sz + clearance:
        raise YardError(f"{source}: field 'reach.z_max' {z_max} m cannot lift a container over a "
                        f"full stack of {max_tiers}; raise it or lower layout.max_tiers")
    return yard


def load_yard(path: str | Path) -> Yard:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise YardError(f"{path}: no such yard file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise YardError(f"{path}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise YardError(f"{path}: not valid TOML ({exc})") from None
    return parse_yard(data, str(path))
