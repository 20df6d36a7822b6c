"""Scenario files: robot + scene + controller + initial state + steps + simulation and stopping rules.

A scenario is `scenarios/<name>.toml`. Loading validates every key against a schema (unknown keys,
wrong types, non-finite numbers, unknown robot, controller or coordinate names are errors that name the
file and the key) and returns a frozen `Scenario`. `--set KEY=VALUE` overrides go through the same
validation, with the override named as the source.

A controller parameter may take a scenario value by default (its field's `inherit`, e.g. the ground
slope of a controlled symmetry from `scene.slope_deg`), so that one scenario key sets both. Initial
states are given in the world's frame or, with `initial_state.frame = "ground"`, relative to the
ground normal: the same coordinates then start the same motion on any slope.

A scenario may take its controller from a gait file (`controller.gait`, `bipedsim.io.gait_file`): the
gait's parameters, overridden key by key by `controller.params`, and, unless `initial_state.coordinates`
are given, its pre-impact state x⁻ as the initial state; `initial_state.offset` adds a stated
perturbation to either. `checks.orbit` says whether the scenario's orbit is meant to be stable (it walks
and converges, the walking tests check) or unstable (it drifts away and may fall; they check that).
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from bipedsim import SCENARIOS_DIR
from bipedsim.dynamics import Dynamics
from bipedsim.engines.mujoco.disturbances import TARGETS, Actuation, Disturbances, Mismatch, Push, Sensing
from bipedsim.engines.mujoco.scene import control_substeps
from bipedsim.errors import InputError, ModelError
from bipedsim.io.gait_file import GaitFile, available_gaits, gait_path, read_gait
from bipedsim.model.robot import Robot, available_robots, load_robot
from bipedsim.model.terrain import GROUND, MAX_GRID_NODES, SECTION_FRAMES, WORLD, Ground, Terrain
from bipedsim.schema import Field, read_text, validate
from controllers import CONTROLLERS

SECTIONS = ("pre_impact", "post_impact")
ORBITS = ("stable", "unstable")
"""What a scenario's walking tests expect of its periodic orbit (checks.orbit)."""
MAX_STEPS = 10**6
"""Most steps a scenario may count (a walk, a push's step, a convergence window): more would run for weeks."""
MIN_TIMESTEP_S = 1e-6
"""Shortest MuJoCo timestep and control period a scenario may set, s: a shorter one would never finish."""

SCHEMA = {
    "description": Field(str, doc="one line shown by `bipedsim list`"),
    "robot": Field(str, choices=available_robots, doc="model folder in models/"),
    "steps": Field(int, positive=True, maximum=MAX_STEPS, doc="number of steps to walk"),
    "scene": {
        "slope_deg": Field(float, default=0.0, minimum=-30.0, maximum=30.0,
                           doc="ground slope in degrees, positive = downhill in the walking direction"),
        "friction": Field(float, default=1.0, positive=True, doc="Coulomb friction coefficient of the feet"),
    },
    "controller": {
        "type": Field(str, choices=lambda: tuple(CONTROLLERS), doc="controller family"),
        "params": Field(dict, default={}, item=object,
                        doc="controller parameters (validated by the controller; some default to scenario values); "
                            "with a gait, they override the gait's key by key"),
        "gait": Field(str, default="",
                      doc="a gait file whose params are the controller's and whose x_minus is the initial state: "
                          "a name in models/<robot>/gaits/ or a path ending in .json, relative to the scenario's "
                          "folder (empty: none)"),
    },
    "initial_state": {
        "section": Field(str, default="post_impact", choices=SECTIONS,
                         doc="whether the coordinates are just after or just before an impact"),
        "coordinates": Field(dict, default={},
                             doc="Poincare-section coordinates by name, rad and rad/s (required unless "
                                 "controller.gait gives them: its x_minus, a pre-impact state)"),
        "offset": Field(dict, default={},
                        doc="added to the coordinates, by name, rad and rad/s: a stated perturbation off the "
                            "given state (a gait's orbit, say)"),
        "frame": Field(str, default=WORLD, choices=SECTION_FRAMES,
                       doc="what the coordinates' angles are measured from: the world's vertical, or the "
                           "ground's normal (the state on level ground turned with the ground)"),
    },
    "sim": {
        "control_period_s": Field(float, default=0.001, minimum=MIN_TIMESTEP_S, maximum=1.0,
                                  doc="controller period in s, a whole multiple of the MuJoCo timestep"),
        "timestep_s": Field(float, default=0.0, minimum=0.0, maximum=0.1,
                            doc="MuJoCo timestep in s (0 keeps the model's own; else at least MIN_TIMESTEP_S)"),
        "align_impacts": Field(bool, default=True,
                               doc="retake the MuJoCo step in which a foot lands so that contact starts "
                                   "at a fixed depth (bipedsim.engines.mujoco.loop)"),
    },
    "stop": {
        "min_hip_height_m": Field(float, default=0.5, positive=True,
                                  doc="the walker has fallen when its hip is lower than this above the ground"),
        "max_step_duration_s": Field(float, default=3.0, positive=True,
                                     doc="the walker has stalled when a step lasts longer than this"),
        "max_torso_tilt_rad": Field(float, default=1.0, positive=True,
                                    doc="the walker has fallen when its torso tilts more than this (robots with a torso)"),
        "max_torque_Nm": Field(float, default=0.0, minimum=0.0,
                               doc="the run ends when the controller asks any actuator for more than this, N m "
                                   "(0: no limit)"),
    },
    "analysis": {
        "section": Field(str, default="", doc="domain whose guard is the Poincare section on both engines "
                                              "(empty: the relabeling domain's, the footstrike)"),
        "warmup_steps": Field(int, default=0, minimum=0, maximum=1000,
                              doc="steps walked from the initial state before Newton's method starts (0: the "
                                  "initial state carried to the section, at most one step)"),
        "jacobian_step_hybrid": Field(float, default=1e-6, positive=True,
                                      doc="finite-difference step of the hybrid map's Jacobians"),
        "jacobian_step_mujoco": Field(float, default=1e-5, positive=True,
                                      doc="finite-difference step of the MuJoCo map's Jacobians"),
    },
    "disturbances": {
        "push": {
            "impulse_Ns": Field(float, default=0.0, minimum=0.0,
                                doc="impulse of a horizontal push, N s (0: no push); or give force_N"),
            "force_N": Field(float, default=0.0, minimum=0.0,
                             doc="force of a horizontal push held for duration_s, N (0: from impulse_Ns)"),
            "duration_s": Field(float, default=0.05, positive=True, doc="how long the push acts, s"),
            "step": Field(int, default=100, minimum=1, maximum=MAX_STEPS, doc="the step the push acts in (from 1)"),
            "phase": Field(float, default=0.5, minimum=0.0, maximum=1.0,
                           doc="when it starts: the fraction of the step before's period after the step's "
                               "footstrike (0.5: mid-stance)"),
            "direction_deg": Field(float, default=0.0, minimum=-360.0, maximum=360.0,
                                   doc="its direction in the horizontal plane, degrees from the walking direction "
                                       "+x toward +y (0 forward, 90 left, 180 backward)"),
            "target": Field(str, default="hip", choices=TARGETS, doc="the body pushed: the hip's or the torso's"),
        },
        "terrain": {
            "rms_m": Field(float, default=0.0, minimum=0.0, maximum=0.5,
                           doc="RMS height of the rough patch, m (0: smooth)"),
            "correlation_m": Field(float, default=0.1, positive=True, maximum=10.0,
                                   doc="correlation length of its heights, m: their autocorrelation is "
                                       "rms_m^2 exp(-r^2 / correlation_m^2)"),
            "seed": Field(int, default=0, minimum=0, maximum=2**63 - 1, doc="seed of its random field"),
            "start_m": Field(float, default=1.0, minimum=0.0, maximum=1000.0,
                             doc="where the flat ground ends, m along the walking direction from the initial "
                                 "stance foot (beyond the initial swing foot): the rough patch begins"),
            "length_m": Field(float, default=30.0, positive=True, maximum=1000.0,
                              doc="length of the rough patch, m (2 m wide); flat ground follows it"),
            "resolution_m": Field(float, default=0.01, minimum=0.001, maximum=1.0,
                                  doc="grid spacing of the rough patch's heightfield, m"),
            "step_height_m": Field(float, default=0.0, minimum=-1.0, maximum=1.0,
                                   doc="height of a step, m: positive up, negative down (0: none)"),
            "step_distance_m": Field(float, default=2.0, minimum=0.0, maximum=2000.0,
                                     doc="where the step's edge is, m along the walking direction, from start_m on"),
        },
        "mismatch": {
            "target": Field(str, default="hip", choices=TARGETS,
                            doc="the simulated body that differs from the controller's model: the hip's or the torso's"),
            "mass_scale": Field(float, default=1.0, positive=True, maximum=1e3, doc="factor on its mass"),
            "inertia_scale": Field(float, default=1.0, positive=True, maximum=1e3,
                                   doc="factor on its principal moments of inertia"),
            "com_offset_m": Field(list, default=[0.0, 0.0, 0.0], item=float,
                                  doc="[x, y, z] displacement of its centre of mass in the body's frame, m"),
        },
        "actuators": {
            "lag_s": Field(float, default=0.0, minimum=0.0, maximum=1.0,
                           doc="time constant of a first-order lag from commanded to applied torque, s (0: none)"),
            "torque_limit_Nm": Field(float, default=0.0, minimum=0.0,
                                     doc="largest torque any actuator applies, N m (0: the model's own ranges)"),
        },
        "sensors": {
            "angle_noise_rad": Field(float, default=0.0, minimum=0.0, maximum=1.0,
                                     doc="standard deviation of the noise on the angles the controller sees, rad"),
            "rate_noise_radps": Field(float, default=0.0, minimum=0.0, maximum=100.0,
                                      doc="... on the angular rates, rad/s"),
            "position_noise_m": Field(float, default=0.0, minimum=0.0, maximum=1.0,
                                      doc="... on the base position (and slide joints), m"),
            "velocity_noise_mps": Field(float, default=0.0, minimum=0.0, maximum=100.0,
                                        doc="... on the base velocity (and slide joints), m/s"),
            "seed": Field(int, default=0, minimum=0, maximum=2**63 - 1, doc="seed of the noise"),
            "delay_s": Field(float, default=0.0, minimum=0.0, maximum=1.0,
                             doc="age of the state the controller sees, s: a whole multiple of sim.control_period_s"),
        },
    },
    "checks": {
        "hybrid_agreement": Field(float, default=0.02, positive=True,
                                  doc="largest relative difference between MuJoCo's converged pre-impact state "
                                      "and the hybrid fixed point (and their periods) that the walking tests accept"),
        "eigenvalue_agreement": Field(float, default=0.05, positive=True,
                                      doc="largest difference of Poincare eigenvalue magnitudes between the engines "
                                          "that the walking tests accept"),
        "orbit": Field(str, default="stable", choices=ORBITS,
                       doc="what the walking tests assert: 'stable', the run walks every step and converges to the "
                           "hybrid fixed point; 'unstable', the hybrid fixed point has an eigenvalue outside the "
                           "unit circle and the run does not converge: it drifts farther than checks.drift from "
                           "it, and may fall"),
        "drift": Field(float, default=0.1, positive=True,
                       doc="an unstable orbit's run has drifted away when a pre-impact state is farther than this "
                           "from the hybrid fixed point (max norm, rad and rad/s)"),
    },
    "optimize": {
        "outputs": Field(list, item=str, default=[],
                         doc="h0 of the HZD gait `bipedsim optimize` searches for: joints or kinematic functions "
                             "(empty: the scenario has no gait search)"),
        "phase_function": Field(str, default="stance_leg_angle", doc="theta, a kinematic function"),
        "degree": Field(int, default=4, minimum=3, maximum=12, doc="Bezier degree M of the virtual constraints"),
        "chart": Field(list, item=str, default=[],
                       doc="kinematic functions charting the zero dynamics on the section, the one the guard "
                           "fixes first (empty: section coordinates chosen by rank)"),
        "speed_mps": Field(float, positive=True, default=1.0, doc="target speed, m/s"),
        "torque_limit_Nm": Field(float, positive=True, default=1.0, doc="bound on every actuator's torque, N m"),
        "min_clearance_m": Field(float, default=0.0, minimum=0.0, doc="least swing-foot height over the step, m"),
        "max_eigenvalue": Field(float, default=0.0, minimum=0.0,
                                doc="bound on the restricted Poincare map's spectral radius (0: none; "
                                    "--max-eigenvalue overrides it)"),
        "tolerance": Field(float, default=1e-7, positive=True, maximum=1e-3,
                           doc="integration tolerance of the search's steps (the analysis uses 1e-11)"),
        "start": Field(dict, default={},
                       doc="the cold start's pre-impact state x-, every section coordinate by name, rad and rad/s"),
        "start_interior": Field(dict, default={}, item=object,
                                doc="the cold start's interior Bezier coefficients alpha_2 .. alpha_{M-2} by output "
                                    "(M - 3 each; outputs not named start at 0)"),
    },
    "convergence": {
        "tolerance": Field(float, default=1e-3, positive=True,
                           doc="step-to-step change of the pre-impact state (max norm) counted as converged"),
        "window": Field(int, default=50, positive=True, maximum=MAX_STEPS,
                        doc="number of final steps that must be converged"),
    },
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Field meanings and units: `SCHEMA`."""

    name: str
    source: str
    description: str
    robot: str
    steps: int
    slope_deg: float
    friction: float
    controller: str
    controller_params: Mapping[str, Any]
    gait: str
    initial_section: str
    initial_coordinates: Mapping[str, float]
    initial_offset: Mapping[str, float]
    initial_frame: str
    control_period_s: float
    timestep_s: float
    align_impacts: bool
    min_hip_height_m: float
    max_step_duration_s: float
    max_torso_tilt_rad: float
    max_torque_Nm: float
    tolerance: float
    window: int
    section: str
    warmup_steps: int
    jacobian_step: Mapping[str, float]
    hybrid_agreement: float
    eigenvalue_agreement: float
    orbit: str
    drift: float
    disturbances: Disturbances = Disturbances()


def scenario_path(name: str) -> Path:
    """The file of a scenario given by name (in scenarios/) or by path."""
    path = Path(name)
    if path.suffix == ".toml" and path.is_file():
        return path
    candidate = SCENARIOS_DIR / f"{name}.toml"
    if not candidate.is_file():
        raise InputError(f"unknown scenario '{name}'; known scenarios: {', '.join(available_scenarios())}")
    return candidate


def available_scenarios() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml")))


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split 'a.b.c=VALUE' into (['a', 'b', 'c'], value); VALUE is read as TOML, else as a string."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise InputError(f"--set {text!r}: expected KEY=VALUE, e.g. scene.slope_deg=4.0")
    path = key.strip().split(".")
    if not all(part.strip() for part in path):
        raise InputError(f"--set {text!r}: key '{key.strip()}': expected dotted names, e.g. scene.slope_deg, "
                         "without an empty one")
    try:
        document = tomllib.loads(f"value = {value}")
    except ValueError:  # not TOML (TOMLDecodeError), or an integer too long for Python to read
        document = {}
    # One TOML value, else the text itself: a value that goes on after a line break is not one value.
    parsed = document["value"] if list(document) == ["value"] else value
    return path, parsed


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """A copy of the raw scenario table with each --set KEY=VALUE applied."""
    raw = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        table = raw
        for i, part in enumerate(path[:-1]):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise InputError(f"--set {text!r}: key '{'.'.join(path[:i + 1])}' is not a table, so it has no "
                                 f"key '{path[i + 1]}'")
        table[path[-1]] = value
    return raw


def load_scenario(name: str, overrides: list[str] | None = None) -> Scenario:
    """Read, override and validate a scenario.

    Raises:
        InputError: the file is missing or not TOML, or a key is unknown, missing or invalid; the
            message names the file (or `--set` when an override is at fault) and the key.
    """
    path, raw, values, source = _read(name, overrides)
    robot = load_robot(values["robot"])
    gait_file, gait = _gait(values, robot, path, source)
    controller_class = CONTROLLERS[values["controller"]["type"]]
    params = _controller_params(values, controller_class, gait_file, gait, source)
    try:  # what a schema cannot check: the joints the parameters name, the robot's actuation
        controller_class(robot, params)
    except InputError as exc:
        came_from = f" (controller.params from gait file {gait_file}, then the scenario's)" if gait else ""
        raise InputError(f"{source}: {exc}{came_from}") from exc
    coordinates, section = _initial_state(values, raw, robot, gait_file, gait, source)
    expected = robot.section_names
    if 0 < values["sim"]["timestep_s"] < MIN_TIMESTEP_S:
        raise InputError(f"{source}: key 'sim.timestep_s': expected 0 (the model's) or at least {MIN_TIMESTEP_S:g} s; "
                         f"got {values['sim']['timestep_s']:g} s")
    timestep = values["sim"]["timestep_s"] or float(robot.mj_model.opt.timestep)
    period = values["sim"]["control_period_s"]
    try:
        control_substeps(period, timestep)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from exc
    return Scenario(
        name=path.stem,
        source=source,
        description=values["description"],
        robot=values["robot"],
        steps=values["steps"],
        slope_deg=values["scene"]["slope_deg"],
        friction=values["scene"]["friction"],
        controller=values["controller"]["type"],
        controller_params=params,
        gait=str(gait_file) if gait else "",
        initial_section=section,
        initial_coordinates={k: coordinates[k] for k in expected},
        initial_offset=dict(values["initial_state"]["offset"]),
        initial_frame=_frame(values, robot, coordinates, section, source),
        control_period_s=period,
        timestep_s=timestep,
        align_impacts=values["sim"]["align_impacts"],
        min_hip_height_m=values["stop"]["min_hip_height_m"],
        max_step_duration_s=values["stop"]["max_step_duration_s"],
        max_torso_tilt_rad=values["stop"]["max_torso_tilt_rad"],
        max_torque_Nm=values["stop"]["max_torque_Nm"],
        tolerance=values["convergence"]["tolerance"],
        window=values["convergence"]["window"],
        section=_section(values["analysis"]["section"], robot, source),
        warmup_steps=values["analysis"]["warmup_steps"],
        jacobian_step={"hybrid": values["analysis"]["jacobian_step_hybrid"],
                       "mujoco": values["analysis"]["jacobian_step_mujoco"]},
        hybrid_agreement=values["checks"]["hybrid_agreement"],
        eigenvalue_agreement=values["checks"]["eigenvalue_agreement"],
        orbit=values["checks"]["orbit"],
        drift=values["checks"]["drift"],
        disturbances=_disturbances(values["disturbances"], period, robot, source),
    )


def _read(name: str, overrides: list[str] | None) -> tuple[Path, dict, dict, str]:
    """(path, raw TOML, validated values, source for messages) of a scenario with its overrides."""
    path = scenario_path(name)
    text = read_text(path, "TOML")
    try:
        raw = tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError, or an integer too long for Python to read
        raise InputError(f"{path}: not valid TOML: {exc}") from exc
    source = str(path)
    if overrides:
        validate(raw, SCHEMA, source)  # the file itself must be valid before it is overridden
        raw = apply_overrides(raw, overrides)
        source = f"{path} with --set {' '.join(overrides)}"
    return path, raw, validate(raw, SCHEMA, source), source


@dataclass(frozen=True)
class GaitSearch:
    """A scenario's [optimize] table with what the search needs of the rest of it (`bipedsim optimize`)."""

    name: str
    source: str
    robot: str
    slope_deg: float
    friction: float
    settings: Mapping[str, Any]
    """The scenario's own controller.params (epsilon, gains, deadbeat_fraction): the closed loop's."""
    outputs: tuple[str, ...]
    phase_function: str
    degree: int
    chart: tuple[str, ...]
    speed_mps: float
    torque_limit_Nm: float
    min_clearance_m: float
    max_eigenvalue: float
    tolerance: float
    start: np.ndarray
    """z0: x- in section order, then the interior coefficients output by output."""
    gait_file: Path | None
    """Where the gait goes by default: controller.gait's file, if it names one."""
    min_hip_height_m: float
    max_step_duration_s: float


def load_gait_search(name: str, overrides: list[str] | None = None) -> GaitSearch:
    """A scenario's gait search, validated without reading its gait file (the search makes it).

    Raises:
        InputError: as `load_scenario`, or the scenario has no [optimize] outputs, a start coordinate
            is missing or unknown, an output or chart function is unknown, or an interior list has
            the wrong length.
    """
    from bipedsim.dynamics.kinematics import FUNCTIONS, kinematic_function

    path, _, values, source = _read(name, overrides)
    robot, spec = load_robot(values["robot"]), values["optimize"]
    if values["controller"]["type"] != "hzd" or not spec["outputs"]:
        raise InputError(f"{source}: key 'optimize.outputs': a gait search needs an HZD controller "
                         "(controller.type = 'hzd') and its outputs in [optimize]")
    for key, names in (("outputs", spec["outputs"]), ("chart", spec["chart"])):
        for function in names:
            try:
                kinematic_function(robot, function, f"optimize.{key}")
            except InputError as exc:
                raise InputError(f"{source}: {exc}") from None
    if spec["phase_function"] not in FUNCTIONS:
        raise InputError(f"{source}: key 'optimize.phase_function': expected one of {', '.join(FUNCTIONS)}; "
                         f"got {spec['phase_function']!r}")
    if len(spec["outputs"]) != robot.nu:
        raise InputError(f"{source}: key 'optimize.outputs': robot '{robot.name}' has {robot.nu} actuators, so it "
                         f"takes {robot.nu} outputs; got {len(spec['outputs'])}")
    expected = robot.section_names
    unknown = sorted(set(spec["start"]) - set(expected))
    missing = [k for k in expected if k not in spec["start"]]
    if unknown or missing:
        key = unknown[0] if unknown else missing[0]
        raise InputError(f"{source}: key 'optimize.start.{key}': {'unknown' if unknown else 'missing'} coordinate; "
                         f"robot '{robot.name}' needs {', '.join(expected)}")
    interior = np.zeros((len(spec["outputs"]), spec["degree"] - 3))
    for output, coefficients in spec["start_interior"].items():
        key = f"{source}: key 'optimize.start_interior.{output}'"
        if output not in spec["outputs"]:
            raise InputError(f"{key}: not one of optimize.outputs ({', '.join(spec['outputs'])})")
        if len(coefficients) != spec["degree"] - 3 or not all(isinstance(c, (int, float)) for c in coefficients):
            raise InputError(f"{key}: expected {spec['degree'] - 3} numbers (degree {spec['degree']} - 3)")
        interior[spec["outputs"].index(output)] = coefficients
    own = values["controller"]["params"]
    settings = validate(own, {k: f for k, f in CONTROLLERS["hzd"].parameters.items() if k in own}, source,
                        "controller.params.")
    gait = values["controller"]["gait"]
    gait_file = (path.parent / gait if gait.endswith(".json") else gait_path(robot.name, gait)) if gait else None
    return GaitSearch(
        name=path.stem, source=source, robot=robot.name, slope_deg=values["scene"]["slope_deg"],
        friction=values["scene"]["friction"], settings=settings, outputs=tuple(spec["outputs"]),
        phase_function=spec["phase_function"], degree=spec["degree"], chart=tuple(spec["chart"]),
        speed_mps=spec["speed_mps"], torque_limit_Nm=spec["torque_limit_Nm"], min_clearance_m=spec["min_clearance_m"],
        max_eigenvalue=spec["max_eigenvalue"], tolerance=spec["tolerance"],
        start=np.concatenate([[spec["start"][k] for k in expected], interior.ravel()]), gait_file=gait_file,
        min_hip_height_m=values["stop"]["min_hip_height_m"], max_step_duration_s=values["stop"]["max_step_duration_s"])


def _gait(values: dict, robot: Robot, path: Path, source: str) -> tuple[Path | None, GaitFile | None]:
    """controller.gait's file and gait, read and checked against the scenario's robot and controller;
    (None, None) without one."""
    name = values["controller"]["gait"]
    if not name:
        return None, None
    key = f"{source}: key 'controller.gait'"
    if name.endswith(".json"):
        file = Path(name) if Path(name).is_absolute() else path.parent / name
    else:
        file = gait_path(robot.name, name)
        if not file.is_file():
            known = ", ".join(available_gaits(robot.name)) or "none"
            raise InputError(f"{key}: robot '{robot.name}' has no gait '{name}' (no file {file}); its gaits: "
                             f"{known}; or give a path ending in .json")
    try:
        gait = read_gait(file)
    except InputError as exc:
        raise InputError(f"{key}: {exc}") from exc
    if gait.robot != robot.name:
        raise InputError(f"{key}: gait file {file} is a gait of robot '{gait.robot}'; key 'robot' is '{robot.name}'")
    if gait.controller != values["controller"]["type"]:
        raise InputError(f"{key}: gait file {file} is a gait of controller '{gait.controller}'; key "
                         f"'controller.type' is '{values['controller']['type']}'")
    return file, gait


def _controller_params(values: dict, controller_class, gait_file: Path | None, gait: GaitFile | None,
                       source: str) -> dict:
    """The controller's parameters, validated: the gait's (each checked, errors naming the gait file),
    overridden key by key by the scenario's controller.params."""
    schema, own = controller_class.parameters, values["controller"]["params"]
    if gait is None:
        return validate(own, schema, source, "controller.params.", context=values)
    where = f"{source}: key 'controller.gait': {gait_file}"
    unknown = sorted(set(gait.params) - set(schema))
    if unknown:
        raise InputError(f"{where}: key 'params.{unknown[0]}': unknown parameter of controller "
                         f"'{gait.controller}'; valid keys here: {', '.join(schema)}")
    validate(gait.params, {k: f for k, f in schema.items() if k in gait.params}, where, "params.")
    return validate({**gait.params, **own}, schema, source, "controller.params.", context=values)


def _initial_state(values: dict, raw: dict, robot: Robot, gait_file: Path | None, gait: GaitFile | None,
                   source: str) -> tuple[dict[str, float], str]:
    """(section coordinates by name, section) of the initial state: initial_state.coordinates, or the
    gait's x_minus (pre-impact) when those are not given; plus initial_state.offset."""
    given, expected = values["initial_state"]["coordinates"], robot.section_names
    if gait is not None and not given:
        stated = raw.get("initial_state", {}).get("section", "pre_impact")
        if stated != "pre_impact":
            raise InputError(f"{source}: key 'initial_state.section': the initial state is the x_minus of gait file "
                             f"{gait_file}, a pre-impact state; expected 'pre_impact' or no key (got {stated!r})")
        coordinates, section = dict(gait.x_minus), "pre_impact"
        where, hint = f"{source}: key 'controller.gait': {gait_file}: key 'x_minus.", ""
    elif not given:
        raise InputError(f"{source}: key 'initial_state.coordinates': missing; expected a table of finite numbers "
                         f"(robot '{robot.name}' needs {', '.join(expected)}), or a controller.gait that gives them")
    else:
        coordinates, section = dict(given), values["initial_state"]["section"]
        where = f"{source}: key 'initial_state.coordinates."
        hint = ("; or leave initial_state.coordinates out to start from the gait's x_minus, perturbed by "
                "initial_state.offset") if gait is not None else ""
    for key in coordinates:
        if key not in expected:
            raise InputError(f"{where}{key}': unknown coordinate of robot '{robot.name}'; expected: "
                             f"{', '.join(expected)}")
    for key in expected:
        if key not in coordinates:
            raise InputError(f"{where}{key}': missing (robot '{robot.name}' needs {', '.join(expected)}){hint}")
    for key, dx in values["initial_state"]["offset"].items():
        if key not in expected:
            raise InputError(f"{source}: key 'initial_state.offset.{key}': unknown coordinate of robot "
                             f"'{robot.name}'; expected: {', '.join(expected)}")
        coordinates[key] += dx
    return coordinates, section


def _frame(values: dict, robot: Robot, coordinates: Mapping[str, float], section: str, source: str) -> str:
    """initial_state.frame, checked: on a slope, the robot's joints must turn the state with the ground."""
    frame, slope = values["initial_state"]["frame"], math.radians(values["scene"]["slope_deg"])
    if frame == GROUND and slope:
        x = np.array([coordinates[n] for n in robot.section_names])
        domain = robot.relabeling_domain if section == "pre_impact" else robot.first_domain
        try:
            Dynamics(robot, Ground(slope, values["scene"]["friction"]).axes).section_state(x, domain.constraints, frame)
        except ModelError as exc:
            raise InputError(f"{source}: key 'initial_state.frame': robot '{robot.name}' cannot start this state "
                             f"relative to a {values['scene']['slope_deg']:g} degree ground: {exc}") from exc
    return frame


def _disturbances(values: dict, control_period: float, robot: Robot, source: str) -> Disturbances:
    """The scenario's [disturbances], each None when it changes nothing."""
    mismatch, actuators, sensors = values["mismatch"], values["actuators"], values["sensors"]
    for kind in ("mismatch", "push"):
        if values[kind]["target"] == "torso" and not robot.description["torso_site"]:
            raise InputError(f"{source}: key 'disturbances.{kind}.target': robot '{robot.name}' has no torso site; "
                             "expected 'hip'")
    if len(mismatch["com_offset_m"]) != 3:
        raise InputError(f"{source}: key 'disturbances.mismatch.com_offset_m': expected [x, y, z] in m; "
                         f"got {len(mismatch['com_offset_m'])} numbers")
    mismatched = mismatch["mass_scale"] != 1 or mismatch["inertia_scale"] != 1 or any(mismatch["com_offset_m"])
    delay = sensors["delay_s"] / control_period
    if abs(delay - round(delay)) > 1e-9 * max(delay, 1.0):
        raise InputError(f"{source}: key 'disturbances.sensors.delay_s': expected a whole multiple of the control "
                         f"period {control_period:g} s, got {sensors['delay_s']:g} s")
    noises = [sensors[k] for k in ("angle_noise_rad", "rate_noise_radps", "position_noise_m", "velocity_noise_mps")]
    return Disturbances(
        push=_push(values["push"], source),
        mismatch=Mismatch(mismatch["target"], mismatch["mass_scale"], mismatch["inertia_scale"],
                          tuple(mismatch["com_offset_m"])) if mismatched else None,
        actuation=Actuation(actuators["lag_s"], actuators["torque_limit_Nm"])
        if actuators["lag_s"] or actuators["torque_limit_Nm"] else None,
        sensing=Sensing(*noises, int(round(delay)), sensors["seed"]) if any(noises) or round(delay) else None,
        terrain=_terrain(values["terrain"], source),
    )


def _push(values: dict, source: str) -> Push | None:
    """The scenario's push, or None when it has neither an impulse nor a force."""
    if values["impulse_Ns"] and values["force_N"]:
        raise InputError(f"{source}: key 'disturbances.push.force_N': give impulse_Ns or force_N, not both")
    force = values["force_N"] or values["impulse_Ns"] / values["duration_s"]
    if not force:
        return None
    return Push(values["step"], values["phase"], force, values["duration_s"], values["direction_deg"], values["target"])


def _terrain(values: dict, source: str) -> Terrain | None:
    """The scenario's terrain, or None when it has neither roughness nor a step."""
    if not values["rms_m"] and not values["step_height_m"]:
        return None
    terrain = Terrain(**values)
    key = f"{source}: key 'disturbances.terrain."
    if values["rms_m"]:
        if values["correlation_m"] < 2 * values["resolution_m"]:
            raise InputError(f"{key}correlation_m': expected at least 2 grid cells (resolution_m = "
                             f"{values['resolution_m']:g} m); got {values['correlation_m']:g} m")
        if values["length_m"] < 2 * terrain.taper_m:
            raise InputError(f"{key}length_m': expected at least the two tapers of 2 correlation_m "
                             f"({2 * terrain.taper_m:g} m); got {values['length_m']:g} m")
        if math.prod(terrain.noise_shape) > MAX_GRID_NODES:
            raise InputError(f"{key}resolution_m': {values['resolution_m']:g} m makes a grid of "
                             f"{math.prod(terrain.noise_shape)} nodes over length_m = {values['length_m']:g} m "
                             f"with 3 correlation_m of padding; expected at most {MAX_GRID_NODES}")
    if values["step_height_m"] and values["step_distance_m"] < values["start_m"]:
        raise InputError(f"{key}step_distance_m': expected the step's edge past the terrain's flat start, "
                         f"start_m = {values['start_m']:g} m; got {values['step_distance_m']:g} m")
    return terrain


def _section(name: str, robot, source: str) -> str:
    """A domain name of the robot, or '' for the default section."""
    domains = list(robot.domains)
    if name and name not in domains:
        raise InputError(f"{source}: key 'analysis.section': expected one of {', '.join(domains)}; got {name!r}")
    return name
