"""JSON schemas of the MCAP contract (docs/mcap.md). Changing a field here is a contract change."""

from __future__ import annotations

import json


def _flat(title: str, names: list[str], descriptions: dict[str, str]) -> dict:
    return {
        "title": title,
        "type": "object",
        "properties": {n: {"type": "number", "description": descriptions.get(n, "")} for n in names},
        "required": names,
    }


STATE_FIELDS = [
    "t", "x", "y", "l", "theta_x", "theta_y",
    "x_dot", "y_dot", "l_dot", "theta_x_dot", "theta_y_dot",
]
COMMAND_FIELDS = ["t", "f_x", "f_y", "f_l"]
REFERENCE_FIELDS = [
    "t", "x", "y", "l", "theta_x", "theta_y", "x_dot", "y_dot", "l_dot",
    "target_x", "target_y", "target_l",
]
WIND_FIELDS = ["t", "f_x", "f_y", "f_z"]

_DESCRIPTIONS = {
    "t": "simulated time since episode start [s]",
    "x": "gantry travel [m]", "y": "trolley traverse [m]", "l": "rope length [m]",
    "theta_x": "sway in the x-z plane [rad] (Eqs. 1-3)",
    "theta_y": "sway out of the x-z plane [rad]",
    "x_dot": "[m/s]", "y_dot": "[m/s]", "l_dot": "[m/s]",
    "theta_x_dot": "[rad/s]", "theta_y_dot": "[rad/s]",
    "f_x": "force along x [N]", "f_y": "force along y [N]",
    "f_l": "hoist force, positive pays rope out [N]", "f_z": "vertical force [N]",
    "target_x": "goal x [m]", "target_y": "goal y [m]", "target_l": "goal l [m]",
}

CRANE_STATE = _flat("cranetwin.CraneState", STATE_FIELDS, _DESCRIPTIONS)
CRANE_COMMAND = _flat("cranetwin.CraneCommand", COMMAND_FIELDS, _DESCRIPTIONS)
CRANE_REFERENCE = _flat("cranetwin.CraneReference", REFERENCE_FIELDS, _DESCRIPTIONS)
WIND = _flat("cranetwin.Wind", WIND_FIELDS, _DESCRIPTIONS)

_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}

FRAME_TRANSFORM = {
    "title": "foxglove.FrameTransform",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": _QUAT,
    },
}
FRAME_TRANSFORMS = {
    "title": "foxglove.FrameTransforms",
    "type": "object",
    "properties": {"transforms": {"type": "array", "items": FRAME_TRANSFORM}},
}
_CUBE = {
    "type": "object",
    "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR},
}
_LINE = {
    "type": "object",
    "properties": {
        "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": _POSE,
        "thickness": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": _VEC3},
        "color": _COLOR,
        "colors": {"type": "array", "items": _COLOR},
        "indices": {"type": "array", "items": {"type": "integer"}},
    },
}
SCENE_ENTITY = {
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _TIME,
        "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": {"type": "object"}},
        "cubes": {"type": "array", "items": _CUBE},
        "lines": {"type": "array", "items": _LINE},
        **{k: {"type": "array", "items": {"type": "object"}}
           for k in ("arrows", "spheres", "cylinders", "triangles", "texts", "models")},
    },
}
SCENE_UPDATE = {
    "title": "foxglove.SceneUpdate",
    "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {"type": "array", "items": SCENE_ENTITY},
    },
}


def encoded(schema: dict) -> bytes:
    return json.dumps(schema, separators=(",", ":")).encode()
