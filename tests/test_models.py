"""Every scene loads and steps under seeded noise without a MuJoCo warning (menagerie's check)."""

import mujoco
import numpy as np
import pytest

from bipedsim.model.robot import available_robots, load_robot

STEPS = 2000
NOISE = 0.1
"""Torque noise as a share of the smaller of an actuator's limit and the robot's weight times its leg
length (a URDF's placeholder limits, Bolt's 1000 N m, are no scale for a 1.25 kg robot)."""


@pytest.mark.parametrize("name", available_robots())
def test_scene_steps_without_warnings(name):
    robot = load_robot(name)
    m = robot.scene_spec().compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    d.qvel[:] = rng.normal(scale=0.1, size=m.nv)
    scale = np.minimum(np.abs(m.actuator_ctrlrange).max(axis=1), robot.mass * 9.81 * robot.leg_length)
    for _ in range(STEPS):
        d.ctrl[:] = rng.uniform(-scale, scale) * NOISE
        mujoco.mj_step(m, d)
    assert not d.warning.number.any(), dict(zip(range(len(d.warning.number)), d.warning.number))
    assert np.isfinite(d.qpos).all()


def test_every_model_folder_has_a_readme():
    for name in available_robots():
        assert (load_robot(name).directory / "README.md").is_file(), name
