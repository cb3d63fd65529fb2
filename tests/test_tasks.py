"""Every registered task, suite style: specs, determinism, named components, wind."""

import math

import numpy as np
import pytest

from twin import crane
from twin.wind import Wind, wind_force

TASKS = crane.task_names()


def test_registry_has_the_issue_tasks():
    assert {"hold", "transfer", "transfer_wind", "yard_transfer", "scenario_transfer"} <= set(TASKS)
    tagged = (set(crane.SUITE.tagged("benchmarking")) | set(crane.SUITE.tagged("yard"))
              | set(crane.SUITE.tagged("robustness")))
    assert tagged == set(TASKS)


def _rollout(env, steps, action):
    ts = env.reset()
    obs = [ts.observation]
    rewards = []
    for _ in range(steps):
        ts = env.step(action)
        obs.append(ts.observation)
        rewards.append(ts.reward)
    return obs, rewards


@pytest.mark.parametrize("task", TASKS)
def test_specs_and_observations(task):
    env = crane.load(task, seed=0)
    spec = env.action_spec()
    assert spec.shape == (3,)
    assert np.all(spec.minimum < 0) and np.all(spec.maximum > 0)
    obs_spec = env.observation_spec()
    extra = ["reference"] if task == "yard_transfer" else []
    assert list(obs_spec) == ["position", "sway", "velocity", "target", "time", *extra]
    ts = env.reset()
    for name, s in obs_spec.items():
        assert ts.observation[name].shape == s.shape, name
    assert env.control_timestep() == pytest.approx(env.task.cfg.sim.control_period)


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_episode_other_seed_other_episode(task):
    hold = np.array([0.0, 0.0, -env_mass(task) * 9.8])
    a, ra = _rollout(crane.load(task, seed=7), 50, hold)
    b, rb = _rollout(crane.load(task, seed=7), 50, hold)
    c, _ = _rollout(crane.load(task, seed=8), 50, hold)
    for x, y in zip(a, b):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])
    assert ra == rb
    if task != "yard_transfer":  # a yard move starts at rest on its stack: nothing to draw
        assert not np.array_equal(a[0]["sway"], c[0]["sway"])


def env_mass(task):
    return crane.load(task, seed=0).task.cfg.container.mass


@pytest.mark.parametrize("task", TASKS)
def test_reward_in_unit_interval_and_named_components(task):
    env = crane.load(task, seed=0)
    _, rewards = _rollout(env, 20, np.array([0.0, 0.0, -env_mass(task) * 9.8]))
    assert all(0.0 <= r <= 1.0 for r in rewards)
    physics = env.physics
    assert physics.named.data.qpos["hoist"][0] == pytest.approx(physics.rope_length())
    assert physics.named.model.actuator_ctrlrange["f_l"][1] == env.task.cfg.limits.f_l


def test_hold_starts_swinging_and_transfer_targets_1_5_m():
    hold = crane.load("hold", seed=1).reset().observation
    assert 0.01 < np.degrees(np.abs(hold["sway"])).max() <= 5.0
    tr = crane.load("transfer", seed=1).reset().observation
    assert tr["target"][0] - tr["position"][0] == pytest.approx(1.5)


def test_transfer_wind_has_15kg_and_eq21_wind_on_the_container():
    env = crane.load("transfer_wind", seed=0)
    assert env.task.cfg.container.mass == 15.0
    wind = env.task.wind
    env.reset()
    hold = np.array([0.0, 0.0, -15.0 * 9.8])
    for _ in range(137):
        t = env.physics.data.time
        env.step(hold)
        expected = wind_force(t, wind.p, wind.omega)
        assert env.physics.wind()[0] == pytest.approx(expected)
    assert abs(env.physics.wind()[0]) > 0


def test_wind_is_eq_21():
    w = Wind(p=2.0, omega=0.5)
    t = 1.3
    expected = 2.0 * (3 * math.sin(0.5 * t) + 7 * math.sin(1.0 * t) + 5 * math.sin(1.5 * t)
                      + 4 * math.sin(2.0 * t))
    assert w.force(t) == pytest.approx((expected, 0.0, 0.0))
    assert Wind(direction=(0.0, 2.0)).force(0.4)[1] == pytest.approx(wind_force(0.4, 0.005, 1.0))


def test_unknown_task_is_a_user_error():
    from twin.errors import UserError

    with pytest.raises(UserError, match="unknown task 'lift'"):
        crane.load("lift")
