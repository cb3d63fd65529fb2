"""Foxglove 3-D messages (FrameTransforms, SceneUpdate) for the rig, in JSON encoding."""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

from twin.config import CraneConfig


def _stamp(t: float) -> dict[str, int]:
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _vec(v: Sequence[float]) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def frame_transforms(t: float, frames: dict[str, tuple[Sequence[float], Sequence[float]]]) -> dict:
    """FrameTransforms from world poses ``{frame: (position, quaternion wxyz)}`` (plain floats)."""
    stamp = _stamp(t)
    return {
        "transforms": [
            {
                "timestamp": stamp,
                "parent_frame_id": "world",
                "child_frame_id": name,
                "translation": _vec(pos),
                "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]},
            }
            for name, (pos, q) in frames.items()
        ]
    }


class FrameTransformsEncoder:
    """JSON FrameTransforms for a fixed set of world-parented frames, as bytes (hot path)."""

    def __init__(self, frames: list[str]):
        self.frames = frames
        one = ('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world","child_frame_id":"NAME",'
               '"translation":{"x":%r,"y":%r,"z":%r},"rotation":{"x":%r,"y":%r,"z":%r,"w":%r}}')
        self._template = '{"transforms":[' + ",".join(one.replace("NAME", f) for f in frames) + "]}"

    def __call__(self, t: float, poses: list[tuple[list[float], list[float]]]) -> bytes:
        ns = int(round(t * 1e9))
        sec, nsec = divmod(ns, 1_000_000_000)
        values: list = []
        for pos, q in poses:
            values += [sec, nsec, *pos, q[1], q[2], q[3], q[0]]
        if math.isfinite(sum(values)):  # NaN and inf survive a sum; one test, not n
            return (self._template % tuple(values)).encode()
        message = frame_transforms(t, dict(zip(self.frames, poses)))
        return json.dumps(message, separators=(",", ":")).encode()


def _cube(center, size, color) -> dict[str, Any]:
    return {"pose": {"position": _vec(center), "orientation": _IDENTITY}, "size": _vec(size),
            "color": color}


def _entity(t: float, frame: str, entity_id: str, cubes=(), lines=()) -> dict[str, Any]:
    return {
        "timestamp": _stamp(t), "frame_id": frame, "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame != "world", "metadata": [],
        "arrows": [], "cubes": list(cubes), "spheres": [], "cylinders": [], "lines": list(lines),
        "triangles": [], "texts": [], "models": [],
    }


def rig_scene(t: float, cfg: CraneConfig, stacks: Sequence[tuple[Sequence[float], Sequence[float]]] = ()) -> dict:
    """SceneUpdate: frame, gantry beam, trolley, container (frame-locked) and yard stacks.

    ``stacks`` are axis-aligned boxes as (centre, size) in the world frame.
    """
    L, D, H = cfg.rig.length, cfg.rig.depth, cfg.rig.height
    steel = _color(0.35, 0.38, 0.42)
    frame_cubes = [_cube((x, y, H / 2), (0.04, 0.04, H), steel) for x in (0, L) for y in (0, D)]
    frame_cubes += [_cube((L / 2, y, H + 0.02), (L, 0.04, 0.04), steel) for y in (0, D)]
    sx, sy, sz = cfg.container.size
    entities = [
        _entity(t, "world", "rig", frame_cubes),
        _entity(t, "gantry", "gantry", [_cube((0, D / 2, 0.04), (0.06, D + 0.06, 0.04),
                                              _color(0.95, 0.75, 0.1))]),
        _entity(t, "trolley", "trolley", [_cube((0, 0, 0), (0.16, 0.12, 0.06),
                                                _color(0.95, 0.75, 0.1))]),
        _entity(t, "container", "container", [_cube((0, 0, -sz / 2), (sx, sy, sz),
                                                    _color(0.1, 0.35, 0.7))]),
    ]
    if stacks:
        entities.append(_entity(t, "world", "stacks", [
            _cube(c, s, _color(0.6, 0.3, 0.2, 0.9)) for c, s in stacks
        ]))
    return {"deletions": [], "entities": entities}


def rope_scene(t: float, top: Sequence[float], end: Sequence[float]) -> dict:
    """SceneUpdate replacing the rope line (world frame) with its current ends."""
    top, end = [float(v) for v in top], [float(v) for v in end]
    line = {
        "type": 0, "pose": {"position": _vec((0, 0, 0)), "orientation": _IDENTITY},
        "thickness": 0.01, "scale_invariant": False, "points": [_vec(top), _vec(end)],
        "color": _color(0.1, 0.1, 0.1), "colors": [], "indices": [],
    }
    return {"deletions": [], "entities": [_entity(t, "world", "rope", lines=[line])]}
