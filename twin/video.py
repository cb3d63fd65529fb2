"""Offscreen MP4 of a run, by replaying logged states into the model (MUJOCO_GL=egl).

The same path serves ``cranetwin run --video`` and ``cranetwin render LOG.mcap``: the video is
always what the log says happened. Frames go to a temporary file renamed on success, so a
failed render never leaves a half-written MP4 under the requested name.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from twin.config import CraneConfig, preset
from twin.crane import make_physics
from twin.errors import UserError

DEFAULT_SIZE = (640, 480)
DEFAULT_FPS = 25


def check_video_path(path: Path, overwrite: bool) -> None:
    if path.suffix.lower() != ".mp4":
        raise UserError(f"{path}: a video must end in .mp4")
    if path.exists() and not overwrite:
        raise UserError(f"{path}: exists; pass --overwrite to replace it or choose another name")
    if not os.access(path.parent if path.parent.exists() else Path("."), os.W_OK):
        raise UserError(f"{path}: directory is not writable; choose another path")


def frame_indices(t: Sequence[float], fps: float) -> np.ndarray:
    """Index of the latest logged state at or before each frame time k / fps."""
    t = np.asarray(t, dtype=float)
    frames = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    return np.clip(np.searchsorted(t, frames + 1e-9, side="right") - 1, 0, len(t) - 1)


def config_from_run(run: dict[str, Any]) -> CraneConfig:
    """The config a log was made with (its metadata), or the paper preset if it has none."""
    data = run.get("config")
    if not data:
        return preset("paper")
    return CraneConfig.model_validate(data)


def _yard_physics(cfg: CraneConfig, yard: dict[str, Any]):
    from planner.yard import parse_yard
    from twin.yard_task import make_yard_physics

    return make_yard_physics(cfg, parse_yard(yard, "log metadata yard"))


def render_states(
    cfg: CraneConfig,
    states: list[dict[str, float]],
    out_path: str | Path,
    *,
    fps: int = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: str = "side",
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    yard: dict[str, Any] | None = None,
) -> int:
    """Render logged ``/crane/state`` messages to an MP4; returns the number of frames."""
    import imageio.v2 as imageio

    out_path = Path(out_path)
    check_video_path(out_path, overwrite)
    if not states:
        raise UserError(f"{out_path}: no states to render")
    physics = make_physics(cfg) if yard is None else _yard_physics(cfg, yard)
    if yard is not None and camera == "side" and cfg.rig.length > 10:
        camera = "gantry_view"  # a long yard: ride along with the gantry
    try:
        physics.render(height=size[1], width=size[0], camera_id=camera)
    except Exception as exc:  # GL setup failures come as many types; all mean the same to a user
        raise UserError(
            f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {exc}; "
            "install Mesa EGL (libegl1) or set MUJOCO_GL=osmesa"
        ) from None
    keys = ("x", "y", "l", "theta_x", "theta_y")
    q = np.array([[s[k] for k in keys] for s in states])
    idx = frame_indices([s["t"] for s in states], fps)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.stem}.partial.mp4")
    try:
        with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7,
                                pixelformat="yuv420p", macro_block_size=16) as writer:
            for n, i in enumerate(idx):
                physics.set_q(q[i])
                writer.append_data(physics.render(height=size[1], width=size[0], camera_id=camera))
                if progress is not None:
                    progress(n + 1, len(idx))
        os.replace(tmp, out_path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return len(idx)
