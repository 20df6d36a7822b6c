"""Scenario validation: every bad input is named by file, key and expectation."""

import json
import re
from pathlib import Path

import pytest

from bipedsim import MODELS_DIR
from bipedsim.errors import InputError
from bipedsim.io.gait_file import gait_path, read_gait
from bipedsim.model.robot import available_robots
from bipedsim.scenario import SCHEMA, available_scenarios, load_scenario, scenario_path
from bipedsim.schema import Field, validate
from controllers import CONTROLLERS

VALID = """
description = "test"
robot = "compass"
steps = 10
[scene]
slope_deg = 3.0
[controller]
type = "passive"
[initial_state]
coordinates = { theta_stance = 0.2187, theta_swing = -0.3234, dtheta_stance = -1.0918, dtheta_swing = -0.3772 }
"""


def write(tmp_path, text: str):
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return str(path)


def test_every_shipped_scenario_is_valid():
    for name in available_scenarios():
        assert load_scenario(name).steps > 0


def test_valid_file_and_defaults(tmp_path):
    s = load_scenario(write(tmp_path, VALID))
    assert (s.robot, s.steps, s.slope_deg, s.friction, s.initial_section) == ("compass", 10, 3.0, 1.0, "post_impact")


@pytest.mark.parametrize("old, new, message", [
    ("steps = 10", "steps = 10\nstep = 3", "key 'step': unknown key; valid keys here: description, robot, "
     "steps, scene, controller, initial_state, sim, stop, analysis, disturbances, checks, optimize, convergence"),
    ("steps = 10", "steps = 'ten'", "key 'steps': expected an integer, got 'ten'"),
    ("steps = 10", "steps = -1", "key 'steps': expected a positive number, got -1"),
    ("slope_deg = 3.0", "slope_deg = nan", "key 'scene.slope_deg': expected a finite number, got nan"),
    ("slope_deg = 3.0", "slope_deg = inf", "key 'scene.slope_deg': expected a finite number, got inf"),
    ("slope_deg = 3.0", "slope_deg = 45.0", "key 'scene.slope_deg': expected a number <= 30.0, got 45.0"),
    ("slope_deg = 3.0", "slopes = 3.0", "key 'scene.slopes': unknown key; valid keys here: slope_deg, friction"),
    ('robot = "compass"', 'robot = "compas"', f"key 'robot': expected one of {', '.join(available_robots())}; got 'compas'"),
    ('type = "passive"', 'type = "pd"', f"key 'controller.type': expected one of {', '.join(CONTROLLERS)}; got 'pd'"),
    ("theta_swing = -0.3234", "theta_swing = inf",
     "key 'initial_state.coordinates.theta_swing': expected a finite number, got inf"),
    ("theta_swing = -0.3234", "theta_sw = -0.3234",
     "key 'initial_state.coordinates.theta_sw': unknown coordinate of robot 'compass'; expected: theta_stance, "
     "theta_swing, dtheta_stance, dtheta_swing"),
    ("[scene]", "[sim]\ncontrol_period_s = 0.0007\n[scene]",
     "key 'sim.control_period_s': expected a whole multiple of the MuJoCo timestep 0.0005 s, got 0.0007 s"),
    ("[initial_state]", '[initial_state]\nframe = "slope"',
     "key 'initial_state.frame': expected one of world, ground; got 'slope'"),
])
def test_bad_values_are_named(tmp_path, old, new, message):
    path = write(tmp_path, VALID.replace(old, new))
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(error.value) == f"{path}: {message}"


def test_missing_key(tmp_path):
    path = write(tmp_path, VALID.replace('robot = "compass"\n', ""))
    with pytest.raises(InputError, match=re.escape(f"{path}: key 'robot': missing; expected a string")):
        load_scenario(path)


def test_not_toml(tmp_path):
    path = write(tmp_path, "steps = = 3")
    with pytest.raises(InputError, match=re.escape(f"{path}: not valid TOML")):
        load_scenario(path)


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(InputError, match="unknown scenario 'nope'; known scenarios: atrias8-shs, bolt-walk, compass-passive-slope"):
        load_scenario("nope")


def test_overrides_are_applied_and_validated(tmp_path):
    path = write(tmp_path, VALID)
    assert load_scenario(path, ["scene.slope_deg=4.5", "steps=7"]).slope_deg == 4.5
    with pytest.raises(InputError) as error:
        load_scenario(path, ["scene.slope_deg=steep"])
    assert str(error.value) == (f"{path} with --set scene.slope_deg=steep: key 'scene.slope_deg': "
                                "expected a finite number, got 'steep'")
    with pytest.raises(InputError, match="key 'scene.tilt': unknown key"):
        load_scenario(path, ["scene.tilt=1"])
    with pytest.raises(InputError, match=r"--set 'slope': expected KEY=VALUE"):
        load_scenario(path, ["slope"])


SYMMETRY = "compass-symmetry-flat"


def test_initial_states_are_in_the_world_frame_unless_said(tmp_path):
    assert load_scenario(write(tmp_path, VALID)).initial_frame == "world"
    assert load_scenario(SYMMETRY).initial_frame == "ground"


def test_a_controller_parameter_takes_its_scenario_value():
    """The controlled symmetry's ground slope is scene.slope_deg unless the parameter is set."""
    assert load_scenario(SYMMETRY).controller_params["ground_slope_deg"] == 0.0
    assert load_scenario(SYMMETRY, ["scene.slope_deg=-2"]).controller_params["ground_slope_deg"] == -2.0
    set_here = load_scenario(SYMMETRY, ["scene.slope_deg=-2", "controller.params.ground_slope_deg=1.5"])
    assert set_here.controller_params["ground_slope_deg"] == 1.5


def test_every_inherited_parameter_names_a_scenario_key():
    for name, controller in CONTROLLERS.items():
        for key, field in controller.parameters.items():
            if field.inherit:
                table = SCHEMA
                for part in field.inherit.split("."):
                    assert part in table, f"controller '{name}': parameter '{key}' inherits unknown '{field.inherit}'"
                    table = table[part]
                assert isinstance(table, Field) and table.kind is field.kind


def test_inherited_values_are_validated_and_named():
    schema = {"limit": Field(float, default=0.0, maximum=1.0, inherit="scene.x")}
    assert validate({}, schema, "src", "p.") == {"limit": 0.0}  # no enclosing document: the default
    assert validate({}, schema, "src", "p.", context={"scene": {"x": 0.5}}) == {"limit": 0.5}
    assert validate({"limit": 0.25}, schema, "src", "p.", context={"scene": {"x": 0.5}}) == {"limit": 0.25}
    with pytest.raises(InputError) as error:
        validate({}, schema, "src", "p.", context={"scene": {"x": 2.0}})
    assert str(error.value) == "src: key 'p.limit': expected a number <= 1.0, got 2.0 (from 'scene.x')"
    with pytest.raises(InputError, match=re.escape("src: key 'p.limit': takes its value from 'scene.x', which is "
                                                   "not a key here")):
        validate({}, schema, "src", "p.", context={"scene": {}})


def test_the_old_slope_parameter_is_named(tmp_path):
    path = scenario_file(tmp_path, SYMMETRY, "gait_slope_deg = 3.0", "slope_deg = 3.0")
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(error.value) == (f"{path}: key 'controller.params.slope_deg': unknown key; valid keys here: "
                                "gait_slope_deg, ground_slope_deg, damped_joints, kp, kd, shaping_domains, spring_joints, "
                                "spring_k, spring_c, scuff_force_N, scuff_decay_per_m, scuff_point")
    path = scenario_file(tmp_path, SYMMETRY, "gait_slope_deg = 3.0, ", "")
    with pytest.raises(InputError, match=re.escape(f"{path}: key 'controller.params.gait_slope_deg': missing; "
                                                   "expected a finite number (slope of the passive gait")):
        load_scenario(path)


def test_a_robot_that_cannot_turn_with_the_ground_is_named():
    """Gregg's divider yaws about the world vertical: on its 4 deg slope, a start that yaws cannot be
    turned with the ground."""
    with pytest.raises(InputError) as error:
        load_scenario("compass3d-divider", ["initial_state.frame=ground"])
    message = str(error.value)
    assert message.startswith(f"{scenario_path('compass3d-divider')} with --set initial_state.frame=ground: key "
                              "'initial_state.frame': robot 'compass3d_divider' cannot start this state relative "
                              "to a 4 degree ground: "), message
    assert "the robot's joints cannot turn its motion rigidly" in message


def scenario_file(tmp_path, name: str, old: str, new: str) -> str:
    """A copy of a shipped scenario with one text replaced."""
    text = scenario_path(name).read_text()
    assert old in text
    return write(tmp_path, text.replace(old, new))


# Regressions found by tests/test_fuzz.py: each raised another exception than InputError, was accepted,
# or had a message that did not name the scenario and the key.

def test_an_integer_beyond_any_float_is_not_a_finite_number(tmp_path):
    """tomllib reads integers of any size: 10**400 where a number goes was an OverflowError. A message
    quotes a long value cut short."""
    path = write(tmp_path, VALID.replace("slope_deg = 3.0", "slope_deg = 1" + "0" * 400))
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(error.value) == (f"{path}: key 'scene.slope_deg': expected a finite number, got 1{'0' * 59}... "
                                "(401 characters)")


def test_an_integer_too_long_to_read_is_not_toml(tmp_path):
    """Python reads integers of up to 4300 digits: a longer one was a ValueError out of tomllib, in a file
    and in a --set value (which is then read as a string)."""
    path = write(tmp_path, VALID.replace("steps = 10", "steps = 1" + "0" * 4400))
    with pytest.raises(InputError, match=re.escape(f"{path}: not valid TOML: ")):
        load_scenario(path)
    path = write(tmp_path, VALID)
    with pytest.raises(InputError, match=re.escape(f": key 'steps': expected an integer, got '1{'0' * 58}...")):
        load_scenario(path, ["steps=1" + "0" * 4400])


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    """A Latin-1 file was a UnicodeDecodeError."""
    path = tmp_path / "scenario.toml"
    path.write_bytes(VALID.replace('"test"', '"t\xe9st"').encode("latin-1"))
    with pytest.raises(InputError) as error:
        load_scenario(str(path))
    assert str(error.value) == f"{path}: not valid TOML: not UTF-8 text (byte {VALID.index('test') + 1})"


def test_a_file_that_cannot_be_read_is_named(tmp_path, monkeypatch):
    path = write(tmp_path, VALID)

    def denied(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(InputError, match=re.escape(f"{path}: cannot be read: Permission denied")):
        load_scenario(path)


def test_a_timestep_too_short_for_any_ratio_is_named(tmp_path):
    """0.001 s / 5e-324 s is no float: rounding it was an OverflowError; such a timestep is out of range."""
    path = write(tmp_path, VALID.replace("[scene]", "[sim]\ntimestep_s = 5e-324\n[scene]"))
    with pytest.raises(InputError, match=re.escape(f"{path}: key 'sim.timestep_s': expected 0 (the model's) or at "
                                                   "least 1e-06 s; got 4.94066e-324 s")):
        load_scenario(path)


COMPASS3D_JOINTS = ("hip_x, hip_y, hip_z, hip_yaw, hip_roll, theta_left, ankle_pitch_left, ankle_roll_left, "
                    "theta_right, ankle_pitch_right, ankle_roll_right")


@pytest.mark.parametrize("name, old, new, message", [
    ("compass3d-routhian-flat", 'roll_joint = "hip_roll"', 'roll_joint = "hip_pitch"',
     f"key 'controller.params.roll_joint': robot 'compass3d' has no hinge or slide joint 'hip_pitch'; its joints: "
     f"{COMPASS3D_JOINTS}"),
    ("compass3d-routhian-flat", 'roll_joint = "hip_roll"', 'roll_joint = "hip_yaw"',
     "key 'controller.params.roll_joint': 'hip_yaw' is not a section joint of robot 'compass3d' (section: roll, "
     "theta_stance, theta_swing, droll, dtheta_stance, dtheta_swing)"),
    ("compass-symmetry-flat", '["ankle_right"]', '["ankle"]',
     "key 'controller.params.damped_joints': robot 'compass_ankle' has no hinge or slide joint 'ankle'; its joints: "
     "hip_x, hip_z, theta_left, ankle_left, theta_right, ankle_right"),
    ("compass-symmetry-flat", '["ankle_right"]', '["hip_x"]',
     "key 'controller.params.damped_joints': joint 'hip_x' needs a motor of its own"),
])
def test_joints_that_controller_parameters_name_are_checked_on_load(tmp_path, name, old, new, message):
    """They were checked only when a run built the controller, and the message named the robot's
    robot.toml instead of the scenario."""
    path = scenario_file(tmp_path, name, old, new)
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(error.value) == f"{path}: {message}"


@pytest.mark.parametrize("kind, params, message", [
    ("symmetry", "{gait_slope_deg = 3.0}", "controller 'symmetry': robot 'compass' is not fully actuated in domain "
                                           "'single_support' (1 shaping actuators and 2 held velocity components for 4 degrees "
                                           "of freedom)"),
    ("routhian", '{gait_slope_deg = 3.0, roll_joint = "hip_roll", alpha = 20.0, epsilon = 5.0}',
     "controller 'routhian': robot 'compass' names no ankle_joints for its feet"),
    ("shs", "{x0 = 0.15, y0 = 0.21}", "models/compass/robot.toml: controller 'shs' needs the role 'heading'; "
                                      "declare it in [roles]"),
])
def test_a_controller_the_robot_cannot_take_is_named_on_load(kind, params, message):
    """Accepted on load, then refused by the controller with no scenario or key named."""
    overrides = [f"controller.type='{kind}'", f"controller.params={params}"]
    with pytest.raises(InputError) as error:
        load_scenario("compass-passive-slope", overrides)
    prefix = f"{scenario_path('compass-passive-slope')} with --set {' '.join(overrides)}: key 'controller.type': "
    assert str(error.value).startswith(prefix) and message in str(error.value), str(error.value)


@pytest.mark.parametrize("text", ["scene..slope_deg=1", ".steps=1", "steps.=1", "scene. .friction=1"])
def test_an_override_key_with_an_empty_part_is_named(tmp_path, text):
    """'.steps=1' was an unknown key '' at the top."""
    key = text.partition("=")[0]
    with pytest.raises(InputError) as error:
        load_scenario(write(tmp_path, VALID), [text])
    assert str(error.value) == (f"--set {text!r}: key '{key}': expected dotted names, e.g. scene.slope_deg, without "
                                "an empty one")


def test_an_override_value_ends_at_its_line(tmp_path):
    """'1\\nsteps = 3' was read as 1, the rest dropped: a VALUE is one TOML value, else a string."""
    path = write(tmp_path, VALID)
    with pytest.raises(InputError) as error:
        load_scenario(path, ["scene.slope_deg=1\nsteps = 3"])
    assert str(error.value).endswith("key 'scene.slope_deg': expected a finite number, got '1\\nsteps = 3'")
    assert load_scenario(path, ["scene.slope_deg=1.5  # degrees"]).slope_deg == 1.5


def test_an_override_through_a_value_names_the_dotted_key(tmp_path):
    """The message named 'theta_stance' alone."""
    text = "initial_state.coordinates.theta_stance.x=1"
    with pytest.raises(InputError) as error:
        load_scenario(write(tmp_path, VALID), [text])
    assert str(error.value) == (f"--set {text!r}: key 'initial_state.coordinates.theta_stance' is not a table, so "
                                "it has no key 'x'")


@pytest.mark.parametrize("override, message", [
    ("sim.timestep_s=1e-300", "key 'sim.timestep_s': expected 0 (the model's) or at least 1e-06 s; got 1e-300 s"),
    ("sim.control_period_s=1e-300", "key 'sim.control_period_s'"),
    ("steps=18446744073709551617", "key 'steps'"),
    ("disturbances.push.step=18446744073709551617", "key 'disturbances.push.step'"),
])
def test_values_that_would_never_finish_are_input_errors(override, message):
    with pytest.raises(InputError, match=re.escape(message)):
        load_scenario("compass-passive-slope", [override])


# ------------------------------------------------------------------------------------------ gait files
UNSTABLE = "fivelink-hzd-unstable"


def five_link_gait_scenario(tmp_path, gait: str, extra: str = "") -> str:
    return write(tmp_path, f"""
description = "test"
robot = "five_link"
steps = 3
[controller]
type = "hzd"
gait = "{gait}"
params = {{ deadbeat_fraction = 0.25 }}
{extra}
""")


def test_a_gait_gives_the_controller_params_and_the_initial_state():
    gait = read_gait(gait_path("five_link", "eq70"))
    s = load_scenario(UNSTABLE)
    assert s.gait == str(gait_path("five_link", "eq70"))
    assert {k: v for k, v in s.controller_params.items() if k in gait.params} == gait.params
    assert s.initial_section == "pre_impact" and list(s.initial_offset) == ["dpitch_stance"]
    offset = s.initial_offset["dpitch_stance"]
    assert s.initial_coordinates == {k: x + (offset if k == "dpitch_stance" else 0.0) for k, x in gait.x_minus.items()}


def test_scenario_params_and_offsets_override_a_gait_and_take_set(tmp_path):
    gait = read_gait(gait_path("five_link", "eq70"))
    s = load_scenario(five_link_gait_scenario(tmp_path, "eq70"))
    assert s.controller_params["deadbeat_fraction"] == 0.25 and s.controller_params["bezier"] == gait.params["bezier"]
    assert s.initial_coordinates == gait.x_minus and s.initial_offset == {}
    s = load_scenario(UNSTABLE, ["initial_state.offset.dtheta_r=0.1", "controller.params.epsilon=0.1"])
    assert s.initial_coordinates["dtheta_r"] == gait.x_minus["dtheta_r"] + 0.1
    assert s.initial_coordinates["dpitch_stance"] == gait.x_minus["dpitch_stance"] + s.initial_offset["dpitch_stance"]
    assert s.controller_params["epsilon"] == 0.1
    coordinates = {k: 0.0 for k in gait.x_minus}  # given coordinates win over the gait's x_minus
    s = load_scenario(UNSTABLE, [f"initial_state.coordinates={toml_table(coordinates)}", "initial_state.section='post_impact'"])
    assert s.initial_section == "post_impact" and s.initial_coordinates["dpitch_stance"] == s.initial_offset["dpitch_stance"]


def test_an_offset_works_without_a_gait_too(tmp_path):
    s = load_scenario(write(tmp_path, VALID), ["initial_state.offset={dtheta_swing=0.01}"])
    assert s.initial_coordinates["dtheta_swing"] == pytest.approx(-0.3772 + 0.01)


def test_a_gait_path_is_relative_to_the_scenario(tmp_path):
    copy = tmp_path / "gaits" / "mine.json"
    copy.parent.mkdir()
    copy.write_text(gait_path("five_link", "eq70").read_text())
    assert load_scenario(five_link_gait_scenario(tmp_path, "gaits/mine.json")).gait == str(tmp_path / "gaits" / "mine.json")


def toml_table(values: dict) -> str:
    return "{" + ", ".join(f"{k} = {v!r}" for k, v in values.items()) + "}"


def edited_gait(tmp_path, **changes) -> str:
    data = json.loads(gait_path("five_link", "eq70").read_text())
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(value)
        else:
            data[key] = value
    (tmp_path / "edited.json").write_text(json.dumps(data))
    return "edited.json"


@pytest.mark.parametrize("gait, changes, extra, message", [
    ("eq7", {}, "", "key 'controller.gait': robot 'five_link' has no gait 'eq7' (no file {models}/five_link/gaits/eq7.json); "
                    "its gaits: eq70, eq70-stabilized; or give a path ending in .json"),
    ("none.json", {}, "", "key 'controller.gait': {tmp}/none.json: cannot be read: No such file or directory"),
    ("edited.json", {"robot": "atrias8"}, "", "key 'controller.gait': gait file {tmp}/edited.json is a gait of robot "
                                              "'atrias8'; key 'robot' is 'five_link'"),
    ("edited.json", {"controller": "shs"}, "", "key 'controller.gait': gait file {tmp}/edited.json is a gait of "
                                               "controller 'shs'; key 'controller.type' is 'hzd'"),
    ("edited.json", {"format": "gait/0"}, "", "key 'controller.gait': {tmp}/edited.json: key 'format': expected "
                                              "'bipedsim-gait/1'; got 'gait/0'"),
    ("edited.json", {"params": {"kp": "stiff"}}, "", "key 'controller.gait': {tmp}/edited.json: key 'params.kp': "
                                                     "expected a finite number, got 'stiff'"),
    ("edited.json", {"params": {"gain": 1.0}}, "", "key 'controller.gait': {tmp}/edited.json: key 'params.gain': unknown "
                                                   "parameter of controller 'hzd'; valid keys here: outputs, phase"),
    ("edited.json", {"x_minus": {"theta_z": 0.0}}, "", "key 'controller.gait': {tmp}/edited.json: key 'x_minus.theta_z': "
                                                       "unknown coordinate of robot 'five_link'; expected: theta_r, "),
    ("eq70", {}, "[initial_state]\noffset = { dtheta = 0.1 }", "key 'initial_state.offset.dtheta': unknown coordinate of "
                                                               "robot 'five_link'; expected: theta_r, theta_p, "),
    ("eq70", {}, '[initial_state]\nsection = "post_impact"', "key 'initial_state.section': the initial state is the "
                                                             "x_minus of gait file {models}/five_link/gaits/eq70.json, a "
                                                             "pre-impact state; expected 'pre_impact' or no key"),
    ("eq70", {}, "[initial_state]\ncoordinates = { theta_r = 0.0 }",
     "key 'initial_state.coordinates.theta_p': missing (robot 'five_link' needs theta_r, theta_p, "),
])
def test_bad_gaits_are_named(tmp_path, gait, changes, extra, message):
    if changes:
        edited_gait(tmp_path, **changes)
    path = five_link_gait_scenario(tmp_path, gait, extra)
    with pytest.raises(InputError) as error:
        load_scenario(path)
    expected = f"{path}: " + message.format(models=MODELS_DIR, tmp=tmp_path)
    assert str(error.value).startswith(expected), str(error.value)


def test_a_partial_state_with_a_gait_points_at_the_offset(tmp_path):
    path = five_link_gait_scenario(tmp_path, "eq70", "[initial_state]\ncoordinates = { theta_r = 0.0 }")
    with pytest.raises(InputError, match="or leave initial_state.coordinates out to start from the gait's x_minus, "
                                         "perturbed by initial_state.offset"):
        load_scenario(path)


def test_a_state_is_required_without_a_gait(tmp_path):
    path = write(tmp_path, VALID.replace("coordinates = {", "# coordinates = {"))
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(error.value) == (f"{path}: key 'initial_state.coordinates': missing; expected a table of finite numbers "
                                "(robot 'compass' needs theta_stance, theta_swing, dtheta_stance, dtheta_swing), or a "
                                "controller.gait that gives them")


def test_the_checks_say_which_orbit_a_scenario_expects():
    assert load_scenario(UNSTABLE).orbit == "unstable"
    assert {load_scenario(n).orbit for n in available_scenarios() if n != UNSTABLE} == {"stable"}
    with pytest.raises(InputError, match="key 'checks.orbit': expected one of stable, unstable; got 'chaotic'"):
        load_scenario(UNSTABLE, ["checks.orbit='chaotic'"])


def test_a_gait_search_reads_its_cold_start_without_the_gait_file(tmp_path):
    """`bipedsim optimize`'s input: [optimize] with z0 = (x- in section order, interior coefficients by
    output), read without opening the gait file it will write; a wrong interior length or an unknown
    output is an error naming the key."""
    from bipedsim.scenario import load_gait_search

    search = load_gait_search("fivelink-hzd-unstable", ["controller.gait=nowhere/new.json"])
    names = load_scenario("fivelink-hzd-unstable").initial_coordinates
    assert search.start[list(names).index("dpitch_stance")] == pytest.approx(1.2727)
    assert search.start[16:].tolist() == [0.0] * 5 + [0.6]  # knee_right's mid-step bend, the 6th output
    assert search.gait_file.name == "new.json" and search.settings == {"deadbeat_fraction": 0.5}
    with pytest.raises(InputError, match=r"key 'optimize.start_interior.knee_right': expected 1 numbers"):
        load_gait_search("fivelink-hzd-unstable", ["optimize.start_interior.knee_right=[0.6, 0.1]"])
    with pytest.raises(InputError, match=r"fivelink-hzd-unstable.toml.*key 'optimize.outputs': robot 'five_link' has no joint 'knee'"):
        load_gait_search("fivelink-hzd-unstable", ['optimize.outputs=["knee", "a", "b", "c", "d", "e"]'])
