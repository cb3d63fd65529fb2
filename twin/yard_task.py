"""A yard in the twin: stacks as MJCF boxes, the crane sized to the yard, and `yard_transfer`.

The task plans the move (``planner``), turns it into the executed reference
(:class:`planner.motion.ExecutedPath`), and offers it to the controller as the observation
``reference`` = (x, y, l, x_dot, y_dot, l_dot, x_ddot, y_ddot, l_ddot): the trolley and rope
length that put the container centre on the path. It counts container-stack contacts from
MuJoCo's contact list every step.
"""

from __future__ import annotations

import collections
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from dm_control.rl import control

from planner.motion import ExecutedPath
from planner.plan import Plan, clearance_along, plan_move
from planner.yard import Yard, load_yard, parse_yard
from twin.config import PIVOT_DROP, CraneConfig, preset
from twin.crane import SUITE, CraneTask, Physics
from twin.errors import UserError
from twin.model import build_mjcf
from twin.wind import Wind

DEFAULT_YARD = Path(__file__).resolve().parents[1] / "models" / "yards" / "paper-rig.toml"
#: Extra time after the planned motion [s], for the load to settle on the destination stack.
SETTLE_TIME = 3.0


def crane_for_yard(yard: Yard) -> CraneConfig:
    """The crane that serves ``yard``: the paper's rig for rig-sized containers, otherwise an
    RTG-scale crane whose frame spans the yard's reach (masses and drives of a 40 ft RTG)."""
    sx, sy, sz = yard.container
    if yard.container == (0.60, 0.24, 0.13):
        cfg = preset("paper")
        return cfg.with_overrides(limits={"rope_max": cfg.rig.height - PIVOT_DROP - sz})
    rope_min = 1.5
    height = yard.z_max + sz / 2 + rope_min + PIVOT_DROP
    return preset("paper").with_overrides(
        name=f"rtg-for-{yard.name}",
        rig={"length": yard.reach_x[1] + sx / 2 + 0.1, "depth": yard.reach_y[1] + sy / 2 + 0.1,
             "height": height},
        container={"mass": 25_000.0, "size": (sx, sy, sz)},
        masses={"trolley": 20_000.0, "gantry": 60_000.0, "drive_l": 3_000.0},
        damping={"D_x": 2_000.0, "D_y": 2_000.0, "D_l": 5_000.0},
        limits={"f_x": 200_000.0, "f_y": 100_000.0, "f_l": 600_000.0, "v_max": 1.5,
                "a_max": 0.4, "hoist_v_max": 0.8, "hoist_a_max": 0.4, "rope_min": rope_min,
                "rope_max": height - PIVOT_DROP - sz},
        sim={"timestep": 0.002, "control_period": 0.02},
        rope_length=height - PIVOT_DROP - sz - 1.0,
    )


def add_stacks(root, yard: Yard) -> None:
    """Every stack as one box geom that collides with the container (named stack_B_R)."""
    body = root.worldbody.add("body", name="yard")
    for (x0, y0, z0, x1, y1, z1), (bay, row) in zip(yard.stack_boxes(), _stacked_slots(yard)):
        body.add("geom", name=f"stack_{bay}_{row}", type="box", contype=1, conaffinity=1,
                 pos=[(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2],
                 size=[(x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2], rgba=[0.62, 0.32, 0.2, 1])


def yard_record(yard: Yard) -> dict[str, Any]:
    """The yard as the mapping ``parse_yard`` reads (kept in run logs, so renders redraw it)."""
    return {"name": yard.name, "container": {"size": list(yard.container)},
            "layout": {"bays": yard.bays, "rows": yard.rows, "bay_pitch": yard.bay_pitch,
                       "row_pitch": yard.row_pitch, "origin": list(yard.origin),
                       "max_tiers": yard.max_tiers, "clearance": yard.clearance,
                       "lanes": list(yard.lanes)},
            "reach": {"x": list(yard.reach_x), "y": list(yard.reach_y), "z_max": yard.z_max},
            "stacks": {"tiers": yard.tiers.tolist()}}


def _stacked_slots(yard: Yard) -> list[tuple[int, int]]:
    return [(b, r) for b in range(yard.bays) for r in range(yard.rows) if yard.tiers[b, r]]


class YardPhysics(Physics):
    """Physics that checks MuJoCo's contact list after every physics step, not only at the
    control instants a task sees: a touch shorter than a control period is still counted."""

    contact_watch = None  # (container geom, stack geoms, [(exempt geom, t_from, t_to)])
    contacts = 0

    def step(self, nstep: int = 1) -> None:
        # dm_control's step, unrolled so the contact list can be read after every mj_step; the
        # same calls in the same order, so the physics is bit-identical to the plain step.
        if self.contact_watch is None:
            super().step(nstep)
            return
        m, d = self.model.ptr, self.data.ptr
        with self.check_invalid_state():
            rest = nstep
            if self.legacy_step and self.model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
                mujoco.mj_step2(m, d)
                self._count_contacts()
                rest -= 1
            for _ in range(rest):
                mujoco.mj_step(m, d)
                self._count_contacts()
            if self.legacy_step:
                mujoco.mj_step1(m, d)

    def _count_contacts(self) -> None:
        data = self.data
        if not data.ncon:
            return
        container, stacks, exempt = self.contact_watch
        t = data.time
        for c in data.contact[: data.ncon]:
            pair = {int(c.geom1), int(c.geom2)}
            if container not in pair:
                continue
            for stack in pair & stacks:
                if not any(stack == g and lo <= t <= hi for g, lo, hi in exempt):
                    self.contacts += 1


def make_yard_physics(cfg: CraneConfig, yard: Yard) -> Physics:
    root = build_mjcf(cfg)
    add_stacks(root, yard)
    # a camera riding with the gantry, so long yard moves stay in view
    span = max(cfg.rig.depth, 3 * cfg.container.size[2])
    root.find("body", "gantry").add("camera", name="gantry_view", pos=[0, -4 * span, 0.0],
                                    xyaxes=[1, 0, 0, 0, 0.35, 1])
    return YardPhysics.from_xml_string(root.to_xml_string(), assets=root.get_assets())


class YardTransferTask(CraneTask):
    """Carry the top container of one slot onto another along a planned, collision-free path."""

    def __init__(self, cfg: CraneConfig, yard: Yard, plan: Plan, path: ExecutedPath, *,
                 wind=None, random=None):
        self.yard, self.plan, self.path, self.cfg = yard, plan, path, cfg
        self.pivot_z = cfg.rig.height - PIVOT_DROP
        start = self._crane_coords(path.knots[0])
        target = self._crane_coords(path.knots[-1])
        super().__init__(cfg, start=start, target=target, wind=wind or Wind(p=0.0), random=random)
        self._physics: YardPhysics | None = None

    @property
    def contacts(self) -> int:
        """Container-stack contacts so far, counted at every physics step."""
        return self._physics.contacts if self._physics is not None else 0

    def _crane_coords(self, centre) -> tuple[float, float, float]:
        return (float(centre[0]), float(centre[1]), self.pivot_z - float(centre[2]) - self.cfg.container.size[2] / 2)

    def initialize_episode(self, physics: YardPhysics) -> None:
        model = physics.model
        # The container sits on its source stack while it is lifted off (the first, vertical
        # leg) and on the destination stack while it is set down (the last leg): those touches
        # are the job. Any other touch of any stack is a collision.
        names = [model.id2name(i, "geom") or "" for i in range(model.ngeom)]
        ids = {n: i for i, n in enumerate(names)}
        stacks = {i for n, i in ids.items() if n.startswith("stack_")}
        (sb, sr, _), (db, dr, _) = self.plan.source, self.plan.destination
        legs = self.path.legs
        exempt = [(ids.get(f"stack_{sb}_{sr}"), -math.inf, legs[1][0] if len(legs) > 1 else math.inf),
                  (ids.get(f"stack_{db}_{dr}"), legs[-1][0], math.inf)]
        super().initialize_episode(physics)
        physics.contact_watch = (model.name2id("container", "geom"), stacks, exempt)
        physics.contacts = 0
        self._physics = physics

    # -- what the run log carries for a yard move ---------------------------------------------
    log_topics = {
        "/planner/path": {"title": "cranetwin.PlannerPath", "type": "object", "properties": {
            "knots": {"type": "array", "description": "planned knots [x, y, z], container centre [m]"},
            "executed_knots": {"type": "array", "description": "axis-separated legs flown [m]"},
            "sections": {"type": "array"}, "length_m": {"type": "number"},
            "nodes_expanded": {"type": "integer"}, "algorithm": {"type": "string"},
            "reference": {"type": "array", "description": "[t, x, y, z] at 10 Hz"}}},
        "/yard/contacts": {"title": "cranetwin.YardContacts", "type": "object", "properties": {
            "t": {"type": "number"},
            "count": {"type": "integer", "description": "container-stack contacts so far"}}},
    }

    def path_message(self) -> dict[str, Any]:
        times = np.arange(self.path.t0, self.path.t0 + self.path.duration + 1e-9, 0.1)
        plan = self.plan.as_json()
        return {"knots": plan["knots"], "executed_knots": self.path.knots.round(6).tolist(),
                "sections": plan["sections"], "length_m": plan["length_m"],
                "nodes_expanded": plan["nodes_expanded"], "algorithm": plan["algorithm"],
                "reference": [[round(float(t), 3), *np.round(self.path.sample(t)[0], 6).tolist()]
                              for t in times]}

    # The runner's task-log protocol: metadata, extra topics, scene boxes, per-step and final
    # records. A task without these methods logs nothing extra.
    def run_metadata(self) -> dict[str, Any]:
        return {"yard": self.yard_record, "plan": self.plan.as_json()}

    def scene_boxes(self) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """Stacks as (centre, size) for the Foxglove scene."""
        return [(((b[0] + b[3]) / 2, (b[1] + b[4]) / 2, (b[2] + b[5]) / 2),
                 (b[3] - b[0], b[4] - b[1], b[5] - b[2])) for b in self.plan.yard.stack_boxes()]

    def initial_messages(self) -> dict[str, dict[str, Any]]:
        return {"/planner/path": self.path_message()}

    def step_messages(self, t: float) -> dict[str, dict[str, Any]]:
        return {"/yard/contacts": {"t": t, "count": self.contacts}}

    def final_metadata(self) -> dict[str, dict[str, Any]]:
        return {"cranetwin.yard": {"contacts": self.contacts}}

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = super().get_observation(physics)
        p, v, a = self.path.sample(physics.data.time)
        obs["reference"] = np.array([p[0], p[1], self.pivot_z - p[2] - self.cfg.container.size[2] / 2,
                                     v[0], v[1], -v[2], a[0], a[1], -a[2]])
        return obs


def plan_for_twin(yard: Yard, cfg: CraneConfig, source, destination, algorithm: str = "best-first"
                  ) -> tuple[Plan, ExecutedPath, float]:
    """Plan, build the executed reference, and measure its clearance at every instant.

    The container hangs rigidly from one rope, so it tilts with the sway: accelerating at a_max
    its ends dip by (sx / 2) sin(atan(a_max / g)). The stacks' grown tops are raised by that
    plus 50 % (swing overshoot, wind) -- 2.3 cm for the rig, 0.37 m for a 40 ft box.
    """
    sx, sz, g = cfg.container.size[0], cfg.container.size[2], cfg.sim.g
    lift_margin = 1.5 * sx / 2 * math.sin(math.atan(cfg.limits.a_max / g))
    plan = plan_move(yard, source, destination, algorithm, lift_margin=lift_margin)
    pivot_z = cfg.rig.height - PIVOT_DROP

    def pendulum_length(z: float) -> float:
        l = pivot_z - z - sz / 2
        if cfg.point_mass:
            return l
        c = l + sz / 2
        return (c * c + (sx * sx + sz * sz) / 12) / c

    lim = cfg.limits
    path = ExecutedPath(plan.knots, lim.v_max, lim.a_max, lim.hoist_v_max, lim.hoist_a_max,
                        pendulum_length, g)
    gap = clearance_along(path, plan.yard, plan.source, plan.destination,
                          dt=cfg.sim.control_period, lift_margin=lift_margin)
    if gap < yard.clearance - 1e-6:
        raise UserError(f"planned motion comes within {gap:.4f} m of a stack, below the "
                        f"clearance {yard.clearance} m")
    return plan, path, gap


@SUITE.add("yard")
def yard_transfer(config=None, time_limit=None, random=None, environment_kwargs=None,
                  yard: str | Path | dict | Yard = DEFAULT_YARD, source=(0, 0), destination=(3, 0),
                  algorithm: str = "best-first", wind: Any = "default"):
    """Move a container across a yard along the planned path; the paper rig's yard by default.

    ``wind="default"`` is Eq. 21 with p scaled to the container (0.005 N per 15 kg: the same
    0.03 deg lean); None for still air.
    """
    if isinstance(yard, Yard):
        y = yard
    elif isinstance(yard, dict):
        y = parse_yard(yard)
    else:
        y = load_yard(yard)
    cfg = config or crane_for_yard(y)
    plan, path, _ = plan_for_twin(y, cfg, source, destination, algorithm)
    if wind == "default":
        wind = Wind(p=0.005 * cfg.container.mass / 15.0)
    task = YardTransferTask(cfg, y, plan, path, wind=wind, random=random)
    task.yard_record = yard_record(y)
    physics = make_yard_physics(cfg, plan.yard)
    limit = time_limit if time_limit is not None else path.duration + SETTLE_TIME
    return control.Environment(physics, task, time_limit=limit,
                               control_timestep=cfg.sim.control_period, **(environment_kwargs or {}))
