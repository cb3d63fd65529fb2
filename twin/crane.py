"""ATC crane domain: Physics with named accessors, tasks, and their factories (dm_control style).

Observations (all float64, paper coordinates and SI units):

=============  =====  ==========================================================================
key            shape  meaning
=============  =====  ==========================================================================
``position``   (3,)   x [m] gantry travel, y [m] trolley traverse, l [m] rope length
``sway``       (2,)   theta_x, theta_y [rad] (Eqs. 1-3)
``velocity``   (5,)   x_dot, y_dot, l_dot [m/s], theta_x_dot, theta_y_dot [rad/s]
``target``     (3,)   goal x, y, l [m] of the task
``time``       (1,)   simulated time since the episode start [s]
=============  =====  ==========================================================================

Action: (f_x, f_y, f_l) [N], generalised forces of Eqs. 8-10, bounded by the configured force
limits (MuJoCo clips to ``ctrlrange``); positive ``f_l`` pays the rope out, so holding the load
takes ``f_l = -m g``.

Sensor noise (``sensor_noise=(position_std_m, angle_std_rad)``) is added to ``position`` and
``sway`` only; rewards, logs and metrics use the true state.

Reward in [0, 1]: the product of a position term (1 inside 5 mm of the target, falling off over
0.5 m) and a sway term (1 inside 0.1 deg, falling off over 5 deg), both by
``dm_control.utils.rewards.tolerance``.
"""

from __future__ import annotations

import collections
import functools
import math
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers

from twin.config import CraneConfig, preset
from twin.model import PAPER_ORDER, home_qpos, to_xml
from twin.wind import NoWind, Wind

_PAPER_INDEX = np.array(PAPER_ORDER)
#: dm_control's gaussian tolerance at value 0.1 on the margin, written out: it runs every step.
_GAUSS_SCALE = math.sqrt(-2.0 * math.log(0.1))


def _tolerance(x: float, bound: float, margin: float) -> float:
    """1 inside ``bound``, gaussian fall-off to 0.1 at ``bound + margin``."""
    if x <= bound:
        return 1.0
    return math.exp(-0.5 * ((x - bound) / margin * _GAUSS_SCALE) ** 2)

SUITE = containers.TaggedTasks()

#: Default episode lengths [s].
HOLD_TIME = 10.0
TRANSFER_TIME = 20.0
#: The paper's experiment: a 1.5 m trolley move (Sec. 6.3).
TRANSFER_DISTANCE = 1.5


class Physics(dm_mujoco.Physics):
    """MuJoCo physics of the crane with accessors in the paper's coordinates."""

    def travel(self) -> float:
        return float(self.named.data.qpos["travel"][0])

    def traverse(self) -> float:
        return float(self.named.data.qpos["traverse"][0])

    def rope_length(self) -> float:
        return float(self.named.data.qpos["hoist"][0])

    def sway(self) -> np.ndarray:
        """(theta_x, theta_y) [rad]."""
        return np.array([self.named.data.qpos["sway_x"][0], self.named.data.qpos["sway_y"][0]])

    def q(self) -> np.ndarray:
        """Generalised coordinates (x, y, l, theta_x, theta_y) of Eqs. 1-3."""
        return self.data.qpos[_PAPER_INDEX]

    def q_dot(self) -> np.ndarray:
        """Their rates (x_dot, y_dot, l_dot, theta_x_dot, theta_y_dot)."""
        return self.data.qvel[_PAPER_INDEX]

    def set_q(self, q, q_dot=None) -> None:
        """Place the crane at paper coordinates q (and rates); recomputes kinematics."""
        self.data.qpos[_PAPER_INDEX] = q
        self.data.qvel[_PAPER_INDEX] = 0.0 if q_dot is None else q_dot
        self.forward()

    def applied_force(self) -> np.ndarray:
        """(f_x, f_y, f_l) [N] the actuators applied in the last step, after saturation."""
        return self.data.actuator_force.copy()

    def container_position(self) -> np.ndarray:
        """World position of the container's geometric centre [m]."""
        return self.named.data.site_xpos["container_center"].copy()

    def rope_end(self) -> np.ndarray:
        """World position of the rope's lower end (the load point of Eqs. 1-3) [m]."""
        return self.named.data.site_xpos["rope_end"].copy()

    def pivot(self) -> np.ndarray:
        """World position of the rope's upper end on the trolley [m]."""
        return self.named.data.site_xpos["rope_top"].copy()

    def set_wind(self, force) -> None:
        """Apply a world-frame force [N] at the container's centre of mass."""
        # By id, not by name: this runs every control step and named indexing costs ~10 us.
        self.data.xfrc_applied[self._container_id, :3] = force

    def wind(self) -> np.ndarray:
        return self.data.xfrc_applied[self._container_id, :3].copy()

    @functools.cached_property
    def _container_id(self) -> int:
        return self.model.name2id("container", "body")


def make_physics(cfg: CraneConfig) -> Physics:
    xml, assets = to_xml(cfg)
    return Physics.from_xml_string(xml, assets=assets)


class CraneTask(base.Task):
    """Common episode logic: start pose, optional initial sway, wind, observations, reward."""

    def __init__(
        self,
        cfg: CraneConfig,
        *,
        start: tuple[float, float, float],
        target: tuple[float, float, float],
        initial_sway_deg: tuple[float, float] = (0.0, 0.0),
        wind: Wind | NoWind = NoWind(),
        sensor_noise: tuple[float, float] = (0.0, 0.0),
        random=None,
    ):
        self.cfg = cfg
        self.start = np.asarray(start, dtype=float)
        self.target = np.asarray(target, dtype=float)
        self.initial_sway_deg = initial_sway_deg
        self.wind = wind
        if any(not (s >= 0) for s in sensor_noise):
            raise ValueError("sensor_noise: standard deviations must be >= 0")
        self.sensor_noise = tuple(float(s) for s in sensor_noise)
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics) -> None:
        # Initial sway is drawn uniformly in +-initial_sway_deg per axis from the task's seed.
        amp = np.radians(self.initial_sway_deg)
        sway = self.random.uniform(-amp, amp) if np.any(amp) else np.zeros(2)
        physics.set_q(np.concatenate([self.start, sway]))
        physics.data.ctrl[:] = [0.0, 0.0, -self.cfg.container.mass * self.cfg.sim.g]
        physics.set_wind(self.wind.force(0.0))
        super().initialize_episode(physics)

    def before_step(self, action, physics: Physics) -> None:
        # Wind is held over one control period (zero-order hold): its fastest harmonic, 4 omega,
        # is slow against the 100 Hz control rate.
        physics.set_wind(self.wind.force(physics.data.time))
        super().before_step(action, physics)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        q, qd = physics.q(), physics.q_dot()
        pos_std, ang_std = self.sensor_noise
        if pos_std or ang_std:
            # encoder (x, y, l) and potentiometer (sway) noise, white, from the task's seed
            q = q + self.random.normal(0.0, 1.0, 5) * (pos_std, pos_std, pos_std, ang_std, ang_std)
        obs = collections.OrderedDict()
        obs["position"] = q[:3]
        obs["sway"] = q[3:]
        obs["velocity"] = qd
        obs["target"] = self.target.copy()
        obs["time"] = np.array([physics.data.time])
        return obs

    def get_reward(self, physics: Physics) -> float:
        q = physics.q()
        err = math.dist(q[:3], self.target)
        sway = math.degrees(math.hypot(q[3], q[4]))
        return _tolerance(err, 0.005, 0.5) * _tolerance(sway, 0.1, 5.0)


def _environment(task: CraneTask, cfg: CraneConfig, time_limit: float, environment_kwargs):
    physics = make_physics(cfg)
    return control.Environment(
        physics,
        task,
        time_limit=time_limit,
        control_timestep=cfg.sim.control_period,
        **(environment_kwargs or {}),
    )


def _home(cfg: CraneConfig) -> tuple[float, float, float]:
    x0, y0, _, _, l0 = home_qpos(cfg)
    return (x0, y0, l0)


@SUITE.add("benchmarking")
def hold(config=None, time_limit=HOLD_TIME, random=None, environment_kwargs=None):
    """Settle an initial sway of up to +-5 deg (x) and +-2 deg (y) at the home position."""
    cfg = config or preset("paper")
    home = _home(cfg)
    task = CraneTask(cfg, start=home, target=home, initial_sway_deg=(5.0, 2.0), random=random)
    return _environment(task, cfg, time_limit, environment_kwargs)


@SUITE.add("benchmarking")
def transfer(config=None, time_limit=TRANSFER_TIME, random=None, environment_kwargs=None,
             distance=TRANSFER_DISTANCE, sensor_noise=(0.0, 0.0)):
    """The paper's experiment: move the 10 kg container 1.5 m along x and stop it still.

    The container starts at rest within +-0.2 deg of hanging straight (seeded).
    """
    cfg = config or preset("paper")
    start = _home(cfg)
    target = (start[0] + distance, start[1], start[2])
    task = CraneTask(cfg, start=start, target=target, initial_sway_deg=(0.2, 0.2),
                     sensor_noise=sensor_noise, random=random)
    return _environment(task, cfg, time_limit, environment_kwargs)


@SUITE.add("benchmarking")
def transfer_wind(config=None, time_limit=TRANSFER_TIME, random=None, environment_kwargs=None,
                  wind=None, distance=TRANSFER_DISTANCE, sensor_noise=(0.0, 0.0)):
    """The 1.5 m move with the 15 kg container under Eq. 21 wind (Sec. 5, Table 5)."""
    cfg = (config or preset("paper")).with_overrides(container={"mass": 15.0})
    start = _home(cfg)
    target = (start[0] + distance, start[1], start[2])
    task = CraneTask(cfg, start=start, target=target, initial_sway_deg=(0.2, 0.2),
                     wind=wind or Wind(), sensor_noise=sensor_noise, random=random)
    return _environment(task, cfg, time_limit, environment_kwargs)


def task_names() -> list[str]:
    return list(SUITE.keys())


def load(task_name: str, config: CraneConfig | None = None, seed: int | None = 0, **kwargs):
    """Build the environment of a named task with a seeded random state."""
    if task_name not in SUITE:
        from twin.errors import UserError

        raise UserError(f"unknown task '{task_name}'; choose one of: {', '.join(SUITE)}")
    return SUITE[task_name](config=config, random=np.random.RandomState(seed), **kwargs)


# Registers `yard_transfer` (it builds on the classes above).
from twin import scenarios, yard_task  # noqa: E402,F401
