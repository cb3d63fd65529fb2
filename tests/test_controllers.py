"""Controllers on the twin and on the linear model: the PID settles, shapers cancel swing, LQR."""

import math

import numpy as np
import pytest

import controllers
from controllers.lqr import NominalSwing, axis_model, discretise, lqr_gain
from controllers.pid2dof import GAIN_NAMES, IncrementalLoop, LoopGains, TwoDofGains
from controllers.shaping import ShapedProfile, zv_shaper, zvd_shaper
from controllers.trajectory import Trapezoid, min_transfer_time
from twin import crane, metrics, runner
from twin.config import preset


def _episode(task, name, cfg=None, config=None):
    env = crane.load(task, cfg, seed=0)
    ts = env.reset()
    ctrl = controllers.make(name, config)
    ctrl.reset(ts.observation, runner.plant_info(env.task.cfg))
    t, x, th = [0.0], [env.physics.travel()], [env.physics.sway()[0]]
    while not ts.last():
        ts = env.step(ctrl(ts.observation))
        t.append(env.physics.data.time)
        x.append(env.physics.travel())
        th.append(env.physics.sway()[0])
    p = runner.plant_info(env.task.cfg)
    return metrics.transfer_metrics(t, x, th, env.task.target[0], x[0], v_max=p.v_max, a_max=p.a_max)


def test_fixed_gain_pid_settles_the_paper_move():
    m = _episode("transfer", "pid")
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 11.0
    assert abs(m["position_error_m"]) < 0.002


def test_pid_gains_are_sample_time_independent():
    slow = preset("paper").with_overrides(sim={"control_period": 0.02})
    fast = _episode("transfer", "pid")["settling_time_s"]
    coarse = _episode("transfer", "pid", cfg=slow)["settling_time_s"]
    assert coarse == pytest.approx(fast, rel=0.1)


def test_eq22_increments_sum_to_the_positional_2dof_pid():
    """Summed Eq. 22 increments equal Eq. 20 in positional form (same start, rest before)."""
    rng = np.random.default_rng(0)
    T, g = 0.01, LoopGains(kp=3.0, ki=2.0, kd=0.5, alpha=0.3, beta=0.7)
    r = np.cumsum(rng.normal(0, 0.1, 300))
    y = np.cumsum(rng.normal(0, 0.1, 300))
    e = r - y
    loop = IncrementalLoop(e[0], y[0])
    u = sum(loop.increment(g, e[k], y[k], T) for k in range(1, 300))
    n = 299
    p_part = g.kp * (((1 - g.alpha) * e[n] - g.alpha * y[n]) - ((1 - g.alpha) * e[0] - g.alpha * y[0]))
    i_part = g.ki * T * e[1:].sum()
    d_part = g.kd / T * ((1 - g.beta) * (e[n] - e[n - 1]) - g.beta * (y[n] - y[n - 1]))
    assert u == pytest.approx(p_part + i_part + d_part, rel=1e-12)
    # the proportional action is Kp ((1 - alpha) r - y): alpha weights the setpoint (Eq. 20)
    assert (1 - g.alpha) * e[n] - g.alpha * y[n] == pytest.approx((1 - g.alpha) * r[n] - y[n])


def test_gain_vector_round_trip_and_shape_errors():
    g = TwoDofGains()
    assert len(GAIN_NAMES) == 15 and TwoDofGains.from_vector(g.vector()) == g
    with pytest.raises(controllers.ControllerConfigError, match="15 numbers"):
        TwoDofGains.from_vector(np.ones(14))


def _residual_swing(profile, L, g=9.8):
    """Exact swing of L theta'' + g theta = -a(t) after the profile ends: amplitude [rad]."""
    swing = NominalSwing(profile, L, g)
    end = profile.breakpoints()[-1]
    swing.advance(-1.0, end + 0.5)
    return math.hypot(swing.theta, swing.omega / swing.w)


@pytest.mark.parametrize("shaper", [zv_shaper, zvd_shaper])
def test_shapers_cancel_residual_swing_on_the_linear_model(shaper):
    L = 1.0
    base = Trapezoid(0.5, 2.0, 0.5, 0.5)
    unshaped = _residual_swing(base, L)
    amps, times = shaper(math.sqrt(9.8 / L))
    shaped = _residual_swing(ShapedProfile(base, amps, times), L)
    assert unshaped > 1e-2  # the plain time-optimal move leaves ~3 deg of swing
    assert shaped < 1e-12  # numerical precision
    assert amps.sum() == pytest.approx(1.0) and np.all(amps > 0)


def test_zvd_is_more_robust_to_a_wrong_rope_length():
    base = Trapezoid(0.5, 2.0, 0.5, 0.5)
    w_design = math.sqrt(9.8 / 1.0)
    zv = _residual_swing(ShapedProfile(base, *zv_shaper(w_design)), 1.15)
    zvd = _residual_swing(ShapedProfile(base, *zvd_shaper(w_design)), 1.15)
    assert zvd < 0.3 * zv


def test_lqr_closed_loop_is_stable():
    A, B = discretise(*axis_model(4.2, 10.0, 5.0, 1.04, 9.8), 0.01)
    K = lqr_gain(A, B, np.diag([4000, 2000, 50, 10, 2000.0]), np.array([[0.05]]))
    assert np.all(np.abs(np.linalg.eigvals(A - B @ K)) < 1)


@pytest.mark.parametrize("name", ["zv", "zvd", "lqr"])
def test_modern_baselines_move_near_the_time_optimal_bound(name):
    m = _episode("transfer", name)
    bound = min_transfer_time(1.5, 0.5, 0.5)
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 1.6 * bound
    assert abs(m["position_error_m"]) < 0.002


def test_lqr_settles_under_wind_and_15kg():
    m = _episode("transfer_wind", "lqr")
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 1.3 * 4.0
    assert abs(m["position_error_m"]) < 0.002
