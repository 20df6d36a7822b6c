"""Rerun recordings of MuJoCo runs: geometry, poses, joint angles, torques, contact forces, events.

Everything is sent in columns after the run (no logging inside the simulation loop), on the
`sim_time` timeline (seconds of simulation time). Entity layout:

  world/floor                     the ground plane (a thin box tilted by the slope)
  world/robot/<body>              per-frame pose of each robot body
  world/robot/<body>/<geom>       its geoms (static shapes in the body frame)
  joints/<joint>                  joint positions, rad or m
  torques/<actuator>              actuator torques, N m
  contact/<leg>/<point>/normal_force   each contact point's normal force, N
  events/footstrike               one text entry per footstrike
  events/contact                  every other event (onsets, lift-offs, joint guards, scuffs)
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.engines.mujoco.records import RunResult
from bipedsim.model.domains import other_leg
from bipedsim.model.sources import FLOOR_GEOM

TIMELINE = "sim_time"
FLOOR_HALF_SIZE = (50.0, 2.0, 0.005)  # m: the visual extent of the infinite floor plane

_GEOM = mujoco.mjtGeom


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(quat_wxyz)[..., [1, 2, 3, 0]]


def _shape(m: mujoco.MjModel, g: int):
    """The rerun archetype of geom g in its own frame, or None for unsupported types."""
    size, color = m.geom_size[g], (m.geom_rgba[g] * 255).astype(np.uint8)
    kind = m.geom_type[g]
    if kind == _GEOM.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if kind == _GEOM.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if kind == _GEOM.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
    if kind == _GEOM.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color], fill_mode="solid")
    if kind == _GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    return None


def write_recording(path: Path, sim: Simulation, result: RunResult, scenario_name: str) -> None:
    """Write the run's trajectory (it must have been recorded: `run(..., record_every=n)`) to a .rrd file."""
    m, robot = sim.model, sim.robot
    samples = result.trajectory.arrays()
    times = samples["time"]
    rec = rr.RecordingStream(application_id="bipedsim", recording_id=scenario_name)
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    rec.log("world/floor", rr.Boxes3D(half_sizes=[FLOOR_HALF_SIZE], centers=[[0, 0, -FLOOR_HALF_SIZE[2]]],
                                      quaternions=[_xyzw(m.geom_quat[floor])], colors=[[90, 110, 130]],
                                      fill_mode="solid"), static=True)

    time_column = [rr.TimeColumn(TIMELINE, duration=times)]
    for body in range(1, m.nbody):
        body_path = f"world/robot/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)}"
        rec.send_columns(body_path, indexes=time_column, columns=rr.Transform3D.columns(
            translation=samples["xpos"][:, body - 1], quaternion=_xyzw(samples["xquat"][:, body - 1])))
        for g in np.flatnonzero(m.geom_bodyid == body):
            shape = _shape(m, g)
            if shape is None:
                continue
            geom_path = f"{body_path}/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f'geom{g}'}"
            rec.log(geom_path, rr.Transform3D(translation=m.geom_pos[g], quaternion=_xyzw(m.geom_quat[g])), static=True)
            rec.log(geom_path, shape, static=True)

    scalar_joints = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for j in range(m.njnt):
        if int(m.jnt_type[j]) in scalar_joints:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            rec.send_columns(f"joints/{name}", indexes=time_column,
                             columns=rr.Scalars.columns(scalars=samples["qpos"][:, m.jnt_qposadr[j]]))
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        rec.send_columns(f"torques/{name}", indexes=time_column, columns=rr.Scalars.columns(scalars=samples["ctrl"][:, a]))
    for i, point in enumerate(sim.ids.contact_points):
        rec.send_columns(f"contact/{point.leg}/{point.name}/normal_force", indexes=time_column,
                         columns=rr.Scalars.columns(scalars=samples["normal_force"][:, i]))

    if result.steps:
        names = robot.section_names
        texts = [f"step {r.index}: {other_leg(r.stance)} foot strikes; pre-impact "
                 + ", ".join(f"{n} = {x:.4f}" for n, x in zip(names, r.pre_impact)) for r in result.steps]
        rec.send_columns("events/footstrike", indexes=[rr.TimeColumn(TIMELINE, duration=[r.time for r in result.steps])],
                         columns=rr.TextLog.columns(text=texts, level=["INFO"] * len(texts)))
    others = [e for e in result.events if e.guard_of != robot.relabeling_domain.name]
    if others:
        texts = [f"step {e.step}: {e.what} {e.kind.replace('_', '-')}" + (" (scuff)" if e.scuff else "")
                 + (f", guard of {e.guard_of}" if e.guard_of else "") for e in others]
        rec.send_columns("events/contact", indexes=[rr.TimeColumn(TIMELINE, duration=[e.time for e in others])],
                         columns=rr.TextLog.columns(text=texts, level=["WARN" if e.scuff else "INFO" for e in others]))
    if result.fell:
        rec.set_time(TIMELINE, duration=result.sim_time)
        rec.log("events/fall", rr.TextLog(result.fall_reason, level="WARN"))
    rec.flush()
    rec.disconnect()

