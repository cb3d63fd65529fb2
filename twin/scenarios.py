"""Monte-Carlo scenarios of the paper's transfer (issue 6): the distribution, the sampler and
the `scenario_transfer` task that a sweep worker builds once and re-targets per episode.

The distribution (paper rig; every draw independent):

============================  ==========================  =====================================
container mass m              uniform 5 - 20 kg           Sec. 5 tests only 10 and 15 kg
initial rope length l         uniform 0.5 - 1.3 m         the rig's hoist range less 0.25 m
                                                          margin at each end
wind magnitude p (Eq. 21)     log-uniform 0.001 - 0.2 N   0.2 N leans a 5 kg box 0.5 deg
wind frequency omega (Eq. 21) uniform 0.5 - 3.0 rad/s     3 omega sweeps across the swing
move distance                 uniform 0.5 - 2.0 m         the paper's 1.5 m inside
initial sway amplitude        uniform 0 - 2 deg           drawn +-amplitude on both axes
encoder noise (x, y, l)       uniform 0 - 1 mm (std)      Table 6/7's rig: 0.5 mm
sway sensor noise             uniform 0 - 0.1 deg (std)   Table 6/7's rig: 0.05 deg
============================  ==========================  =====================================

Scenario ``i`` of seed ``S`` comes from ``SeedSequence([S, i])`` alone: the same scenario for
every controller (paired comparison) and whatever order, process or machine runs it.
Controllers are built for the nominal plant (10 kg): the sampled mass is the plant's, unknown
to them, as a load change is on a real crane; the rope length they read from the hoist encoder.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np
from dm_control.rl import control

from twin.config import CraneConfig, preset
from twin.crane import SUITE, CraneTask, _home, make_physics
from twin.wind import Wind

NOMINAL_MASS = 10.0
EPISODE_TIME = 20.0


@dataclass(frozen=True)
class Scenario:
    index: int
    seed: int
    mass_kg: float
    rope_m: float
    wind_p_n: float
    wind_omega_rad_s: float
    distance_m: float
    initial_sway_deg: float
    noise_pos_m: float
    noise_angle_deg: float
    episode_seed: int

    def as_dict(self) -> dict:
        return asdict(self)

    def config(self, base: CraneConfig | None = None) -> CraneConfig:
        return (base or preset("paper")).with_overrides(container={"mass": self.mass_kg},
                                                        rope_length=self.rope_m)

    def task_kwargs(self) -> dict:
        return {"wind": Wind(p=self.wind_p_n, omega=self.wind_omega_rad_s),
                "distance": self.distance_m, "initial_sway_deg": self.initial_sway_deg,
                "sensor_noise": (self.noise_pos_m, float(np.radians(self.noise_angle_deg)))}


def sample(seed: int, index: int) -> Scenario:
    """Scenario ``index`` of the sweep with ``seed`` (module docstring: the distribution)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))
    u = [float(v) for v in rng.random(9)]
    return Scenario(
        index=int(index), seed=int(seed),
        mass_kg=5.0 + 15.0 * u[0],
        rope_m=0.5 + 0.8 * u[1],
        wind_p_n=float(10 ** (-3.0 + math.log10(200.0) * u[2])),
        wind_omega_rad_s=0.5 + 2.5 * u[3],
        distance_m=0.5 + 1.5 * u[4],
        initial_sway_deg=2.0 * u[5],
        noise_pos_m=0.001 * u[6],
        noise_angle_deg=0.1 * u[7],
        episode_seed=int(u[8] * 2**31),
    )


def _targets(cfg: CraneConfig, distance: float):
    start = _home(cfg)
    return start, (start[0] + distance, start[1], start[2])


@SUITE.add("robustness")
def scenario_transfer(config=None, time_limit=EPISODE_TIME, random=None, environment_kwargs=None,
                      wind=None, distance=1.5, initial_sway_deg=0.2, sensor_noise=(0.0, 0.0)):
    """One Monte-Carlo scenario: a move of ``distance`` under Eq. 21 ``wind`` with the config's
    container and rope, from a sway of up to +-``initial_sway_deg`` on both axes."""
    cfg = config or preset("paper")
    start, target = _targets(cfg, distance)
    task = CraneTask(cfg, start=start, target=target,
                     initial_sway_deg=(initial_sway_deg, initial_sway_deg),
                     wind=wind or Wind(), sensor_noise=sensor_noise, random=random)
    return control.Environment(make_physics(cfg), task, time_limit=time_limit,
                               control_timestep=cfg.sim.control_period,
                               **(environment_kwargs or {}))


class ReusableTwin:
    """One compiled twin re-targeted per scenario: the container's mass and inertia are set on
    the compiled model (inertia scales with mass for a fixed box), the task's start, target,
    wind, noise and random state are replaced. ``reset`` then starts the episode as a freshly
    built ``scenario_transfer`` would (tests compare the two)."""

    def __init__(self, time_limit: float = EPISODE_TIME, base: CraneConfig | None = None):
        self.base = base or preset("paper")
        self.env = scenario_transfer(self.base, time_limit=time_limit,
                                     random=np.random.RandomState(0))
        named = self.env.physics.named.model
        self._inertia_per_kg = np.array(named.body_inertia["container"]) / self.base.container.mass

    def retarget(self, sc: Scenario) -> CraneConfig:
        cfg = sc.config(self.base)
        named = self.env.physics.named.model
        named.body_mass["container"] = sc.mass_kg
        named.body_inertia["container"] = self._inertia_per_kg * sc.mass_kg
        physics = self.env.physics
        # the constants compiled from masses (subtree masses, inverse weights) follow the new ones
        mujoco.mj_setConst(physics.model.ptr, physics.data.ptr)
        task: CraneTask = self.env.task
        kw = sc.task_kwargs()
        task.cfg = cfg
        task.start, task.target = (np.asarray(v, dtype=float) for v in _targets(cfg, sc.distance_m))
        task.wind, task.sensor_noise = kw["wind"], kw["sensor_noise"]
        task.initial_sway_deg = (sc.initial_sway_deg, sc.initial_sway_deg)
        task._random = np.random.RandomState(sc.episode_seed)
        return cfg
