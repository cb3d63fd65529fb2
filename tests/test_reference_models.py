"""The MuJoCo twin against the paper's own models (Eqs. 1-12), numbers in README."""

import math

import numpy as np
import pytest
from conftest import hold_rope_rigid

from controllers import crane_models as cm
from twin import crane


def _params(cfg):
    return cm.CraneParameters.from_mapping(cfg.paper_parameters(), D_sway=cfg.damping.sway)


def _swing_period(physics, steps, axis=0):
    t, th = [], []
    for _ in range(steps):
        physics.step()
        t.append(physics.data.time)
        th.append(physics.sway()[axis])
    t, th = np.array(t), np.array(th)
    up = np.nonzero((th[:-1] < 0) & (th[1:] >= 0))[0]
    crossings = t[up] - th[up] * (t[up + 1] - t[up]) / (th[up + 1] - th[up])
    assert len(crossings) >= 5
    return float(np.mean(np.diff(crossings)))


def test_small_swing_period_matches_eqs_8_11(undamped_point_mass):
    cfg = undamped_point_mass
    physics = crane.make_physics(cfg)
    hold_rope_rigid(physics, 1.0)
    physics.set_q([1.5, 0.27, 1.0, math.radians(0.5), 0.0])
    physics.data.ctrl[:] = [0, 0, -cfg.container.mass * cfg.sim.g]
    p = _params(cfg)
    expected = 2 * math.pi / cm.natural_frequency(p.M_x, p.m, 1.0, p.g)
    measured = _swing_period(physics, 20000)
    assert measured == pytest.approx(expected, rel=0.005)
    assert measured == pytest.approx(expected, rel=1e-4)  # what we actually get: 5e-5


def test_box_container_swings_as_a_compound_pendulum(paper):
    cfg = paper.with_overrides(damping={"D_x": 0, "D_y": 0, "D_l": 0, "sway": 0})
    physics = crane.make_physics(cfg)
    hold_rope_rigid(physics, 1.0)
    physics.set_q([1.5, 0.27, 1.0, math.radians(0.5), 0.0])
    physics.data.ctrl[:] = [0, 0, -cfg.container.mass * cfg.sim.g]
    p = _params(cfg)
    expected = 2 * math.pi / cm.box_pendulum_frequency(p.M_x, p.m, 1.0, cfg.container.size, p.g)
    point = 2 * math.pi / cm.natural_frequency(p.M_x, p.m, 1.0, p.g)
    measured = _swing_period(physics, 20000)
    assert measured == pytest.approx(expected, rel=1e-3)
    assert measured > point * 1.02  # the box really is not a point mass


def test_energy_is_conserved_without_damping(undamped_point_mass):
    cfg = undamped_point_mass
    m, g, k = cfg.container.mass, cfg.sim.g, 1e5
    physics = crane.make_physics(cfg)
    hold_rope_rigid(physics, 1.0, k)
    physics.set_q([1.5, 0.27, 1.0, math.radians(10), math.radians(3)])
    physics.data.ctrl[:] = [0, 0, -m * g]
    p = _params(cfg)

    def total():
        q, qd = physics.q(), physics.q_dot()
        # hoist force -m g is a constant force: potential m g l; the rope spring 1/2 k (l - l0)^2
        return cm.energy(p, q, qd) + m * g * q[2] + 0.5 * k * (q[2] - 1.0) ** 2

    e0 = total()
    swing = m * g * 1.0 * (1 - math.cos(math.radians(10)) * math.cos(math.radians(3)))
    assert e0 == pytest.approx(swing, rel=1e-9)
    drift = 0.0
    for _ in range(20):  # 20 s
        physics.step(1000)
        drift = max(drift, abs(total() - e0) / swing)
    assert drift < 1e-3
    assert drift < 1e-5  # measured: 5e-7 with RK4 at 1 ms


def _force_history(cfg, seconds=10.0):
    m, g, period = cfg.container.mass, cfg.sim.g, cfg.sim.control_period
    t = np.arange(int(round(seconds / period))) * period
    fx = np.where(t < 1.0, 12.0, np.where(t < 2.0, -12.0, 0.0)) + 3 * np.sin(1.3 * t)
    fy = np.where((t > 3) & (t < 3.8), 3.0, np.where((t > 3.8) & (t < 4.6), -3.0, 0.0))
    fl = -m * g + np.where(t < 1.0, -2.0, np.where(t < 2.0, 2.0, 0.0)) + 0.5 * np.sin(0.7 * t)
    return np.stack([fx, fy, fl], axis=1)


def _mujoco_response(cfg, q0, forces):
    physics = crane.make_physics(cfg)
    physics.set_q(q0)
    qs = [physics.q()]
    for f in forces:
        physics.data.ctrl[:] = f
        physics.step(cfg.sim.substeps)
        qs.append(physics.q())
    return np.array(qs)


def test_point_mass_twin_matches_nonlinear_model_over_10s(paper):
    cfg = paper.with_overrides(point_mass=True)
    forces = _force_history(cfg)
    q0 = np.array([1.0, 0.27, 0.8, 0.0, 0.0])
    twin_q = _mujoco_response(cfg, q0, forces)
    _, ref_q, _ = cm.simulate_nonlinear(_params(cfg), q0, np.zeros(5), forces, cfg.sim.control_period)
    err = np.abs(twin_q - ref_q)
    assert np.degrees(np.abs(twin_q[:, 3]).max()) > 8  # a large, nonlinear swing
    assert err[:, 0].max() < 1e-5  # x [m]; measured 1.4e-7
    assert np.degrees(err[:, 3].max()) < 1e-4  # theta_x [deg]; measured 3.7e-6
    assert err[:, 1:3].max() < 1e-5 and np.degrees(err[:, 4].max()) < 1e-4


def test_linear_model_agrees_for_small_motions(paper):
    cfg = paper.with_overrides(point_mass=True)
    small = _force_history(cfg) * [0.05, 0.05, 0.0]
    small[:, 2] = -cfg.container.mass * cfg.sim.g  # hold l: Eq. 10 then stays at rest
    q0 = np.array([1.0, 0.27, 1.0, 0.0, 0.0])
    twin_q = _mujoco_response(cfg, q0, small)
    A, B, c = cm.linear_state_space(_params(cfg), 1.0)
    # exact zero-order-hold discretisation of the affine model
    period = cfg.sim.control_period
    from scipy.linalg import expm

    big = np.zeros((14, 14))
    big[:10, :10], big[:10, 10:13], big[:10, 13] = A, B, c
    phi = expm(big * period)
    s = np.concatenate([q0, np.zeros(5)])
    lin = [s[:5]]
    for f in small:
        s = phi[:10, :10] @ s + phi[:10, 10:13] @ f + phi[:10, 13]
        lin.append(s[:5])
    lin = np.array(lin)
    sway = np.abs(twin_q[:, 3]).max()
    assert 0.002 < sway < 0.02  # 0.1 - 1 deg: the linear regime
    assert np.abs(twin_q[:, 3] - lin[:, 3]).max() < 0.02 * sway
    assert np.abs(twin_q[:, 0] - lin[:, 0]).max() < 1e-3


def test_bias_acceleration_is_the_second_derivative_of_eqs_1_3():
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.array([0.3, -0.2, 0.9, 0.4, -0.3]) + rng.normal(0, 0.1, 5)
        qd = rng.normal(0, 1.0, 5)
        h = 1e-5
        p_plus = cm.load_position(q + h * qd)
        p_minus = cm.load_position(q - h * qd)
        second = (p_plus - 2 * cm.load_position(q) + p_minus) / h**2
        assert np.allclose(second, cm.load_bias_acceleration(q, qd), atol=1e-4)
        fd_jac = np.stack([(cm.load_position(q + h * e) - cm.load_position(q - h * e)) / (2 * h)
                           for e in np.eye(5)], axis=1)
        assert np.allclose(fd_jac, cm.load_jacobian(q), atol=1e-8)


def test_natural_frequency_formula():
    assert cm.natural_frequency(4.2, 10.0, 1.0, 9.8) == pytest.approx(math.sqrt(14.2 * 9.8 / 4.2))
    # a massive trolley leaves the simple pendulum
    assert cm.natural_frequency(1e9, 10.0, 1.0, 9.8) == pytest.approx(math.sqrt(9.8), rel=1e-6)
