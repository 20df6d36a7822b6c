"""Pushes act in their step only; a mismatched body, lagging and limited motors and noisy, delayed
sensors change what they say; and `stress` finds what a walker survives."""

import json
import math

import mujoco
import numpy as np
import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.engines.mujoco.disturbances import Sensing
from bipedsim.model.robot import load_robot
from bipedsim.scenario import load_scenario


def _pre_impacts(overrides: list[str], steps: int) -> np.ndarray:
    return np.array([r.pre_impact for r in runner.run(load_scenario("compass3d-divider", overrides), steps).result.steps])


def test_a_push_changes_the_walk_from_its_step_on_and_by_its_direction():
    steps = 8
    calm = _pre_impacts([], steps)
    push = ["disturbances.push.impulse_Ns=10", "disturbances.push.step=4"]
    forward = _pre_impacts(push, steps)
    lateral = _pre_impacts(push + ["disturbances.push.direction_deg=90"], steps)
    assert np.array_equal(calm[:4], forward[:4])  # steps 0-3 end before the push acts in step 4
    assert np.abs(forward[4] - calm[4]).max() > 1e-3 and np.abs(lateral[4] - calm[4]).max() > 1e-3
    assert np.abs(forward[4] - lateral[4]).max() > 1e-3


def test_a_torso_push_on_a_robot_without_a_torso_is_an_input_error(capsys):
    assert main(["run", "compass3d-divider", "--set", "disturbances.push.impulse_Ns=1",
                 "--set", "disturbances.push.target=torso"]) == 2
    assert "key 'disturbances.push.target': robot 'compass3d_divider' has no torso site" in capsys.readouterr().err


def test_stress_bisects_between_the_last_survived_and_the_first_failed_push(tmp_path, capsys):
    out = tmp_path / "stress.json"
    assert main(["stress", "compass3d-divider", "push_backward", "--values", "2", "400", "--steps", "40",
                 "--at-step", "6", "--bisections", "2", "--workers", "1", "--json", str(out),
                 "--quiet"]) == 0
    result = json.loads(out.read_text())
    small, large = result["rows"]
    assert small["survived"] and small["reconverged_after_steps"] is not None and not large["survived"]
    assert [r["value"] for r in result["bisection"]][0] == 201.0
    assert small["value"] <= result["largest_survived"] < result["first_failed"] <= 400
    assert "largest survived" in capsys.readouterr().out


def test_stress_refuses_a_push_that_is_not_positive(capsys):
    assert main(["stress", "compass3d-divider", "push_lateral", "--values", "0"]) == 2
    assert "expected positive magnitudes (N s)" in capsys.readouterr().err


# ------------------------------------------------------------------ the robot, its motors, its sensors
def _plant(overrides: list[str], name: str = "atrias8-shs"):
    """The MuJoCo loop of a disturbed run of scenario `name`."""
    return runner.setup(load_scenario(name, overrides)).simulation(disturbed=True)


def test_a_mismatch_changes_the_simulated_body_and_not_the_controllers_model():
    nominal = _plant([])
    sim = _plant(["disturbances.mismatch.target=torso", "disturbances.mismatch.mass_scale=1.5",
                  "disturbances.mismatch.inertia_scale=2", "disturbances.mismatch.com_offset_m=[0.0, 0.01, 0.02]"])
    torso = int(sim.model.site_bodyid[sim.ids.torso_site])
    assert sim.model.body_mass[torso] == 1.5 * nominal.model.body_mass[torso]
    assert np.allclose(sim.model.body_inertia[torso], 2 * nominal.model.body_inertia[torso])
    assert np.allclose(sim.model.body_ipos[torso], nominal.model.body_ipos[torso] + [0.0, 0.01, 0.02])
    assert sim.model.body_subtreemass[0] == pytest.approx(nominal.model.body_subtreemass[0]
                                                          + 0.5 * nominal.model.body_mass[torso])
    assert sim.controller.robot.mass == pytest.approx(nominal.model.body_subtreemass[0])  # the file's, in Pinocchio


def test_a_heavier_torso_changes_the_walk_from_its_first_step():
    calm = _pre_impacts([], 2)
    heavy = _pre_impacts(["disturbances.mismatch.mass_scale=1.3"], 2)
    assert np.abs(heavy[0] - calm[0]).max() > 1e-3


def test_the_actuator_lag_is_first_order_with_its_time_constant_and_the_limit_clamps_the_torque():
    sim = _plant(["disturbances.actuators.lag_s=0.02", "disturbances.actuators.torque_limit_Nm=50"])
    m, d = sim.model, mujoco.MjData(sim.model)
    assert m.na == m.nu and (m.actuator_ctrlrange == [-50.0, 50.0]).all()
    m.opt.gravity[:] = 0.0
    d.ctrl[:] = 40.0
    steps = round(0.02 / m.opt.timestep)
    mujoco.mj_step(m, d, nstep=steps)
    mujoco.mj_forward(m, d)
    assert d.actuator_force == pytest.approx(40.0 * (1 - math.exp(-steps * m.opt.timestep / 0.02)), rel=1e-6)
    d.ctrl[:], d.act[:] = 1e4, 50.0  # the command is clamped to the limit: the lag has settled there
    mujoco.mj_forward(m, d)
    assert (d.act_dot == 0.0).all() and (d.actuator_force == 50.0).all()


def test_a_torque_limit_keeps_the_models_tighter_range():
    sim = _plant(["disturbances.actuators.torque_limit_Nm=1000"])
    assert (sim.model.actuator_ctrlrange == [-200.0, 200.0]).all()  # atrias8.xml's own


def _observer(model: mujoco.MjModel | None = None, **sensing) -> tuple:
    model = model or _plant([]).model
    fields = {"angle_rad": 0.0, "rate_radps": 0.0, "position_m": 0.0, "velocity_mps": 0.0, "delay_ticks": 0,
              "seed": 0, **sensing}
    return model, Sensing(**fields).observer(model)


@pytest.mark.parametrize("robot", ["atrias8", "bolt"])  # a planar base of slides and hinges; a free joint
def test_sensor_noise_has_its_standard_deviations_per_kind_of_coordinate(robot):
    model = load_robot(robot).mj_model
    model, observer = _observer(model, angle_rad=0.01, rate_radps=0.1, position_m=0.002, velocity_mps=0.03)
    qpos, qvel = model.qpos0.copy(), np.zeros(model.nv)
    seen = [observer.observe(qpos, qvel) for _ in range(4000)]
    dq = np.zeros((len(seen), model.nv))
    for row, (q, _) in zip(dq, seen):
        mujoco.mj_differentiatePos(model, row, 1.0, qpos, q)
    dv = np.array([v for _, v in seen])
    assert np.allclose(dq.std(axis=0)[:3], 0.002, rtol=0.1) and np.allclose(dq.std(axis=0)[3:], 0.01, rtol=0.1)
    assert np.allclose(dv.std(axis=0)[:3], 0.03, rtol=0.1) and np.allclose(dv.std(axis=0)[3:], 0.1, rtol=0.1)
    if model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE:  # a turned quaternion is still a unit one
        assert max(abs(np.linalg.norm(q[3:7]) - 1) for q, _ in seen) < 1e-12
    assert (qpos == model.qpos0).all()  # the true state is not touched


def test_a_delayed_sensor_gives_the_state_of_that_many_ticks_ago_and_the_first_until_then():
    model, observer = _observer(delay_ticks=3)
    states = [(np.full(model.nq, float(i)), np.full(model.nv, float(i))) for i in range(8)]
    seen = [observer.observe(*state)[1][0] for state in states]
    assert seen == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    observer.reset()
    assert observer.observe(*states[5])[1][0] == 5.0


def test_noise_changes_the_walk_by_its_seed_only():
    noisy = ["disturbances.sensors.angle_noise_rad=0.002", "disturbances.sensors.rate_noise_radps=0.02"]
    calm = _pre_impacts([], 3)  # the passive walker sees no state: the same walk
    assert np.array_equal(calm, _pre_impacts(noisy, 3))
    runs = [[r.pre_impact for r in runner.run(load_scenario("atrias8-shs", noisy + [f"disturbances.sensors.seed={seed}"]),
                                               2).result.steps] for seed in (1, 1, 2)]
    assert np.array_equal(runs[0], runs[1]) and np.abs(np.array(runs[0]) - runs[2]).max() > 1e-6


@pytest.mark.parametrize("override, message", [
    ("disturbances.sensors.delay_s=0.0007", "key 'disturbances.sensors.delay_s': expected a whole multiple of the "
                                            "control period 0.0005 s"),
    ("disturbances.mismatch.com_offset_m=[0.1]", "key 'disturbances.mismatch.com_offset_m': expected [x, y, z]"),
    ("disturbances.mismatch.mass_scale=0", "key 'disturbances.mismatch.mass_scale'"),
    ("disturbances.actuators.lag_s=-1", "key 'disturbances.actuators.lag_s'"),
])
def test_bad_disturbances_are_input_errors_naming_the_key(override, message, capsys):
    assert main(["run", "atrias8-shs", "--steps", "1", "--set", override]) == 2
    assert message in capsys.readouterr().err


def test_a_mismatch_on_the_torso_of_a_robot_without_one_is_an_input_error(capsys):
    assert main(["run", "compass3d-divider", "--set", "disturbances.mismatch.mass_scale=2",
                 "--set", "disturbances.mismatch.target=torso"]) == 2
    assert "key 'disturbances.mismatch.target': robot 'compass3d_divider' has no torso site" in capsys.readouterr().err


def test_stress_of_a_lighter_body_refuses_fractions_of_one_or_more(capsys):
    assert main(["stress", "compass3d-divider", "mass_down", "--values", "0.5", "1"]) == 2
    assert "expected positive magnitudes below 1 (fractions)" in capsys.readouterr().err


def test_stress_of_a_heavier_body_judges_convergence_to_a_gait_of_its_own(tmp_path):
    out = tmp_path / "stress.json"
    assert main(["stress", "compass3d-divider", "mass_up", "--values", "0.05", "20", "--steps", "40",
                 "--bisections", "0", "--workers", "1", "--json", str(out), "--quiet"]) == 0
    result = json.loads(out.read_text())
    light, heavy = result["rows"]
    assert result["at_step"] is None and light["survived"] and light["reconverged_after_steps"] < 35
    assert not heavy["survived"]
