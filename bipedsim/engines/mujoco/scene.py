"""The MuJoCo model a run simulates: the robot's scene with the scenario's ground and timestep."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bipedsim.engines.mujoco.disturbances import Actuation
from bipedsim.errors import InputError, ModelError
from bipedsim.model.constraints import JointLock
from bipedsim.model.robot import Robot
from bipedsim.model.sources import FLOOR_GEOM
from bipedsim.model.terrain import FLAT_REACH_M, Ground

TERRAIN_GEOM = "terrain"
"""Name of the terrain's heightfield and prefix of its geoms' names."""
TERRAIN_BOX_HALF_THICKNESS = 0.5
"""Half thickness of the boxes of the terrain's flat stretches, m."""
TERRAIN_HFIELD_BASE = 0.1
"""Depth of the terrain's heightfield below its lowest point, m."""
TERRAIN_HIDDEN_GROUP = 5
"""Geom group of the floor plane on a terrain: one MuJoCo's viewer does not show by default."""
CLEARANCE_SENSOR = "clearance"
"""Prefix of the names of the distance sensors from the floor to each contact geom (flat ground)."""
CLEARANCE_CUTOFF = 1.0
"""Distance (m) at which those sensors saturate."""
LOCK_EQUALITY = "lock"
"""Prefix of the names of the joint equalities that hold the joints the domains lock (a knee latch)."""
LOCK_SOLREF = (0.004, 1.0)
"""Time constant (s) and damping ratio of those equalities: as stiff as the contacts, critically damped."""


def apply_ground(spec: mujoco.MjSpec, ground: Ground, source: str) -> None:
    """Tilt the scene's floor plane by the slope, give floor and feet the friction coefficient and,
    on a terrain, put the terrain's geoms in the floor's place."""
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
    if ground.terrain is not None:
        _add_terrain(spec, ground, floor)


def _add_terrain(spec: mujoco.MjSpec, ground: Ground, floor: mujoco.MjsGeom) -> None:
    """The terrain's collision geoms, tilted and rubbing like the floor, in its place: boxes for the
    flat stretches (their contact that of the plane), a heightfield for the rough patch. The floor
    plane keeps its orientation (recordings read the ground normal from it) but loses its contact, and
    is hidden (group TERRAIN_HIDDEN_GROUP), so that it neither props the feet up nor covers a step down."""
    terrain, forward, normal = ground.terrain, ground.forward, ground.normal
    look = {"quat": list(floor.quat), "friction": list(floor.friction), "rgba": list(floor.rgba),
            "material": floor.material}
    floor.contype = floor.conaffinity = 0
    floor.group = TERRAIN_HIDDEN_GROUP
    for i, (s_from, s_to, height) in enumerate(terrain.flat_pieces()):
        spec.worldbody.add_geom(name=f"{TERRAIN_GEOM}_flat{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                size=[0.5 * (s_to - s_from), FLAT_REACH_M, TERRAIN_BOX_HALF_THICKNESS],
                                pos=0.5 * (s_from + s_to) * forward + (height - TERRAIN_BOX_HALF_THICKNESS) * normal,
                                **look)
    grid = terrain.grid
    if grid is not None:
        low, span = float(grid.min()), float(np.ptp(grid))
        rows, cols = terrain.shape
        spec.add_hfield(name=TERRAIN_GEOM, nrow=rows, ncol=cols,
                        size=[0.5 * (terrain.patch_end_m - terrain.start_m), terrain.half_width_m, span,
                              TERRAIN_HFIELD_BASE],
                        userdata=((grid - low) / span).ravel().tolist())
        spec.worldbody.add_geom(name=f"{TERRAIN_GEOM}_rough", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=TERRAIN_GEOM,
                                pos=0.5 * (terrain.start_m + terrain.patch_end_m) * forward + low * normal, **look)


def compile_scene(robot: Robot, ground: Ground, timestep: float | None = None,
                  actuation: Actuation | None = None) -> mujoco.MjModel:
    """The robot's scene compiled with `ground` applied and, if given, the timestep (s) and the
    actuators' lag and limits."""
    spec = robot.scene_spec()
    apply_ground(spec, ground, str(robot.source.path))
    if actuation is not None:
        actuation.apply(spec)
    if timestep:
        spec.option.timestep = timestep
    if ground.terrain is None:
        _add_clearance_sensors(spec, robot)
    for joint in locked_joints(robot):
        spec.add_equality(name=f"{LOCK_EQUALITY}_{joint}", type=mujoco.mjtEq.mjEQ_JOINT, name1=joint,
                          active=False, solref=list(LOCK_SOLREF))
    model = spec.compile()
    if model.nq != robot.mj_model.nq or model.nv != robot.nv:
        raise ModelError(f"{robot.source.path}: the scene adds degrees of freedom to the robot")
    return model


def locked_joints(robot: Robot) -> list[str]:
    """The physical joints some domain locks, on either leg (a domain names them in the relabeled frame)."""
    names = {c.joint for domain in robot.domains.values() for c in domain.constraints if isinstance(c, JointLock)}
    return sorted(names | {robot.mirror_joint(n) for n in names})


def _add_clearance_sensors(spec: mujoco.MjSpec, robot: Robot) -> None:
    """One distance sensor from the floor to each contact point's collision geom, named
    CLEARANCE_SENSOR_<geom>: MuJoCo computes the swing foot's height above the floor with the
    position-stage sensors of every step, and the loop reads all of them as one slice. (A terrain's
    heightfield is beyond `mj_geomDistance`: the loop measures it itself.)"""
    indices = robot.mujoco_indices(robot.mj_model)
    for geom in indices.geom:
        name = mujoco.mj_id2name(robot.mj_model, mujoco.mjtObj.mjOBJ_GEOM, int(geom))
        spec.add_sensor(name=f"{CLEARANCE_SENSOR}_{name}", type=mujoco.mjtSensor.mjSENS_GEOMDIST,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=FLOOR_GEOM,
                        reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=name, cutoff=CLEARANCE_CUTOFF)


def control_substeps(control_period: float, timestep: float, key: str = "sim.control_period_s") -> int:
    """MuJoCo steps per control tick: the control period must be a whole multiple of the timestep."""
    ratio = control_period / timestep
    if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise InputError(f"key '{key}': expected a whole multiple of the MuJoCo timestep {timestep:g} s, "
                         f"got {control_period:g} s")
    return int(round(ratio))
