"""Shared fixtures. Tests run real MuJoCo physics, real dm-control tasks and real MCAP files."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from twin.config import preset  # noqa: E402


@pytest.fixture
def paper():
    return preset("paper")


@pytest.fixture
def undamped_point_mass(paper):
    """Sec. 2 assumptions with every damping off: the setting of the energy and period tests."""
    return paper.with_overrides(point_mass=True, damping={"D_x": 0, "D_y": 0, "D_l": 0, "sway": 0})


def hold_rope_rigid(physics, l0: float, stiffness: float = 1e5) -> None:
    """Hold the rope at l0 with a stiff, conservative joint spring (Eq. 11 takes l constant).

    A spring, not a servo: it stores energy instead of dissipating it, so the energy test still
    sees a conservative system. 1e5 N/m stretches 1e-5 m under the swing's tension change.
    """
    model = physics.model
    hoist = model.name2id("hoist", "joint")
    model.jnt_stiffness[hoist] = stiffness
    model.qpos_spring[model.jnt_qposadr[hoist]] = l0
