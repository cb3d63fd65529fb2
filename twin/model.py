"""MJCF of the crane, built from ``models/scene.xml`` and a :class:`~twin.config.CraneConfig`.

The XML files hold structure and geometry (Menagerie style); this module writes the configured
numbers into them with ``dm_control.mjcf`` so the model and its config never drift apart.
"""

from __future__ import annotations

from pathlib import Path

from dm_control import mjcf

from twin.config import NEGLIGIBLE_MASS, CraneConfig

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
SCENE_XML = MODELS_DIR / "scene.xml"

#: Rotational inertia of the point-mass load [kg m^2]; MuJoCo needs > 0. Against m l^2 ~ 10 it
#: is 1e-10 relative: the Sec. 2 point mass to numerical precision.
POINT_MASS_INERTIA = 1e-9

#: MuJoCo qpos/qvel index of each paper coordinate q = (x, y, l, theta_x, theta_y).
PAPER_ORDER = (0, 1, 4, 2, 3)
JOINTS = ("travel", "traverse", "sway_x", "sway_y", "hoist")

_TRAVEL_MARGIN = 0.05  # keeps the container inside the frame legs [m]


def home_qpos(cfg: CraneConfig) -> list[float]:
    """MuJoCo qpos of the home pose: near the x = 0 end, mid-span, at rest, rope l0."""
    x0 = cfg.container.size[0] / 2 + _TRAVEL_MARGIN + 0.15
    return [x0, cfg.rig.depth / 2, 0.0, 0.0, cfg.rope_length]


def travel_range(cfg: CraneConfig) -> tuple[float, float]:
    """Reachable gantry positions x [m]: the container stays between the end legs."""
    half = cfg.container.size[0] / 2 + _TRAVEL_MARGIN
    return half, cfg.rig.length - half


def traverse_range(cfg: CraneConfig) -> tuple[float, float]:
    """Reachable trolley positions y [m]."""
    half = min(cfg.container.size[1] / 2, cfg.rig.depth / 2 - 0.01)
    return half, cfg.rig.depth - half


def build_mjcf(cfg: CraneConfig) -> mjcf.RootElement:
    """The scene with every configured number written in."""
    root = mjcf.from_path(str(SCENE_XML))
    _set_sim(root, cfg)
    _set_rig(root, cfg)
    _set_masses(root, cfg)
    _set_container(root, cfg)
    _set_joints(root, cfg)
    _set_actuators(root, cfg)
    key = root.find("key", "home")
    key.qpos = home_qpos(cfg)
    key.ctrl = [0.0, 0.0, -cfg.container.mass * cfg.sim.g]
    return root


def to_xml(cfg: CraneConfig) -> tuple[str, dict]:
    """MJCF string and its assets, ready for ``Physics.from_xml_string``."""
    root = build_mjcf(cfg)
    return root.to_xml_string(), root.get_assets()


def _set_sim(root, cfg: CraneConfig) -> None:
    root.option.timestep = cfg.sim.timestep
    root.option.integrator = cfg.sim.integrator
    root.option.gravity = [0.0, 0.0, -cfg.sim.g]


def _set_rig(root, cfg: CraneConfig) -> None:
    L, D, H = cfg.rig.length, cfg.rig.depth, cfg.rig.height
    for name, (x, y) in {
        "leg_00": (0, 0), "leg_10": (L, 0), "leg_01": (0, D), "leg_11": (L, D)
    }.items():
        leg = root.find("geom", name)
        leg.pos = [x, y, H / 2]
        leg.size = [0.02, 0.02, H / 2]
    for name, y in (("rail_0", 0.0), ("rail_1", D)):
        rail = root.find("geom", name)
        rail.pos = [L / 2, y, H + 0.02]
        rail.size = [L / 2 + 0.02, 0.02, 0.02]
    root.find("body", "gantry").pos = [0, 0, H]
    beam = root.find("geom", "gantry_beam")
    beam.pos = [0, D / 2, 0.04]
    beam.size = [0.03, D / 2 + 0.03, 0.02]
    root.statistic.center = [L / 2, D / 2, H / 2]
    side = root.find("camera", "side")
    side.pos = [L / 2, -L, 0.9 * H]


def _set_masses(root, cfg: CraneConfig) -> None:
    root.find("geom", "gantry_beam").mass = max(cfg.masses.gantry, NEGLIGIBLE_MASS)
    root.find("geom", "trolley").mass = cfg.masses.trolley


def _set_container(root, cfg: CraneConfig) -> None:
    sx, sy, sz = cfg.container.size
    body = root.find("body", "container")
    geom = root.find("geom", "container")
    geom.size = [sx / 2, sy / 2, sz / 2]
    geom.pos = [0, 0, -sz / 2]
    root.find("site", "container_center").pos = [0, 0, -sz / 2]
    if cfg.point_mass:
        # Sec. 2: the whole load at the rope end, no rotational inertia; the box is drawn and
        # still collides, but carries no mass.
        geom.mass = 0
        body.add(
            "inertial",
            pos=[0, 0, 0],
            mass=cfg.container.mass,
            diaginertia=[POINT_MASS_INERTIA] * 3,
        )
    else:
        geom.mass = cfg.container.mass


def _set_joints(root, cfg: CraneConfig) -> None:
    d, m = cfg.damping, cfg.masses
    travel = root.find("joint", "travel")
    travel.damping, travel.armature, travel.range = d.D_x, m.drive_x, travel_range(cfg)
    traverse = root.find("joint", "traverse")
    traverse.damping, traverse.armature = d.D_y, m.drive_y
    traverse.range = traverse_range(cfg)
    hoist = root.find("joint", "hoist")
    hoist.damping, hoist.armature = d.D_l, m.drive_l
    hoist.range = [cfg.limits.rope_min, cfg.limits.rope_max]
    for name in ("sway_x", "sway_y"):
        root.find("joint", name).damping = d.sway


def _set_actuators(root, cfg: CraneConfig) -> None:
    lim = cfg.limits
    for name, f_max in (("f_x", lim.f_x), ("f_y", lim.f_y), ("f_l", lim.f_l)):
        root.find("actuator", name).ctrlrange = [-f_max, f_max]
