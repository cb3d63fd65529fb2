"""One closed-loop episode: task -> controller -> physics -> MCAP log.

Divergence (NaN, a MuJoCo instability warning, sway or speed far past the rig's limits) stops
the run with :class:`~twin.errors.DivergenceError`; the log up to that step is closed, readable
and marked ``diverged`` in its status record.
"""

from __future__ import annotations

import math
import platform
import sys
import time
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any, Callable

import numpy as np
from dm_control.rl.control import PhysicsError

from controllers.base import Controller, PlantInfo
from twin import crane
from twin.config import CraneConfig
from twin.errors import DivergenceError
from twin.foxglove import FrameTransformsEncoder, rig_scene, rope_scene
from twin.mcap_log import METADATA_RUN, FlatEncoder, RunLog
from twin.schemas import COMMAND_FIELDS, REFERENCE_FIELDS, STATE_FIELDS, WIND_FIELDS

#: Rope scene updates for Foxglove, per simulated second (the state itself is at control rate).
ROPE_SCENE_RATE = 10.0
#: A speed this many times the rig's limit is a runaway, not a hard move.
RUNAWAY_SPEED_FACTOR = 10.0


def plant_info(cfg: CraneConfig) -> PlantInfo:
    """The plain numbers a controller may know, from the effective config."""
    lim = cfg.limits
    sx, _, sz = cfg.container.size
    box = not cfg.point_mass
    return PlantInfo(
        load_com_offset=sz / 2 if box else 0.0,
        load_inertia=cfg.container.mass * (sx**2 + sz**2) / 12 if box else 0.0,
        **cfg.paper_parameters(),
        f_x_max=lim.f_x, f_y_max=lim.f_y, f_l_max=lim.f_l,
        v_max=lim.v_max, a_max=lim.a_max,
        hoist_v_max=lim.hoist_v_max, hoist_a_max=lim.hoist_a_max,
        control_period=cfg.sim.control_period,
    )


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("cranetwin", "mujoco", "dm-control", "numpy", "scipy", "mcap", "torch"):
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def run_metadata(cfg: CraneConfig, task: str, controller: Controller, seed: int, wind) -> dict[str, Any]:
    """Content of the ``cranetwin`` metadata record (docs/mcap.md)."""
    lim = cfg.limits
    return {
        **cfg.paper_parameters(),
        "point_mass": cfg.point_mass,
        "f_x_max": lim.f_x, "f_y_max": lim.f_y, "f_l_max": lim.f_l,
        "v_max": lim.v_max, "a_max": lim.a_max,
        "hoist_v_max": lim.hoist_v_max, "hoist_a_max": lim.hoist_a_max,
        "timestep": cfg.sim.timestep, "control_period": cfg.sim.control_period,
        "task": task, "controller": controller.name, "controller_config": controller.config(),
        "seed": seed,
        "wind": wind.model_dump() if hasattr(wind, "model_dump") else None,
        "config": cfg.model_dump(mode="json"),
        "versions": package_versions(),
        "schema_version": 1,
    }


@dataclass
class RunResult:
    path: Path
    status: str
    steps: int
    sim_time: float
    wall_time: float
    message: str = ""


def check_state(state: list[float], cfg: CraneConfig) -> str | None:
    """Why ``state`` = [t, q(5), q_dot(5)] is a runaway, or None when it is fine."""
    if not all(math.isfinite(v) for v in state):
        return "state became NaN/inf"
    sway = math.degrees(max(abs(state[4]), abs(state[5])))
    if sway > cfg.limits.sway_max_deg:
        return (f"sway {sway:.1f} deg exceeds limits.sway_max_deg "
                f"{cfg.limits.sway_max_deg:g} deg (runaway)")
    v_lim = RUNAWAY_SPEED_FACTOR * max(cfg.limits.v_max, cfg.limits.hoist_v_max)
    speed = max(abs(v) for v in state[6:9])
    if speed > v_lim:
        return f"speed {speed:.2f} m/s exceeds {v_lim:g} m/s (runaway)"
    return None


class _StepLogger:
    """Writes one control step's messages; body ids are looked up once, not per step."""

    def __init__(self, log: RunLog, physics: crane.Physics, rope_every: int):
        self.log, self.physics, self.rope_every = log, physics, rope_every
        model = physics.model
        frames = ["gantry", "trolley", "container"]
        self._bodies = [model.name2id(name, "body") for name in frames]
        self._wind_body = self._bodies[-1]
        self._tf = FrameTransformsEncoder(frames)
        self._state = FlatEncoder(STATE_FIELDS)
        self._command = FlatEncoder(COMMAND_FIELDS)
        self._wind = FlatEncoder(WIND_FIELDS)
        self._reference = FlatEncoder(REFERENCE_FIELDS)

    def step(self, t_cmd: float, reference: dict[str, float], step: int, observation) -> list[float]:
        log, data = self.log, self.physics.data
        log.write_encoded("/crane/command", t_cmd,
                          self._command([t_cmd, *data.actuator_force.tolist()]))
        ref = [t_cmd, *(float(reference[k]) for k in REFERENCE_FIELDS[1:])]
        log.write_encoded("/crane/reference", t_cmd, self._reference(ref))
        wind = data.xfrc_applied[self._wind_body, :3].tolist()
        log.write_encoded("/disturbance/wind", t_cmd, self._wind([t_cmd, *wind]))
        state = self.state(observation)
        if step % self.rope_every == 0:
            t = state[0]
            log.write("/scene", t, rope_scene(t, self.physics.pivot(), self.physics.rope_end()))
        return state

    def state(self, observation=None) -> list[float]:
        """Log the true state (the controller may see it through sensor noise)."""
        data = self.physics.data
        t = float(data.time)
        values = [t, *self.physics.q().tolist(), *self.physics.q_dot().tolist()]
        self.log.write_encoded("/crane/state", t, self._state(values))
        poses = [(data.xpos[i].tolist(), data.xquat[i].tolist()) for i in self._bodies]
        self.log.write_encoded("/tf", t, self._tf(t, poses))
        return values


def run_episode(
    task_name: str,
    controller: Controller,
    cfg: CraneConfig,
    seed: int,
    log_path: str | Path,
    *,
    overwrite: bool = False,
    time_limit: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    task_kwargs: dict[str, Any] | None = None,
) -> RunResult:
    """Run one episode and log it. Raises DivergenceError (log kept) on a runaway.

    ``task_kwargs`` go to the task factory (e.g. ``wind=Wind(p=0.05)`` for ``transfer_wind``).
    """
    kwargs = dict(task_kwargs or {})
    if time_limit is not None:
        kwargs["time_limit"] = time_limit
    env = crane.load(task_name, cfg, seed, **kwargs)
    timestep = env.reset()
    physics: crane.Physics = env.physics
    eff_cfg: CraneConfig = env.task.cfg
    controller.reset(timestep.observation, plant_info(eff_cfg))
    rope_every = max(1, int(round(1.0 / (ROPE_SCENE_RATE * eff_cfg.sim.control_period))))
    wall0 = time.perf_counter()
    steps = 0
    limit = env._step_limit * env.control_timestep()  # private in dm_control; progress only
    task = env.task
    # Optional task-log protocol (see twin/yard_task.py): extra metadata, topics and records.
    step_messages = getattr(task, "step_messages", None)
    with RunLog(log_path, overwrite=overwrite) as log:
        meta = run_metadata(eff_cfg, task_name, controller, seed, task.wind)
        meta.update(getattr(task, "run_metadata", dict)())
        log.metadata(METADATA_RUN, meta)
        for topic, schema in getattr(task, "log_topics", {}).items():
            log.add_topic(topic, schema)
        for topic, payload in getattr(task, "initial_messages", dict)().items():
            log.write(topic, 0.0, payload)
        log.write("/scene", 0.0, rig_scene(0.0, eff_cfg, getattr(task, "scene_boxes", list)()))
        step_log = _StepLogger(log, physics, rope_every)
        step_log.state(timestep.observation)
        extra = getattr(controller, "extra_topics", {})
        for topic, schema in extra.items():
            log.add_topic(topic, schema)
        try:
            while not timestep.last():
                t_cmd = float(physics.data.time)
                action = np.asarray(controller(timestep.observation), dtype=float)
                if action.shape != (3,) or not np.all(np.isfinite(action)):
                    raise DivergenceError(
                        f"controller '{controller.name}' returned {action!r} at t={t_cmd:.3f} s "
                        "(need 3 finite forces)", t_cmd)
                try:
                    timestep = env.step(action)
                except PhysicsError as exc:
                    raise DivergenceError(f"MuJoCo reported an unstable state: {exc}", t_cmd) from None
                steps += 1
                state = step_log.step(t_cmd, controller.reference, steps, timestep.observation)
                if extra:
                    for topic, payload in controller.extra_messages().items():
                        log.write(topic, t_cmd, {"t": t_cmd, **payload})
                if step_messages is not None:
                    for topic, payload in step_messages(state[0]).items():
                        log.write(topic, state[0], payload)
                problem = check_state(state, eff_cfg)
                if problem:
                    raise DivergenceError(problem, state[0])
                if steps % 50 == 0:
                    log.maybe_flush_wall(float(physics.data.time))
                    if progress is not None:
                        progress(float(physics.data.time), limit)
        except DivergenceError as exc:
            log.close("diverged", message=str(exc), t=exc.time, steps=steps)
            exc.log_path = Path(log_path)
            raise
        for name, record in getattr(task, "final_metadata", dict)().items():
            log.metadata(name, record)
    return RunResult(Path(log_path), "complete", steps, float(physics.data.time),
                     time.perf_counter() - wall0)


def simulate(task_name: str, controller: Controller, cfg: CraneConfig, seed: int,
             **task_kwargs: Any) -> dict[str, np.ndarray]:
    """One episode without a log (training, tuning): t, q (n, 5) and the applied forces."""
    env = crane.load(task_name, cfg, seed, **task_kwargs)
    timestep = env.reset()
    physics: crane.Physics = env.physics
    controller.reset(timestep.observation, plant_info(env.task.cfg))
    t, q, f = [0.0], [physics.q()], []
    while not timestep.last():
        timestep = env.step(controller(timestep.observation))
        t.append(float(physics.data.time))
        q.append(physics.q())
        f.append(physics.applied_force())
    return {"t": np.array(t), "q": np.array(q), "force": np.array(f),
            "target": env.task.target.copy(), "plant": plant_info(env.task.cfg)}


def stderr_progress(label: str) -> Callable[[float, float], None]:
    """A one-line progress display on stderr (only on a terminal, so logs stay clean)."""
    tty = sys.stderr.isatty()

    def show(t: float, limit: float) -> None:
        if tty and math.isfinite(limit) and limit > 0:
            done = min(1.0, t / limit)
            bar = "#" * int(30 * done)
            sys.stderr.write(f"\r{label} [{bar:<30}] {t:6.2f}/{limit:.1f} s sim")
            if done >= 1.0:
                sys.stderr.write("\n")
            sys.stderr.flush()

    return show
