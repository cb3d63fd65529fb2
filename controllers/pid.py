"""Hand-tuned PID with sway feedback: the baseline controller of the twin.

Per axis (travel x and traverse y) the force is

    f = m_tot a_ref + Kp (r - p) + Ki int(r - p) + Kd (r_dot - p_dot) + K_sway theta + D_sway theta_dot

with r a trapezoidal reference under the rig's v_max, a_max (so the loop never asks for more
than the rig can do), m_tot = M + m the moved mass (feed-forward of Eq. 8's inertia) and
positive sway gains: accelerating towards the load's swing side removes swing energy (Eq. 11,
theta_ddot = -(g theta + x_ddot) / l). The hoist holds the rope length with a PID and the
gravity feed-forward -m g of Eq. 10. Integrators stop while the output saturates
(conditional-integration anti-windup).

This is not the paper's 2-DOF PID (Eq. 20/22); see the controllers issue for that one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Mapping

import numpy as np

from controllers.base import ControllerConfigError, PlantInfo, require_finite
from controllers.trajectory import Trapezoid


@dataclass(frozen=True)
class PidGains:
    """Gains in SI units: N/m, N/(m s), N s/m, N/rad, N s/rad."""

    kp: float = 30.0
    ki: float = 15.0
    kd: float = 30.0
    k_sway: float = 40.0
    d_sway: float = 30.0
    hoist_kp: float = 3000.0
    hoist_ki: float = 500.0
    hoist_kd: float = 400.0
    feedforward: float = 1.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "gains") -> "PidGains":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ControllerConfigError(
                f"{where}: unknown field '{unknown[0]}'; known fields: {', '.join(sorted(known))}"
            )
        require_finite(dict(data), where)
        return replace(cls(), **{k: float(v) for k, v in data.items()})


class HandTunedPid:
    """Baseline PID (name ``sway-pid``) tracking trapezoidal references; see the module docstring."""

    name = "sway-pid"

    def __init__(self, gains: PidGains | None = None):
        self.gains = gains or PidGains()
        self.reference: dict[str, float] = {}

    def config(self) -> dict[str, Any]:
        return asdict(self.gains)

    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None:
        self.plant = plant
        start = np.asarray(observation["position"], dtype=float)
        target = np.asarray(observation["target"], dtype=float)
        t0 = float(observation["time"][0])
        self._profiles = (
            Trapezoid(start[0], target[0], plant.v_max, plant.a_max, t0),
            Trapezoid(start[1], target[1], plant.v_max, plant.a_max, t0),
            Trapezoid(start[2], target[2], plant.hoist_v_max, plant.hoist_a_max, t0),
        )
        self._target = target.tolist()
        self._integral = [0.0, 0.0, 0.0]
        self._limits = (plant.f_x_max, plant.f_y_max, plant.f_l_max)
        self._masses = (plant.M_x + plant.m, plant.M_y + plant.m, plant.M_l + plant.m)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        # Plain floats, not numpy: at three axes numpy's per-call overhead would dominate.
        g, p = self.gains, self.plant
        t = float(observation["time"][0])
        pos = observation["position"].tolist()
        theta = observation["sway"].tolist()
        vel = observation["velocity"].tolist()
        kp = (g.kp, g.kp, g.hoist_kp)
        ki = (g.ki, g.ki, g.hoist_ki)
        kd = (g.kd, g.kd, g.hoist_kd)
        ref = [prof.sample(t) for prof in self._profiles]  # per axis: (r, r_dot, r_ddot)
        out = []
        for axis in range(3):
            r, r_dot, r_ddot = ref[axis]
            err = r - pos[axis]
            force = (g.feedforward * self._masses[axis] * r_ddot + kp[axis] * err
                     + ki[axis] * self._integral[axis] + kd[axis] * (r_dot - vel[axis]))
            if axis < 2:
                force += g.k_sway * theta[axis] + g.d_sway * vel[3 + axis]
            else:
                force -= p.m * p.g
            limit = self._limits[axis]
            clipped = min(max(force, -limit), limit)
            # Integrate only while unsaturated, or when the error would unwind the integrator.
            if clipped == force or (err > 0) != (force > 0):
                self._integral[axis] += err * p.control_period
            out.append(clipped)
        self.reference = {
            "x": ref[0][0], "y": ref[1][0], "l": ref[2][0],
            "theta_x": 0.0, "theta_y": 0.0,
            "x_dot": ref[0][1], "y_dot": ref[1][1], "l_dot": ref[2][1],
            "target_x": self._target[0], "target_y": self._target[1], "target_l": self._target[2],
        }
        return np.array(out)
