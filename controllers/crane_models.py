"""The paper's crane models as plain numpy/scipy: linear (Eqs. 8-12) and nonlinear (Eqs. 1-7).

They are independent of MuJoCo: model-based controllers design on them, and the tests hold the
MuJoCo twin against them. Coordinates are the paper's q = (x, y, l, theta_x, theta_y).

Two notes on the printed equations:

* Eq. 5 prints P = m g l (1 - cos theta_x cos theta_y). That differs from the load's height
  potential m g z_m = -m g l cos theta_x cos theta_y (Eq. 3) by m g l, which is not a constant
  once the rope length changes, and with it the hoist would need no force to hold the load. Eq. 10
  (the ``- m g`` term) agrees with m g z_m, and so does physics; we use m g z_m.
* Eq. 6's cross terms are garbled in the source text; we differentiate Eqs. 1-3 directly, which
  is what Eq. 6 expands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class CraneParameters:
    """Lumped parameters of Eqs. 4-12 [kg, N s/m, m/s^2]; ``D_sway`` [N m s/rad] on both hinges."""

    M_x: float
    M_y: float
    M_l: float
    m: float
    D_x: float = 0.0
    D_y: float = 0.0
    D_l: float = 0.0
    g: float = 9.8
    D_sway: float = 0.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, float], D_sway: float = 0.0) -> "CraneParameters":
        keys = ("M_x", "M_y", "M_l", "m", "D_x", "D_y", "D_l", "g")
        return cls(**{k: float(data[k]) for k in keys}, D_sway=D_sway)


# -- linear model, Eqs. 8-12 ----------------------------------------------------------------------

def natural_frequency(M: float, m: float, l: float, g: float = 9.8) -> float:
    """Small-swing angular frequency of Eqs. 8+11 with the trolley free and undamped.

    omega^2 = (M + m) g / (M l)  [rad/s]
    """
    return math.sqrt((M + m) * g / (M * l))


def box_pendulum_frequency(M: float, m: float, l: float, size: tuple[float, float, float],
                           g: float = 9.8) -> float:
    """Same as :func:`natural_frequency` for a rigid box hung at its top centre on a rope l.

    The box of full size (sx, sy, sz) swings about y with its centre c = l + sz/2 below the pivot
    and inertia I = m (sx^2 + sz^2) / 12 about its centre:
    omega^2 = m g c (M + m) / ((M + m)(m c^2 + I) - m^2 c^2)  [rad/s].
    """
    sx, _, sz = size
    c = l + sz / 2
    inertia = m * (sx**2 + sz**2) / 12
    return math.sqrt(m * g * c * (M + m) / ((M + m) * (m * c**2 + inertia) - m**2 * c**2))


def linear_state_space(p: CraneParameters, l0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised model of Eqs. 8-12 about rope length ``l0``: s_dot = A s + B u + c.

    State s = (x, y, l, theta_x, theta_y, x_dot, y_dot, l_dot, theta_x_dot, theta_y_dot),
    input u = (f_x, f_y, f_l) [N]; c carries Eq. 10's gravity term m g / (M_l + m).
    Eliminating the coupling of Eqs. 8 and 11 gives x_ddot = (f_x + m g theta_x - D_x x_dot) / M_x
    and theta_x_ddot = -(x_ddot + g theta_x) / l0; likewise for y.
    """
    A = np.zeros((10, 10))
    B = np.zeros((10, 3))
    c = np.zeros(10)
    A[:5, 5:] = np.eye(5)
    for axis, (M, D) in enumerate(((p.M_x, p.D_x), (p.M_y, p.D_y))):
        pos, ang = axis, 3 + axis
        A[5 + pos, 5 + pos] = -D / M
        A[5 + pos, ang] = p.m * p.g / M
        B[5 + pos, axis] = 1.0 / M
        A[5 + ang, 5 + pos] = D / (M * l0)
        A[5 + ang, ang] = -(M + p.m) * p.g / (M * l0)
        B[5 + ang, axis] = -1.0 / (M * l0)
    A[7, 7] = -p.D_l / (p.M_l + p.m)
    B[7, 2] = 1.0 / (p.M_l + p.m)
    c[7] = p.m * p.g / (p.M_l + p.m)
    return A, B, c


# -- nonlinear Lagrange model, Eqs. 1-7 -------------------------------------------------------------

def load_position(q: np.ndarray) -> np.ndarray:
    """Eqs. 1-3: load position relative to the trolley's (x, y, 0) frame origin, plus (x, y)."""
    x, y, l, a, b = q
    return np.array([x + l * math.sin(a) * math.cos(b), y + l * math.sin(b),
                     -l * math.cos(a) * math.cos(b)])


def load_jacobian(q: np.ndarray) -> np.ndarray:
    """d(x_m, y_m, z_m)/dq, 3 x 5."""
    _, _, l, a, b = q
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    return np.array([
        [1.0, 0.0, sa * cb, l * ca * cb, -l * sa * sb],
        [0.0, 1.0, sb, 0.0, l * cb],
        [0.0, 0.0, -ca * cb, l * sa * cb, l * ca * sb],
    ])


def load_bias_acceleration(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """(dJ/dt) q_dot: the load acceleration at q_ddot = 0 (centripetal and Coriolis parts)."""
    _, _, l, a, b = q
    _, _, ld, ad, bd = qd
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    return np.array([
        2 * ld * ca * cb * ad - 2 * ld * sa * sb * bd - l * sa * cb * (ad**2 + bd**2)
        - 2 * l * ca * sb * ad * bd,
        2 * ld * cb * bd - l * sb * bd**2,
        2 * ld * sa * cb * ad + 2 * ld * ca * sb * bd + l * ca * cb * (ad**2 + bd**2)
        - 2 * l * sa * sb * ad * bd,
    ])


def nonlinear_acceleration(p: CraneParameters, q: np.ndarray, qd: np.ndarray, f: np.ndarray,
                           load_force: np.ndarray | None = None) -> np.ndarray:
    """q_ddot from Lagrange's equations of Eqs. 4-7 (point load, massless rope).

    (M_d + m J^T J) q_ddot = F - D q_dot - m J^T (h + g e_z) + J^T f_load, with M_d =
    diag(M_x, M_y, M_l, 0, 0), F = (f_x, f_y, f_l, 0, 0), h the bias acceleration and f_load a
    world force on the load (wind, Eq. 21).
    """
    J = load_jacobian(q)
    h = load_bias_acceleration(q, qd)
    mass = np.diag([p.M_x, p.M_y, p.M_l, 0.0, 0.0]) + p.m * J.T @ J
    damping = np.array([p.D_x, p.D_y, p.D_l, p.D_sway, p.D_sway])
    rhs = np.array([f[0], f[1], f[2], 0.0, 0.0]) - damping * qd - p.m * J.T @ (h + [0, 0, p.g])
    if load_force is not None:
        rhs += J.T @ load_force
    return np.linalg.solve(mass, rhs)


def energy(p: CraneParameters, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic plus gravitational energy, Eq. 4 and m g z_m [J]."""
    v = load_jacobian(q) @ qd
    kinetic = 0.5 * (p.M_x * qd[0] ** 2 + p.M_y * qd[1] ** 2 + p.M_l * qd[2] ** 2) + 0.5 * p.m * v @ v
    return kinetic + p.m * p.g * load_position(q)[2]


def simulate_nonlinear(
    p: CraneParameters,
    q0: np.ndarray,
    qd0: np.ndarray,
    forces: np.ndarray,
    period: float,
    load_force: Callable[[float], np.ndarray] | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the nonlinear model under a zero-order-hold force history.

    Parameters
    ----------
    forces : ndarray, shape (n, 3)
        (f_x, f_y, f_l) [N] held over each ``period`` [s].
    load_force : callable, optional
        World force on the load [N] as a function of time (held per period too).

    Returns
    -------
    t, q, qd : ndarray
        Times (n + 1,) [s] at the period boundaries and the states there, (n + 1, 5) each.
    """
    state = np.concatenate([q0, qd0]).astype(float)
    ts, qs, qds = [0.0], [state[:5].copy()], [state[5:].copy()]
    for k, f in enumerate(np.asarray(forces, dtype=float)):
        t0 = k * period
        wind = None if load_force is None else np.asarray(load_force(t0), dtype=float)

        def rhs(_t, s, f=f, wind=wind):
            return np.concatenate([s[5:], nonlinear_acceleration(p, s[:5], s[5:], f, wind)])

        sol = solve_ivp(rhs, (t0, t0 + period), state, method="DOP853", rtol=rtol, atol=atol)
        state = sol.y[:, -1]
        ts.append(t0 + period)
        qs.append(state[:5].copy())
        qds.append(state[5:].copy())
    return np.array(ts), np.array(qs), np.array(qds)
