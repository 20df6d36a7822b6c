"""Terrain: the rough field's statistics, the MuJoCo geoms against `Terrain.height_at`, and walks over
a step and rough ground."""

import math

import mujoco
import numpy as np
import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.engines.mujoco.scene import compile_scene
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import BEHIND_M, FLAT_REACH_M, Ground, Terrain
from bipedsim.scenario import load_scenario

ROUGH = Terrain(rms_m=0.01, correlation_m=0.1, seed=3, length_m=6.0)


def _interior(terrain: Terrain) -> np.ndarray:
    """The rough patch's heights between its tapers."""
    s = terrain.start_m + terrain.spacing[0] * np.arange(terrain.shape[1])
    inside = (s - terrain.start_m >= terrain.taper_m) & (terrain.patch_end_m - s >= terrain.taper_m)
    return terrain.grid[:, inside]


def test_the_rough_field_has_its_rms_and_correlation_and_comes_from_its_seed():
    heights = _interior(ROUGH)
    assert heights.std() == pytest.approx(0.01, rel=1e-6) and abs(heights.mean()) < 1e-9
    lag = round(ROUGH.correlation_m / ROUGH.spacing[0])  # autocorrelation rms^2 exp(-r^2 / l^2) at r = l
    assert (heights[:, :-lag] * heights[:, lag:]).mean() / heights.var() == pytest.approx(math.exp(-1), abs=0.05)
    assert np.array_equal(Terrain(rms_m=0.01, correlation_m=0.1, seed=3, length_m=6.0).grid, ROUGH.grid)
    assert np.abs(Terrain(rms_m=0.01, correlation_m=0.1, seed=4, length_m=6.0).grid - ROUGH.grid).max() > 0.01


def test_the_ground_is_flat_before_the_patch_and_steps_at_its_edge():
    assert ROUGH.height_at(ROUGH.start_m - 1e-6, 0.3) == 0.0
    assert abs(ROUGH.height_at(ROUGH.start_m + 0.02, 0.3)) < 1e-3  # the taper starts from 0
    step = Terrain(step_height_m=-0.02, step_distance_m=2.0)
    assert (step.height_at(1.999, 0.0), step.height_at(2.0, 0.0)) == (0.0, -0.02)
    ground = Ground(0.1, 1.0, step)
    assert ground.height(3.0 * ground.forward + 0.5 * ground.normal) == pytest.approx(0.52, abs=1e-15)


@pytest.mark.parametrize("terrain", [ROUGH, Terrain(rms_m=0.005, step_height_m=0.05, step_distance_m=3.0, length_m=4.0),
                                     Terrain(step_height_m=-0.1, step_distance_m=2.0, length_m=4.0)],
                         ids=["rough", "rough with a step", "step"])
def test_the_compiled_terrain_has_the_heights_of_height_at(terrain):
    ground = Ground(math.radians(4.0), 1.0, terrain)
    model = compile_scene(load_robot("compass3d_divider"), ground)
    if terrain.grid is not None:  # MuJoCo holds the heights as float32 fractions of their range
        low, span = terrain.grid.min(), np.ptp(terrain.grid)
        assert np.array_equal(model.hfield_data.reshape(terrain.shape).astype(float) * span + low, terrain.grid)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    group0 = np.array([1, 0, 0, 0, 0, 0], np.uint8)  # the terrain's geoms; the robot's and the floor plane are not
    hit = np.zeros(1, np.int32)
    errors = []
    for s, y in zip(rng.uniform(-BEHIND_M + 0.01, terrain.patch_end_m + 1.0, 1000), rng.uniform(-0.95, 0.95, 1000)):
        top = s * ground.forward + y * ground.lateral + 1.0 * ground.normal
        errors.append(1.0 - mujoco.mj_ray(model, data, top, -ground.normal, group0, 1, -1, hit) - terrain.height_at(s, y))
    assert np.abs(errors).max() < 1e-12


def _walk(overrides: list[str], steps: int, name: str = "compass3d-divider"):
    return runner.run(load_scenario(name, overrides), steps)


def _pre_impacts(report) -> np.ndarray:
    return np.array([r.pre_impact for r in report.result.steps])


def test_a_small_step_down_changes_the_walk_where_the_foot_lands_past_it():
    # The passive divider walker's basin is small: it falls after a 5 mm step down; 2 mm it walks past.
    steps = 10
    calm = _pre_impacts(_walk([], steps))
    stepped = _walk(["disturbances.terrain.step_height_m=-0.002", "disturbances.terrain.step_distance_m=2.0"], steps)
    assert not stepped.result.fell
    landed_at = np.cumsum([r.step_length for r in stepped.result.steps])  # along the ground, heading ~ 0
    first_past = int(np.argmax(landed_at >= 2.0))
    change = np.abs(_pre_impacts(stepped) - calm).max(axis=1)
    assert first_past == 3 and change[:first_past].max() < 1e-9 and change[first_past] > 1e-3


def test_a_large_step_up_is_a_fall_with_its_reason():
    result = _walk(["disturbances.terrain.step_height_m=0.3"], 10).result
    assert result.fell and len(result.steps) < 10 and "m above the ground" in result.fall_reason


def test_flat_ground_follows_the_patch_and_a_walker_off_the_patch_has_fallen_off_the_terrain():
    terrain = Terrain(rms_m=0.001, length_m=2.0, step_height_m=-0.01, step_distance_m=5.0)
    assert terrain.flat_pieces() == [(-BEHIND_M, 1.0, 0.0), (terrain.patch_end_m, 5.0, 0.0),
                                     (5.0, 5.0 + FLAT_REACH_M, -0.01)]
    assert terrain.covers(2.0, 0.9) and not terrain.covers(2.0, 1.1) and terrain.covers(4.0, 100.0)
    sim = runner.setup(load_scenario("compass3d-divider", ["disturbances.terrain.rms_m=0.001",
                                                           "disturbances.terrain.length_m=2"])).simulation(disturbed=True)
    sim.data.qpos[1] = 1.5  # the hip beside the rough patch
    sim.data.qpos[0] = 2.0
    mujoco.mj_kinematics(sim.model, sim.data)
    reason = str(sim._fall(0.0, 0.0, check_warnings=False))
    assert "off the terrain (it covers -1 to 1003 m along, 1000 m either side, its rough patch 1 m)" in reason


def test_rough_ground_is_a_function_of_its_seed():
    rough = ["disturbances.terrain.rms_m=0.0005", "disturbances.terrain.length_m=8"]
    first, again, other = (_walk(rough + extra, 8).summary()["steps"] for extra in ([], [], ["disturbances.terrain.seed=1"]))
    assert first == again and first != other


def test_analysis_stays_on_flat_ground():
    setup = runner.setup(load_scenario("compass3d-divider", ["disturbances.terrain.step_height_m=0.1"]))
    assert setup.simulation().ground.terrain is None and setup.simulation(disturbed=True).ground.terrain is not None
    assert setup.simulation().model.nhfield == 0


@pytest.mark.slow
def test_atrias8_walks_down_a_two_centimetre_step_and_up_five_millimetres():
    # A 1 cm step up at 2 m trips it: its descending swing foot hits the riser.
    for height in (-0.02, 0.005):
        result = _walk([f"disturbances.terrain.step_height_m={height}"], 30, "atrias8-shs").result
        assert not result.fell, (height, result.fall_reason)


@pytest.mark.parametrize("key, value, message", [
    ("correlation_m", "0.01", "correlation_m': expected at least 2 grid cells"),
    ("step_distance_m", "0.5", "step_distance_m': expected the step's edge past the terrain's flat start"),
    ("resolution_m", "0.001", "resolution_m': 0.001 m makes a grid of"),
    ("length_m", "0.2", "length_m': expected at least the two tapers"),
    ("rms_m", "-0.1", "rms_m'"),
    ("wobble", "1", "wobble'"),
])
def test_bad_terrain_keys_are_named(capsys, key, value, message):
    roughness = [] if key == "step_distance_m" else ["--set", "disturbances.terrain.rms_m=0.01"]
    step = ["--set", "disturbances.terrain.step_height_m=0.01"] if key == "step_distance_m" else []
    assert main(["run", "compass3d-divider", *roughness, *step, "--set", f"disturbances.terrain.{key}={value}",
                 "--steps", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"key 'disturbances.terrain.{message}" in err and "Traceback" not in err


# ------------------------------------------------------------------------- the hybrid (rigid) model
STEP_DOWN = ["disturbances.terrain.step_height_m=-0.002", "disturbances.terrain.step_distance_m=2.0"]


def _hybrid_pre_impacts(overrides: list[str], steps: int) -> tuple[np.ndarray, str | None]:
    built, _, walked, fell = runner.hybrid_walk(load_scenario("compass3d-divider", overrides), steps)
    return np.array([built.robot.section_coordinates(s.q_minus, s.v_minus) for s in walked]), fell


def test_a_step_down_changes_the_rigid_walk_where_the_foot_lands_past_it_as_it_changes_mujocos():
    steps = 5
    flat, stepped = _hybrid_pre_impacts([], steps)[0], _hybrid_pre_impacts(STEP_DOWN, steps)
    assert stepped[1] is None
    hybrid_change = stepped[0] - flat
    mujoco_change = _pre_impacts(_walk(STEP_DOWN, steps)) - _pre_impacts(_walk([], steps))
    assert np.abs(hybrid_change[:3]).max() == 0.0 and np.abs(hybrid_change[3]).max() > 1e-2  # lands past 2 m at step 3
    assert np.abs(hybrid_change[3] - mujoco_change[3]).max() < 0.02 * np.abs(mujoco_change[3]).max()


def test_a_rigid_swing_foot_that_meets_the_riser_of_a_step_up_is_a_fall_that_says_so():
    _, fell = _hybrid_pre_impacts(["disturbances.terrain.step_height_m=0.05", "disturbances.terrain.step_distance_m=2.0"], 8)
    assert fell is not None and "the landing foot met the riser of a step up" in fell


def test_rough_ground_on_the_rigid_model_is_an_input_error(capsys, tmp_path):
    assert main(["compare", "compass3d-divider", "compass3d-divider", "--engine-b", "hybrid", "--steps", "2",
                 "--out", str(tmp_path / "compare.png"), "--set", "disturbances.terrain.rms_m=0.001", "--quiet"]) == 2
    assert "key 'disturbances.terrain.rms_m': the hybrid (rigid) model walks on a plane or a step" in capsys.readouterr().err
