"""Input shaping baselines (beyond the paper): ZV and ZVD shapers on a time-optimal profile.

The trolley's time-optimal rest-to-rest profile (bang-coast-bang under v_max, a_max) is
convolved with a shaper's impulse train tuned to the load's swing frequency, taken from the
rope length (and the container's own inertia when it is a box: the pendulum length of
:meth:`PlantInfo.pendulum_length`). The trolley then tracks the shaped profile by force-level
feedback linearisation of Eq. 8: f = M a_ref + D v_ref - T sin(theta) + PD, where T ~ m g is
the rope's pull, so the load sees the shaped acceleration and stops without residual swing.
Shapers keep v_max and a_max: their impulses are positive and sum to 1.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from controllers.base import ControllerConfigError, PlantInfo
from controllers.servo import AxisServo
from controllers.trajectory import Trapezoid


def zv_shaper(omega: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Zero-vibration shaper: amplitudes and times [s] of two impulses.

    Parameters
    ----------
    omega : float
        Undamped natural frequency of the swing [rad/s].
    zeta : float
        Damping ratio [-], 0 <= zeta < 1.

    Returns
    -------
    amplitudes, times : ndarray
        A = (1, K) / (1 + K) at t = (0, pi / omega_d), K = exp(-zeta pi / sqrt(1 - zeta^2)).
    """
    wd = omega * math.sqrt(1 - zeta**2)
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    return np.array([1.0, k]) / (1 + k), np.array([0.0, math.pi / wd])


def zvd_shaper(omega: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Zero-vibration-derivative shaper: three impulses (1, 2K, K^2)/(1+K)^2 at 0, T/2, T."""
    wd = omega * math.sqrt(1 - zeta**2)
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    return np.array([1.0, 2 * k, k * k]) / (1 + k) ** 2, np.array([0.0, 1.0, 2.0]) * math.pi / wd


SHAPERS = {"zv": zv_shaper, "zvd": zvd_shaper}


class ShapedProfile:
    """A trapezoid convolved with an impulse train: sample(t) -> (pos, vel, acc)."""

    def __init__(self, base: Trapezoid, amplitudes: np.ndarray, times: np.ndarray):
        self.base, self.amplitudes, self.times = base, amplitudes, times

    @property
    def duration(self) -> float:
        return self.base.duration + float(self.times[-1])

    def breakpoints(self) -> list[float]:
        """Times [s] where the shaped acceleration jumps (piecewise constant in between)."""
        return sorted(b + d for d in self.times for b in self.base.breakpoints())

    def sample(self, t: float) -> tuple[float, float, float]:
        p = v = a = 0.0
        for amp, delay in zip(self.amplitudes, self.times):
            bp, bv, ba = self.base.sample(t - delay)
            p += amp * bp
            v += amp * bv
            a += amp * ba
        return p, v, a


class ShapedTransfer:
    """Trolley on a ZV/ZVD-shaped time-optimal profile (CLI names ``zv``, ``zvd``)."""

    def __init__(self, shaper: str = "zv", kp: float = 400.0, kd: float = 80.0, zeta: float = 0.0):
        if shaper not in SHAPERS:
            raise ControllerConfigError(f"shaper: '{shaper}' is not one of {', '.join(SHAPERS)}")
        for key, value in (("kp", kp), ("kd", kd), ("zeta", zeta)):
            if not math.isfinite(value) or value < 0:
                raise ControllerConfigError(f"{shaper} gains: field '{key}' must be finite and >= 0")
        if zeta >= 1:
            raise ControllerConfigError(f"{shaper} gains: field 'zeta' must be below 1")
        self.name = shaper
        self.shaper, self.kp, self.kd, self.zeta = shaper, kp, kd, zeta
        self.reference: dict[str, float] = {}

    def config(self) -> dict[str, Any]:
        return {"shaper": self.shaper, "kp": self.kp, "kd": self.kd, "zeta": self.zeta}

    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None:
        self.plant = plant
        pos = observation["position"].tolist()
        target = observation["target"].tolist()
        t0 = float(observation["time"][0])
        self.omega = math.sqrt(plant.g / plant.pendulum_length(pos[2]))
        amps, times = SHAPERS[self.shaper](self.omega, self.zeta)
        self._profiles = [
            ShapedProfile(Trapezoid(pos[i], target[i], plant.v_max, plant.a_max, t0), amps, times)
            for i in range(2)
        ]
        self._hoist = Trapezoid(pos[2], target[2], plant.hoist_v_max, plant.hoist_a_max, t0)
        T = plant.control_period
        self._servos = [
            AxisServo(plant.M_x, plant.D_x, self.kp, self.kd, 0.0, plant.f_x_max, T),
            AxisServo(plant.M_y, plant.D_y, self.kp, self.kd, 0.0, plant.f_y_max, T),
            AxisServo(plant.M_l + plant.m, plant.D_l, 3000.0, 400.0, 500.0, plant.f_l_max, T,
                      bias=-plant.m * plant.g),
        ]
        self._target = target

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        t = float(observation["time"][0])
        pos = observation["position"].tolist()
        sway = observation["sway"].tolist()
        vel = observation["velocity"].tolist()
        tension = self.plant.m * self.plant.g
        refs = [prof.sample(t) for prof in self._profiles] + [self._hoist.sample(t)]
        out = []
        for axis, (servo, (r, v_ref, a_ref)) in enumerate(zip(self._servos, refs)):
            # The rope pulls the trolley towards the load with T sin(theta): cancel it.
            extra = -tension * math.sin(sway[axis]) if axis < 2 else 0.0
            out.append(servo.force(r, v_ref, a_ref, pos[axis], vel[axis], extra))
        self.reference = {
            "x": refs[0][0], "y": refs[1][0], "l": refs[2][0], "theta_x": 0.0, "theta_y": 0.0,
            "x_dot": refs[0][1], "y_dot": refs[1][1], "l_dot": refs[2][1],
            "target_x": self._target[0], "target_y": self._target[1], "target_l": self._target[2],
        }
        return np.array(out)
