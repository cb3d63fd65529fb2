"""The MJCF model: it compiles and steps without warnings, and its joints are the paper's q."""

import math

import mujoco
import numpy as np
import pytest

from controllers.crane_models import load_position
from twin import crane, model
from twin.config import preset


@pytest.mark.parametrize("point_mass", [False, True])
@pytest.mark.parametrize("preset_name", ["paper", "paper-15kg"])
def test_every_scene_steps_without_warnings(preset_name, point_mass):
    cfg = preset(preset_name).with_overrides(point_mass=point_mass)
    physics = crane.make_physics(cfg)
    mj_model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("home").id)
    for _ in range(2000):
        mujoco.mj_step(mj_model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


def test_raw_scene_file_loads_with_home_keyframe():
    m = mujoco.MjModel.from_xml_path(str(model.SCENE_XML))
    assert [m.joint(i).name for i in range(m.njnt)] == list(model.JOINTS)
    assert m.nkey == 1 and m.key(0).name == "home"
    assert [m.actuator(i).name for i in range(m.nu)] == ["f_x", "f_y", "f_l"]


def test_home_keyframe_holds_the_load_at_rest(paper):
    physics = crane.make_physics(paper)
    mujoco.mj_resetDataKeyframe(physics.model.ptr, physics.data.ptr, 0)
    q0 = physics.q()
    physics.step(1000)
    # The hoist holds -m g; the rest is the trolley's own damping: nothing should move.
    assert np.allclose(physics.q(), q0, atol=1e-6)


@pytest.mark.parametrize("q", [
    (1.0, 0.27, 1.0, 0.0, 0.0),
    (2.0, 0.20, 0.6, 0.3, 0.0),
    (1.5, 0.30, 1.2, -0.2, 0.25),
])
def test_joint_chain_is_eqs_1_to_3(paper, q):
    physics = crane.make_physics(paper)
    physics.set_q(np.array(q))
    rel = physics.rope_end() - physics.pivot()
    expected = load_position(np.array(q)) - np.array([q[0], q[1], 0.0])
    assert np.allclose(rel, expected, atol=1e-12)
    assert physics.rope_length() == pytest.approx(q[2])


def test_config_numbers_reach_the_model(paper):
    cfg = paper.with_overrides(masses={"drive_x": 1.5, "trolley": 5.0},
                               damping={"D_x": 7.0, "D_l": 3.0}, limits={"f_x": 25.0})
    m = crane.make_physics(cfg).model
    assert m.dof_damping[0] == 7.0 and m.dof_damping[4] == 3.0
    assert m.dof_armature[0] == 1.5 and m.dof_armature[4] == cfg.masses.drive_l
    assert m.body_mass[m.name2id("trolley", "body")] == 5.0
    assert tuple(m.actuator_ctrlrange[0]) == (-25.0, 25.0)
    assert m.opt.timestep == cfg.sim.timestep


def test_point_mass_puts_all_mass_at_the_rope_end(paper):
    m = crane.make_physics(paper.with_overrides(point_mass=True)).model
    body = m.name2id("container", "body")
    assert m.body_mass[body] == paper.container.mass
    assert np.allclose(m.body_ipos[body], 0.0)
    assert np.all(m.body_inertia[body] <= model.POINT_MASS_INERTIA)


def test_box_container_has_its_real_inertia(paper):
    m = crane.make_physics(paper).model
    body = m.name2id("container", "body")
    sx, sy, sz = paper.container.size
    mass = paper.container.mass
    expected = sorted([mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12,
                       mass * (sx**2 + sy**2) / 12])
    assert np.allclose(sorted(m.body_inertia[body]), expected, rtol=1e-9)
    assert m.body_ipos[body][2] == pytest.approx(-sz / 2)


def test_actuators_saturate_at_the_force_limits(paper):
    physics = crane.make_physics(paper)
    physics.data.ctrl[:] = [1e6, -1e6, 1e6]
    physics.step()
    assert np.allclose(physics.applied_force(), [paper.limits.f_x, -paper.limits.f_y, paper.limits.f_l])
    assert math.isclose(abs(physics.applied_force()[0]), 40.0)
