"""The MuJoCo model a run simulates: the robot's scene with the scenario's ground and timestep."""

from __future__ import annotations

import math

import mujoco

from bipedsim.errors import InputError, ModelError
from bipedsim.model.robot import Robot
from bipedsim.model.sources import FLOOR_GEOM
from bipedsim.model.terrain import Ground


def apply_ground(spec: mujoco.MjSpec, ground: Ground, source: str) -> None:
    """Tilt the scene's floor plane by the slope and give floor and feet the friction coefficient."""
    try:
        floor = spec.geom(FLOOR_GEOM)
    except (KeyError, ValueError):
        floor = None
    if floor is None:
        raise ModelError(f"{source}: the scene has no geom named '{FLOOR_GEOM}'")
    half = 0.5 * ground.slope
    floor.quat = [math.cos(half), 0.0, math.sin(half), 0.0]  # rotation about +y: z -> n
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity or geom is floor:
            geom.friction = [ground.friction, *geom.friction[1:]]


def compile_scene(robot: Robot, ground: Ground, timestep: float | None = None) -> mujoco.MjModel:
    """The robot's scene compiled with `ground` applied and, if given, the timestep (s)."""
    spec = robot.scene_spec()
    apply_ground(spec, ground, str(robot.source.path))
    if timestep:
        spec.option.timestep = timestep
    model = spec.compile()
    if model.nq != robot.mj_model.nq or model.nv != robot.nv:
        raise ModelError(f"{robot.source.path}: the scene adds degrees of freedom to the robot")
    return model


def control_substeps(control_period: float, timestep: float, key: str = "sim.control_period_s") -> int:
    """MuJoCo steps per control tick: the control period must be a whole multiple of the timestep."""
    ratio = control_period / timestep
    if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise InputError(f"key '{key}': expected a whole multiple of the MuJoCo timestep {timestep:g} s, "
                         f"got {control_period:g} s")
    return int(round(ratio))
