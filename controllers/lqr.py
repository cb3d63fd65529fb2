"""LQR on the paper's linear model (Eqs. 8, 11), tracking a reference trajectory (beyond the paper).

Per horizontal axis the linear model with the rope at its current length l is
(x, theta, x_dot, theta_dot) plus the integral of the position error, discretised exactly (zero-
order hold at the control period). The controller is two degrees of freedom:

* feed-forward: a reference profile (``zv``: the ZV-shaped time-optimal move, the default;
  ``trapezoid``: the time-optimal move itself) and the swing it nominally causes,
  theta_r'' = -(g theta_r + a_r) / L, with the force Eq. 8 needs for it,
  f_ff = M a_r + D v_r - m g theta_r;
* feedback: the discrete LQR gain on the deviation from that nominal state, which is what
  rejects wind and model error.

The pendulum length L includes the box's own inertia (:meth:`PlantInfo.pendulum_length`).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from controllers.base import ControllerConfigError, PlantInfo
from controllers.servo import AxisServo
from controllers.shaping import ShapedProfile, zv_shaper
from controllers.trajectory import Trapezoid

DEFAULT_WEIGHTS = {"q_x": 4000.0, "q_theta": 2000.0, "q_v": 50.0, "q_omega": 10.0,
                   "q_int": 2000.0, "r": 0.05}


def axis_model(M: float, m: float, D: float, L: float, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of Eqs. 8 + 11 for one axis, state (x, theta, x_dot, theta_dot, int e).

    ``int e`` integrates (x_ref - x): its derivative is -x in deviation coordinates.
    """
    A = np.zeros((5, 5))
    B = np.zeros((5, 1))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 2], A[2, 1] = -D / M, m * g / M
    A[3, 2], A[3, 1] = D / (M * L), -(M + m) * g / (M * L)
    A[4, 0] = -1.0
    B[2, 0], B[3, 0] = 1.0 / M, -1.0 / (M * L)
    return A, B


def discretise(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation."""
    n, k = B.shape
    big = np.zeros((n + k, n + k))
    big[:n, :n], big[:n, n:] = A, B
    phi = expm(big * period)
    return phi[:n, :n], phi[:n, n:]


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Discrete-time LQR gain K of u = -K s."""
    P = solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


class NominalSwing:
    """theta_r of a pivot following the reference profile: L theta'' + g theta = -a(t).

    Integrated exactly between the profile's acceleration jumps (it is piecewise constant), so a
    shaped profile's nominal swing ends at zero to rounding, not to the sampling error that a
    zero-order hold of a(t) at the control instants would leave (~0.1 deg here).
    """

    def __init__(self, profile, L: float, g: float):
        self.profile, self.g, self.w = profile, g, math.sqrt(g / L)
        self._jumps = profile.breakpoints()
        self.theta = self.omega = 0.0

    def _coast(self, a: float, dt: float) -> None:
        th_p = -a / self.g  # particular solution for constant a
        d = self.theta - th_p
        c, s = math.cos(self.w * dt), math.sin(self.w * dt)
        self.theta = th_p + d * c + self.omega / self.w * s
        self.omega = -d * self.w * s + self.omega * c

    def advance(self, t0: float, t1: float) -> None:
        cuts = [t0] + [b for b in self._jumps if t0 < b < t1] + [t1]
        for a, b in zip(cuts[:-1], cuts[1:]):
            self._coast(self.profile.sample(0.5 * (a + b))[2], b - a)


class _Held:
    """A 'profile' whose acceleration is whatever was set last: for references that arrive one
    sample per step (the yard task's observation ``reference``)."""

    def __init__(self):
        self.a = 0.0

    def breakpoints(self) -> list[float]:
        return []

    def sample(self, t: float) -> tuple[float, float, float]:
        return 0.0, 0.0, self.a


class LqrTransfer:
    """Trajectory-tracking LQR (CLI name ``lqr``); see the module docstring.

    When the observation carries ``reference`` (x, y, l, rates, accelerations: the yard task's
    planned path), that is tracked instead of the controller's own shaped move, with the gains
    recomputed as the rope length changes. Weights are per unit of moved mass: R is divided by
    ((M + m) / 14.2 kg)^2, so a 100 t crane gets the lab rig's closed-loop bandwidth.
    """

    name = "lqr"
    #: Tracks an observation ``reference`` when the task offers one (yard moves).
    follows_reference = True

    def __init__(self, reference: str = "zv", **weights: float):
        if reference not in ("zv", "trapezoid"):
            raise ControllerConfigError(f"lqr: reference '{reference}' is not zv or trapezoid")
        unknown = sorted(set(weights) - set(DEFAULT_WEIGHTS))
        if unknown:
            raise ControllerConfigError(f"lqr gains: unknown field '{unknown[0]}'")
        self.weights = {**DEFAULT_WEIGHTS, **{k: float(v) for k, v in weights.items()}}
        for key, value in self.weights.items():
            if not (math.isfinite(value) and value > 0):
                raise ControllerConfigError(f"lqr gains: field '{key}' must be finite and > 0")
        self.reference_kind = reference
        self.reference: dict[str, float] = {}

    def config(self) -> dict[str, Any]:
        return {"reference": self.reference_kind, **self.weights}

    def reset(self, observation: Mapping[str, np.ndarray], plant: PlantInfo) -> None:
        self.plant = plant
        pos = observation["position"].tolist()
        target = observation["target"].tolist()
        t0 = float(observation["time"][0])
        T = plant.control_period
        L = plant.pendulum_length(pos[2])
        self._external = "reference" in observation
        self._gain_cache: dict[tuple[int, int], np.ndarray] = {}
        self._swing, self._profiles, self._masses = [], [], []
        for axis, (M, D) in enumerate(((plant.M_x, plant.D_x), (plant.M_y, plant.D_y))):
            if self._external:
                self._profiles.append(_Held())
            else:
                base = Trapezoid(pos[axis], target[axis], plant.v_max, plant.a_max, t0)
                if self.reference_kind == "zv":
                    amps, times = zv_shaper(math.sqrt(plant.g / L))
                    self._profiles.append(ShapedProfile(base, amps, times))
                else:
                    self._profiles.append(base)
            self._swing.append(NominalSwing(self._profiles[-1], L, plant.g))
            self._masses.append((M, D))
        self._integral = [0.0, 0.0]
        self._hoist = Trapezoid(pos[2], target[2], plant.hoist_v_max, plant.hoist_a_max, t0)
        k = (plant.M_l + plant.m) / 12.0  # the hoist servo's gains were set for 12 kg
        self._hoist_servo = AxisServo(plant.M_l + plant.m, plant.D_l, 3000.0 * k, 400.0 * k,
                                      500.0 * k, plant.f_l_max, T, bias=-plant.m * plant.g)
        self._limits = (plant.f_x_max, plant.f_y_max)
        self._target = target

    def _gain(self, axis: int, L: float) -> np.ndarray:
        """LQR gain for the pendulum length L, cached per centimetre."""
        key = (axis, int(round(L * 100)))
        if key not in self._gain_cache:
            p, w = self.plant, self.weights
            M, D = self._masses[axis]
            scale = (M + p.m) / 14.2
            Q = np.diag([w["q_x"], w["q_theta"], w["q_v"], w["q_omega"], w["q_int"]])
            R = np.array([[w["r"] / scale**2]])
            Ad, Bd = discretise(*axis_model(M, p.m, D, key[1] / 100, p.g), p.control_period)
            self._gain_cache[key] = lqr_gain(Ad, Bd, Q, R)[0]
        return self._gain_cache[key]

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        p = self.plant
        t = float(observation["time"][0])
        pos = observation["position"].tolist()
        sway = observation["sway"].tolist()
        vel = observation["velocity"].tolist()
        L = p.pendulum_length(pos[2])
        ext = observation["reference"].tolist() if self._external else None
        out, refs = [], []
        for axis in range(2):
            if ext is not None:
                r, v_r, a_r = ext[axis], ext[3 + axis], ext[6 + axis]
                self._profiles[axis].a = a_r
                self._swing[axis].w = math.sqrt(p.g / L)
            else:
                r, v_r, a_r = self._profiles[axis].sample(t)
            swing = self._swing[axis]
            M, D = self._masses[axis]
            dev = np.array([pos[axis] - r, sway[axis] - swing.theta, vel[axis] - v_r,
                            vel[3 + axis] - swing.omega, self._integral[axis]])
            f_ff = M * a_r + D * v_r - p.m * p.g * swing.theta
            f = f_ff - float(self._gain(axis, L) @ dev)
            limit = self._limits[axis]
            clipped = min(max(f, -limit), limit)
            if clipped == f:  # conditional integration: no windup at the force limit
                self._integral[axis] += (r - pos[axis]) * p.control_period
            swing.advance(t, t + p.control_period)
            out.append(clipped)
            refs.append((r, v_r, swing.theta))
        r_l, v_l, a_l = (ext[2], ext[5], ext[8]) if ext is not None else self._hoist.sample(t)
        out.append(self._hoist_servo.force(r_l, v_l, a_l, pos[2], vel[2]))
        self.reference = {
            "x": refs[0][0], "y": refs[1][0], "l": r_l, "theta_x": refs[0][2], "theta_y": refs[1][2],
            "x_dot": refs[0][1], "y_dot": refs[1][1], "l_dot": v_l,
            "target_x": self._target[0], "target_y": self._target[1], "target_l": self._target[2],
        }
        return np.array(out)
