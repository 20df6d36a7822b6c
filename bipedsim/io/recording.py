"""Rerun recordings of runs and of analysed gaits, sent with a blueprint so that they open ready to read.

Everything is sent in columns after the run (no logging inside the simulation loop), on the
`sim_time` timeline (seconds of simulation time); per-step quantities also on the `step` timeline.
Entity layout:

  world/ground[/<geom>]            the ground plane (a thin box tilted by the slope), or a terrain's boxes and heightfield
  world/robot/<body>[/<geom>]      each body's pose; its geoms (primitives and meshes) in the body frame
  world/contact/<leg>_<point>      each contact point's ground-reaction force arrow (the robot's weight
                                   draws as FORCE_ARROW_LENGTH_M)
  world/com, world/com_ground      the centre of mass and its projection on the ground
  world/swing_path                 the swing foot's path over the last step
  world/footprints                 where every footstrike landed
  series/joint_angle/<joint>       rad (m for slides);  series/joint_rate/<joint>  rad/s (m/s)
  series/torque/<actuator>/{value,lower_limit,upper_limit}    N m
  series/output/y<i>, series/output_rate/dy<i>                the controller's virtual constraints
  series/normal_force/<leg>_<point>  N;  series/friction_use/<leg>_<point>  |f_t| / (mu f_n)
  series/energy/{kinetic,potential,total}                     J
  series/domain                    the active domain (state changes)
  step/<quantity>                  per step: length, width, period, speed, log10 of the section state's
                                   distance to the last step's, min normal force, friction margin,
                                   swing-foot clearance
  events/{footstrike,contact,fall} text entries
  analysis/eigenvalues             (analyze --record) the Poincare eigenvalues and the unit circle
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.engines.mujoco.records import RunResult
from bipedsim.io.samples import Kinematics, kinematics, normal_and_friction_use
from bipedsim.model.domains import other_leg
from bipedsim.model.sources import FLOOR_GEOM

RECORD_RATE_HZ = 100.0
"""Frames per second of simulation time in a recording."""
TIMELINE = "sim_time"
STEP_TIMELINE = "step"
GROUND_HALF_SIZE = (50.0, 2.0, 0.005)  # m: the visual extent of the infinite ground plane
FORCE_ARROW_LENGTH_M = 0.5
"""Length of a ground-reaction arrow carrying the robot's weight."""

SERIES_GROUPS = {"joint_angle": "joint angles", "joint_rate": "joint rates", "torque": "torques and limits",
                 "output": "virtual constraints y", "output_rate": "virtual constraints dy/dt",
                 "normal_force": "normal force", "friction_use": "friction use", "energy": "energy"}
STEP_PANELS = {"length_m": "step length (m)", "width_m": "step width (m)", "period_s": "period (s)",
               "speed_mps": "speed (m/s)", "log10_distance": "log10 distance to the last step's state",
               "min_normal_force_N": "min normal force (N)", "friction_margin": "friction margin (mu - |f_t|/f_n)",
               "swing_clearance_m": "swing-foot clearance (m)"}

_GEOM = mujoco.mjtGeom


def ticks_per_frame(control_period: float) -> int:
    """Control ticks between two recorded frames (`run(..., record_every=)`), for RECORD_RATE_HZ."""
    return max(1, round(1.0 / (RECORD_RATE_HZ * control_period)))


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(quat_wxyz)[..., [1, 2, 3, 0]]


def _shape(m: mujoco.MjModel, g: int):
    """The rerun archetype of geom g in its own frame, or None for types without a body shape."""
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
    if kind == _GEOM.mjGEOM_MESH:
        mesh = m.geom_dataid[g]
        vertices = m.mesh_vert[m.mesh_vertadr[mesh]: m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
        faces = m.mesh_face[m.mesh_faceadr[mesh]: m.mesh_faceadr[mesh] + m.mesh_facenum[mesh]]
        return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, albedo_factor=color)
    if kind == _GEOM.mjGEOM_HFIELD:
        return _heightfield_mesh(m, int(m.geom_dataid[g]), color)
    return None


def _open(path: Path, recording_id: str) -> rr.RecordingStream:
    rec = rr.RecordingStream(application_id="bipedsim", recording_id=recording_id)
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def _close(rec: rr.RecordingStream, blueprint: rrb.Blueprint) -> None:
    rec.send_blueprint(blueprint)
    rec.flush()
    rec.disconnect()


def _scalars(rec: rr.RecordingStream, path: str, times: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=times)], columns=rr.Scalars.columns(scalars=values))


def _log_robot(rec: rr.RecordingStream, m: mujoco.MjModel, times: np.ndarray, kin: Kinematics) -> None:
    """The ground, the robot's geometry and its body poses over time."""
    _log_ground(rec, m)
    time_column = [rr.TimeColumn(TIMELINE, duration=times)]
    for body in range(1, m.nbody):
        body_path = f"world/robot/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)}"
        rec.send_columns(body_path, indexes=time_column, columns=rr.Transform3D.columns(
            translation=kin.xpos[:, body - 1], quaternion=_xyzw(kin.xquat[:, body - 1])))
        for g in np.flatnonzero(m.geom_bodyid == body):
            shape = _shape(m, g)
            if shape is None:
                continue
            geom_path = f"{body_path}/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f'geom{g}'}"
            rec.log(geom_path, rr.Transform3D(translation=m.geom_pos[g], quaternion=_xyzw(m.geom_quat[g])), static=True)
            rec.log(geom_path, shape, static=True)
    rec.send_columns("world/com", indexes=time_column, columns=rr.Points3D.columns(positions=kin.com))
    rec.log("world/com", rr.Points3D.from_fields(radii=[0.02], colors=[[230, 160, 30]]), static=True)
    normal = _ground_normal(m)
    rec.send_columns("world/com_ground", indexes=time_column,
                     columns=rr.Points3D.columns(positions=kin.com - np.outer(kin.com @ normal, normal)))
    rec.log("world/com_ground", rr.Points3D.from_fields(radii=[0.015], colors=[[160, 110, 20]]), static=True)


def _log_ground(rec: rr.RecordingStream, m: mujoco.MjModel) -> None:
    """The ground: the floor plane, GROUND_HALF_SIZE of it; or, on a terrain (the floor's contact off),
    the world's colliding geoms instead, its boxes cut to GROUND_HALF_SIZE along the walk and across it."""
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    color = [[90, 110, 130]]
    terrain = [g for g in np.flatnonzero(m.geom_bodyid == 0) if g != floor and m.geom_contype[g]]
    if m.geom_contype[floor] or not terrain:
        rec.log("world/ground", rr.Boxes3D(half_sizes=[GROUND_HALF_SIZE], centers=[[0, 0, -GROUND_HALF_SIZE[2]]],
                                           quaternions=[_xyzw(m.geom_quat[floor])], colors=color,
                                           fill_mode="solid"), static=True)
        return
    for g in terrain:
        path = f"world/ground/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f'geom{g}'}"
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, m.geom_quat[g])
        along = rotation.reshape(3, 3)[:, 0]  # a terrain geom's x axis: the walking direction
        centre = m.geom_pos[g].copy()
        if m.geom_type[g] == _GEOM.mjGEOM_BOX:
            s, size = float(centre @ along), m.geom_size[g]
            low, high = max(s - size[0], -GROUND_HALF_SIZE[0]), min(s + size[0], GROUND_HALF_SIZE[0])
            if high <= low:
                continue
            centre += (0.5 * (low + high) - s) * along
            shape = rr.Boxes3D(half_sizes=[[0.5 * (high - low), min(size[1], GROUND_HALF_SIZE[1]), size[2]]],
                               colors=color, fill_mode="solid")
        else:
            shape = _shape(m, g)
        rec.log(path, rr.Transform3D(translation=centre, quaternion=_xyzw(m.geom_quat[g])), static=True)
        rec.log(path, shape, static=True)


HEIGHTFIELD_VERTICES = 200_000
"""Most vertices of a heightfield's mesh in a recording: a finer grid is drawn at every k-th node."""


def _heightfield_mesh(m: mujoco.MjModel, field: int, color: np.ndarray) -> rr.Mesh3D:
    """A heightfield as a triangle mesh in its geom's frame, on MuJoCo's triangles (each cell split
    along its diagonal from (x, y) to (x + dx, y + dy))."""
    rows, cols = int(m.hfield_nrow[field]), int(m.hfield_ncol[field])
    heights = m.hfield_data[m.hfield_adr[field]: m.hfield_adr[field] + rows * cols].reshape(rows, cols)
    stride = max(1, int(np.ceil(np.sqrt(rows * cols / HEIGHTFIELD_VERTICES))))
    r_index, c_index = np.unique(np.r_[np.arange(0, rows, stride), rows - 1]), np.unique(np.r_[np.arange(0, cols, stride), cols - 1])
    x_half, y_half, top, _ = m.hfield_size[field]
    x, y = np.meshgrid(np.linspace(-x_half, x_half, cols)[c_index], np.linspace(-y_half, y_half, rows)[r_index])
    vertices = np.column_stack([x.ravel(), y.ravel(), top * heights[np.ix_(r_index, c_index)].ravel()])
    n_c = len(c_index)
    corner = (np.arange(len(r_index) - 1)[:, None] * n_c + np.arange(n_c - 1)[None, :]).ravel()
    triangles = np.concatenate([np.column_stack([corner, corner + 1, corner + n_c + 1]),
                                np.column_stack([corner, corner + n_c + 1, corner + n_c])])
    return rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, albedo_factor=color)


def _ground_normal(m: mujoco.MjModel) -> np.ndarray:
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, m.geom_quat[floor])
    return rotation.reshape(3, 3)[:, 2]


def _log_joints_and_torques(rec: rr.RecordingStream, m: mujoco.MjModel, times: np.ndarray, samples: dict) -> None:
    scalar_joints = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for j in range(m.njnt):
        if int(m.jnt_type[j]) in scalar_joints:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            _scalars(rec, f"series/joint_angle/{name}", times, samples["qpos"][:, m.jnt_qposadr[j]])
            _scalars(rec, f"series/joint_rate/{name}", times, samples["qvel"][:, m.jnt_dofadr[j]])
    ends = times[[0, -1]]
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        _scalars(rec, f"series/torque/{name}/value", times, samples["ctrl"][:, a])
        if m.actuator_ctrllimited[a]:
            for bound, value in zip(("lower_limit", "upper_limit"), m.actuator_ctrlrange[a]):
                _scalars(rec, f"series/torque/{name}/{bound}", ends, np.full(2, value))
                rec.log(f"series/torque/{name}/{bound}", rr.SeriesLines.from_fields(colors=[[200, 60, 60]]), static=True)


def _log_samples(rec: rr.RecordingStream, sim: Simulation, samples: dict, kin: Kinematics) -> None:
    """Everything per sample: robot, joints, torques, outputs, contact forces, energy, domain."""
    m, times = sim.model, samples["time"]
    _log_robot(rec, m, times, kin)
    _log_joints_and_torques(rec, m, times, samples)
    for i in range(samples["output"].shape[1] if samples["output"].ndim == 2 else 0):
        _scalars(rec, f"series/output/y{i}", times, samples["output"][:, i])
        _scalars(rec, f"series/output_rate/dy{i}", times, samples["output_rate"][:, i])
    for name, values in (("kinetic", kin.kinetic), ("potential", kin.potential), ("total", kin.kinetic + kin.potential)):
        _scalars(rec, f"series/energy/{name}", times, values)
    change = np.flatnonzero(np.r_[True, samples["domain"][1:] != samples["domain"][:-1]])
    rec.send_columns("series/domain", indexes=[rr.TimeColumn(TIMELINE, duration=times[change])],
                     columns=rr.StateChange.columns(state=samples["domain"][change].tolist()))

    if "contact_force" not in samples:
        return
    forces = samples["contact_force"]
    normal, use = normal_and_friction_use(forces, sim.ground)
    scale = FORCE_ARROW_LENGTH_M / (sim.dynamics.mass * np.linalg.norm(sim.robot.model.gravity.linear))
    time_column = [rr.TimeColumn(TIMELINE, duration=times)]
    for i, point in enumerate(sim.ids.contact_points):
        label = f"{point.leg}_{point.name}"
        _scalars(rec, f"series/normal_force/{label}", times, normal[:, i])
        _scalars(rec, f"series/friction_use/{label}", times, use[:, i])
        rec.send_columns(f"world/contact/{label}", indexes=time_column, columns=rr.Arrows3D.columns(
            origins=kin.points[:, i], vectors=forces[:, i] * scale))
        rec.log(f"world/contact/{label}", rr.Arrows3D.from_fields(colors=[[220, 40, 40]], radii=[0.006]), static=True)


def _log_steps(rec: rr.RecordingStream, sim: Simulation, result: RunResult, samples: dict, kin: Kinematics) -> None:
    """The per-step panel, the swing foot's path, the footprints and the event log."""
    steps = result.steps
    if not steps:
        return
    reference = steps[-1].pre_impact
    distance = [float(np.max(np.abs(r.pre_impact - reference))) for r in steps]
    values = {
        "length_m": [r.step_length for r in steps], "width_m": [r.step_width for r in steps],
        "period_s": [r.period for r in steps], "speed_mps": [r.speed for r in steps],
        "log10_distance": [math.log10(x) if x > 0 else math.nan for x in distance],
        "min_normal_force_N": [r.min_normal_force for r in steps],
        "friction_margin": [sim.ground.friction - r.max_friction_ratio for r in steps],
        "swing_clearance_m": [r.swing_clearance for r in steps],
    }
    indexes = [rr.TimeColumn(STEP_TIMELINE, sequence=[r.index for r in steps]),
               rr.TimeColumn(TIMELINE, duration=[r.time for r in steps])]
    for key, column in values.items():
        rec.send_columns(f"step/{key}", indexes=indexes, columns=rr.Scalars.columns(scalars=column))
        rec.log(f"step/{key}", rr.SeriesPoints.from_fields(markers=["circle"], marker_sizes=[3]), static=True)

    names = sim.robot.section_names
    texts = [f"step {r.index}: {other_leg(r.stance)} foot strikes; pre-impact "
             + ", ".join(f"{n} = {x:.4f}" for n, x in zip(names, r.pre_impact)) for r in steps]
    rec.send_columns("events/footstrike", indexes=[rr.TimeColumn(TIMELINE, duration=[r.time for r in steps])],
                     columns=rr.TextLog.columns(text=texts, level=["INFO"] * len(texts)))

    # The swing foot (the first contact point of the leg not in stance) over each step, and the footprints.
    times, stance = samples["time"], samples["stance"]
    foot_of = {leg: next(i for i, p in enumerate(sim.ids.contact_points) if p.leg == leg) for leg in ("left", "right")}
    start = 0.0
    footprints = []
    for r in steps:
        inside = (times >= start) & (times <= r.time) & (stance == r.stance)
        path = kin.points[inside, foot_of[other_leg(r.stance)]]
        rec.set_time(TIMELINE, duration=r.time)
        if len(path) > 1:
            rec.log("world/swing_path", rr.LineStrips3D([path], colors=[[60, 160, 220]], radii=[0.004]))
        if len(path):
            footprints.append(path[-1])
            rec.log("world/footprints", rr.Points3D(footprints, colors=[[40, 40, 40]], radii=[0.015]))
        start = r.time


def _log_events(rec: rr.RecordingStream, sim: Simulation, result: RunResult) -> None:
    others = [e for e in result.events if e.guard_of != sim.robot.relabeling_domain.name]
    if others:
        texts = [f"step {e.step}: {e.what} {e.kind.replace('_', '-')}" + (" (scuff)" if e.scuff else "")
                 + (f", guard of {e.guard_of}" if e.guard_of else "") for e in others]
        rec.send_columns("events/contact", indexes=[rr.TimeColumn(TIMELINE, duration=[e.time for e in others])],
                         columns=rr.TextLog.columns(text=texts, level=["WARN" if e.scuff else "INFO" for e in others]))
    if result.fell:
        rec.set_time(TIMELINE, duration=result.fall_time)
        rec.log("events/fall", rr.TextLog(result.fall_reason, level="WARN"))


def _blueprint(with_outputs: bool, with_steps: bool, with_eigenvalues: bool = False) -> rrb.Blueprint:
    """3D view and event log on the left, the grouped time series in tabs, the per-step panel."""
    groups = [g for g in SERIES_GROUPS if with_outputs or not g.startswith("output")]
    series = [rrb.TimeSeriesView(origin=f"series/{g}", name=SERIES_GROUPS[g]) for g in groups]
    series.append(rrb.StateTimelineView(origin="series/domain", name="active domain"))
    left = [rrb.Spatial3DView(origin="world", name="robot"), rrb.TextLogView(origin="events", name="events")]
    if with_eigenvalues:
        left.insert(1, rrb.Spatial2DView(origin="analysis", name="Poincare eigenvalues"))
    columns = [rrb.Vertical(*left, row_shares=[3] + [1] * (len(left) - 1)), rrb.Tabs(*series)]
    if with_steps:
        columns.append(rrb.Grid(*[rrb.TimeSeriesView(origin=f"step/{key}", name=title)
                                  for key, title in STEP_PANELS.items()], grid_columns=2, name="per step"))
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=True)


def write_recording(path: Path, sim: Simulation, result: RunResult, recording_id: str) -> None:
    """Write a MuJoCo run (recorded: `run(..., record_every=n)`) to a .rrd file. The per-step distance
    is to the last step's pre-impact state (the run's estimate of its fixed point)."""
    samples = result.trajectory.arrays()
    kin = kinematics(sim.model, sim.ids.site, samples["qpos"], samples["qvel"])
    rec = _open(path, recording_id)
    if len(samples["time"]):
        _log_samples(rec, sim, samples, kin)
    _log_steps(rec, sim, result, samples, kin)
    _log_events(rec, sim, result)
    _close(rec, _blueprint(samples["output"].size > 0, bool(result.steps)))


def write_analysis_recording(path: Path, sim: Simulation, samples: dict[str, np.ndarray], recording_id: str,
                             eigenvalues: np.ndarray, orbit: RunResult | None = None) -> None:
    """An analysed gait: one step of the orbit through its fixed point (`samples`: a MuJoCo trajectory's
    or `hybrid_step_samples`; `orbit`: the MuJoCo run whose events are logged, if it came from one) and
    its Poincare eigenvalues against the unit circle (imaginary part up)."""
    kin = kinematics(sim.model, sim.ids.site, samples["qpos"], samples["qvel"])
    rec = _open(path, recording_id)
    _log_samples(rec, sim, samples, kin)
    if orbit is not None:
        _log_events(rec, sim, orbit)
    angle = np.linspace(0.0, 2 * math.pi, 181)
    rec.log("analysis/unit_circle", rr.LineStrips2D([np.c_[np.cos(angle), -np.sin(angle)]], colors=[[120, 120, 120]],
                                                     radii=[0.005]), static=True)
    rec.log("analysis/eigenvalues", rr.Points2D(np.c_[eigenvalues.real, -eigenvalues.imag], radii=[0.03],
                                                colors=[[220, 40, 40] if abs(w) >= 1 else [40, 140, 60] for w in eigenvalues],
                                                labels=[f"{abs(w):.3f}" for w in eigenvalues]), static=True)
    _close(rec, _blueprint(samples["output"].size > 0, False, with_eigenvalues=True))
