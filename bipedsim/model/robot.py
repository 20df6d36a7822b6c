"""One robot source, two engines: a robot loaded into MuJoCo and, from the same file, into Pinocchio.

`Robot` reads a model folder (`bipedsim.model.description`), builds both models from its source
(`bipedsim.model.sources`: MJCF, or a URDF from an installed package), and maps names and
coordinates between them: joints, contact points and their sensors, sites, the section coordinates,
the roles of coordinates, and the domains (`bipedsim.model.domains`).

Coordinate conventions (converted here and nowhere else):
  * MuJoCo free joint: qpos = (p_W, quat_wxyz), qvel = (v_W world frame, omega_B body frame).
  * Pinocchio free flyer: q = (p_W, quat_xyzw), v = (v_B body frame, omega_B body frame).
  * Ball joints: quaternion order differs as above; angular velocity is local in both.
  * Hinge and slide joints: identical.
So qvel = T(q) v with T = blockdiag(R_WB, I) on a free joint and I elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from bipedsim import MODELS_DIR
from bipedsim.errors import InputError, ModelError
from bipedsim.model.coordinates import BASE_COORDINATES, JOINT, Coordinate, set_values
from bipedsim.model.description import CONTACT_POINT_SCHEMA, CONTACT_SENSOR_LAYOUT, read_description, validated
from bipedsim.model.domains import LEGS, Domain, build_domains
from bipedsim.model.sources import CONTACT_SENSOR_INTPRM, ContactGeometry, MjcfSource, MujocoOptions, UrdfSource
from bipedsim.numerics import newton

_FREE, _BALL, _SLIDE, _HINGE = (int(t) for t in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL,
                                                  mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE))
_WXYZ_TO_XYZW = np.array([3, 0, 1, 2])  # where MuJoCo's w, x, y, z go in Pinocchio's (x, y, z, w)
_REDUCE_NETFORCE = CONTACT_SENSOR_INTPRM[1]  # sensor_intprm[1] of a contact sensor with reduce='netforce'
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def available_robots() -> tuple[str, ...]:
    """Names of the model folders that have a robot.toml."""
    return tuple(sorted(p.parent.name for p in MODELS_DIR.glob("*/robot.toml")))


@dataclass(frozen=True)
class ContactPoint:
    """A declared contact point of a leg: a foot, or a heel or toe. Its site is a Pinocchio frame."""

    leg: str
    name: str
    site: str
    geom: str
    sensor: str
    frame_id: int
    radius: float = 0.0
    """URDF robots: the sphere about the site that meets the ground; it rolls, so the contact is its
    lowest point (`bipedsim.model.constraints.FrameContact.rolling_radius`). 0: the site is the contact."""


@dataclass(frozen=True)
class Leg:
    """One leg: its contact points (the first is the foot) and the joints that level its foot."""

    name: str
    contacts: tuple[ContactPoint, ...]
    ankle_q: np.ndarray  # q indices of the joints that level the foot (empty: none)
    ankle_v: np.ndarray  # their v indices

    @property
    def frame_id(self) -> int:
        """The foot's Pinocchio frame (step lengths, the default guard and contact)."""
        return self.contacts[0].frame_id

    def contact_point(self, name: str | None = None) -> ContactPoint | None:
        """The contact point called `name` (None: the foot), or None if the leg has none of that name."""
        return self.contacts[0] if name is None else next((c for c in self.contacts if c.name == name), None)


@dataclass(frozen=True)
class MujocoIndices:
    """Indices of the robot's named elements in one compiled MuJoCo model (a scene adds geoms, so
    geom ids differ between the robot-only model and a scene). Contact points are listed leg by leg
    in LEGS order, each leg's in robot.toml order."""

    contact_points: tuple[ContactPoint, ...]
    site: np.ndarray  # per contact point
    geom: np.ndarray
    sensor_adr: np.ndarray  # first of [contacts, f_x, f_y, f_z] in sensordata (CONTACT_SENSOR_LAYOUT)
    hip_site: int
    torso_site: int | None

    def of_leg(self, leg: str) -> np.ndarray:
        """Positions in these arrays of the leg's contact points."""
        return np.array([i for i, c in enumerate(self.contact_points) if c.leg == leg], dtype=int)


@dataclass(frozen=True)
class SignedPermutation:
    """x' = sign * x[index]: the relabeling of q, v or u under the left/right mirror (tutorial Remark 14)."""

    index: np.ndarray
    sign: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.sign * x[self.index]

    def matrix(self) -> np.ndarray:
        n = len(self.index)
        P = np.zeros((n, n))
        P[np.arange(n), self.index] = self.sign
        return P


@dataclass(frozen=True)
class Mirror:
    """Left/right relabeling of configurations, velocities and actuator torques.

    Swapping the legs of a robot that is symmetric about its sagittal plane, and flipping the sign of
    roll and yaw angles, maps a state with the right leg in stance onto one with the left leg in
    stance (tutorial sec. 6.1, the map T_q). Each map is an involution.
    """

    q: SignedPermutation
    v: SignedPermutation
    u: SignedPermutation


class Robot:
    """A biped loaded from `models/<name>/`: MuJoCo and Pinocchio models of one source, with name maps.

    Attributes:
        name: model folder name.
        source: where the physics comes from (MjcfSource or UrdfSource); `source.kind` is 'mjcf' or 'urdf'.
        model: Pinocchio model (gravity taken from the MuJoCo model).
        mj_model: MuJoCo model of the robot alone (the scene adds only static geoms).
        legs: the two legs, by label.
        B: actuation matrix (nv x nu) in Pinocchio velocity coordinates: generalized force = B u.
        mirror: the left/right relabeling maps.
        section: the Poincare-section coordinates, named by `section_names` (angles, then "d"-rates).
        domains: the domains by name; `first_domain` starts a step, `relabeling_domain` ends it.
        scuffing_exemption: the swing foot may pass through the ground (straight-legged compass walkers).
    """

    def __init__(self, directory: Path):
        self.directory = directory
        self.name = directory.name
        toml_path = directory / "robot.toml"
        if not toml_path.is_file():
            raise ModelError(f"{directory}: no robot.toml; known robots: {', '.join(available_robots())}")
        self.description = read_description(toml_path)
        self._source = str(toml_path)
        self._contact_entries = {leg: [self._contact_entry(leg, i, raw) for i, raw in
                                       enumerate(self.description["legs"][leg]["contacts"])] for leg in LEGS}
        self.source = self._model_source(toml_path)
        self.planar = self.description["planar"]
        self.leg_length = self.description["leg_length_m"]
        self.scuffing_exemption = self.description["scuffing_exemption"]

        try:
            self.mj_model = self.source.robot_spec().compile()
        except ValueError as exc:
            raise ModelError(f"{self.source.path}: MuJoCo cannot compile it: {exc}") from exc
        self.model = self.source.pinocchio_model()
        self.model.gravity.linear = np.array(self.mj_model.opt.gravity)
        if self.model.nv != self.mj_model.nv:
            raise ModelError(
                f"{self.source.path}: Pinocchio reads {self.model.nv} DOF, MuJoCo {self.mj_model.nv}; "
                "keep the robot alone in its MJCF (no static bodies before it)"
            )
        self.nq, self.nv, self.nu = self.model.nq, self.model.nv, self.mj_model.nu
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self._build_coordinate_maps()
        self.legs = {label: self._leg(label) for label in LEGS}
        self.hip_frame_id = self.frame_id(self.description["hip_site"], "hip_site")
        self.mujoco_indices(self.mj_model)  # checks every name now
        self.B = self._actuation_matrix()
        self.mirror = self._mirror()
        self.section, self.section_names = self._section()
        self._solve_v = np.array([self.joint_index(n, "section.solve")[1] for n in self.description["section"]["solve"]],
                                 dtype=int)
        self.roles = {role: self.coordinate(name, f"roles.{role}") for role, name in self.description["roles"].items()}
        self.leg_roles = {leg: {role: self.coordinate(name, f"legs.{leg}.roles.{role}")
                                for role, name in self.description["legs"][leg]["roles"].items()} for leg in LEGS}
        self.domains: dict[str, Domain] = build_domains(self, self.description["domains"], self._source)
        self.relabeling_domain = next(d for d in self.domains.values() if d.relabel)
        self.first_domain = self.domains[self.relabeling_domain.next]

    # ----------------------------------------------------------------------------- sources
    def _contact_entry(self, leg: str, i: int, raw: dict) -> dict:
        entry = validated(raw, CONTACT_POINT_SCHEMA, self._source, f"legs.{leg}.contacts[{i}].")
        entry["geom"] = entry["geom"] or f"{entry['site']}_collision"
        entry["sensor"] = entry["sensor"] or f"{entry['site']}_contact"
        return entry

    def _model_source(self, toml_path: Path) -> MjcfSource | UrdfSource:
        d = self.description
        if d["mjcf"]:
            source = MjcfSource(self.directory / d["mjcf"], self.directory / d["scene"])
            for key, path in (("mjcf", source.robot_path), ("scene", source.scene_path)):
                if not path.is_file():
                    raise ModelError(f"{toml_path}: key '{key}': file {path} does not exist")
            return source
        urdf = d["urdf"]
        if len(urdf["contact_solref"]) != 2:
            raise ModelError(f"{toml_path}: key 'urdf.contact_solref': expected (time constant, damping ratio)")
        contacts = tuple(ContactGeometry(e["site"], e["geom"], e["sensor"], e["radius"])
                         for leg in LEGS for e in self._contact_entries[leg])
        named = [c.site for c in contacts] + [d["hip_site"]] + ([d["torso_site"]] if d["torso_site"] else [])
        sites = tuple(dict.fromkeys(named))
        if len(urdf["contact_friction"]) != 3:
            raise ModelError(f"{toml_path}: key 'urdf.contact_friction': expected (sliding, torsional, rolling)")
        return UrdfSource(urdf["package"], urdf["robot"], sites, contacts, str(toml_path), MujocoOptions(
            urdf["timestep_s"], tuple(urdf["contact_solref"]), urdf["contact_condim"],
            tuple(urdf["contact_friction"]), urdf["cone"], urdf["impratio"], urdf["effort_limit_Nm"]))

    def scene_spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec of the robot in its scene (floor named FLOOR_GEOM), for the MuJoCo engine to compile."""
        return self.source.scene_spec()

    # ----------------------------------------------------------------------------- name maps
    def _mj_id(self, objtype: mujoco.mjtObj, name: str, key: str, model: mujoco.MjModel | None = None) -> int:
        index = mujoco.mj_name2id(self.mj_model if model is None else model, objtype, name)
        if index < 0:
            raise ModelError(f"{self._source}: key '{key}': {self.source.path.name} has no "
                             f"{objtype.name[6:].lower()} '{name}'")
        return index

    def mujoco_indices(self, model: mujoco.MjModel) -> MujocoIndices:
        """Ids of the contact points' sites, geoms and sensors and of the hip and torso sites in `model`
        (the robot's MuJoCo model or a scene including it)."""
        points, sites, geoms, adrs = [], [], [], []
        for leg in LEGS:
            for i, (entry, point) in enumerate(zip(self._contact_entries[leg], self.legs[leg].contacts)):
                key = f"legs.{leg}.contacts[{i}]"
                sites.append(self._mj_id(mujoco.mjtObj.mjOBJ_SITE, entry["site"], key + ".site", model))
                geoms.append(self._mj_id(mujoco.mjtObj.mjOBJ_GEOM, entry["geom"], key + ".geom", model))
                sensor = self._mj_id(mujoco.mjtObj.mjOBJ_SENSOR, entry["sensor"], key + ".sensor", model)
                if model.sensor_type[sensor] != int(mujoco.mjtSensor.mjSENS_CONTACT) or model.sensor_dim[sensor] != 4 \
                        or model.sensor_intprm[sensor][1] != _REDUCE_NETFORCE:
                    raise ModelError(f"{self._source}: key '{key}.sensor': expected a contact sensor with "
                                     f"{CONTACT_SENSOR_LAYOUT}")
                adrs.append(int(model.sensor_adr[sensor]))
                points.append(point)
        hip = self._mj_id(mujoco.mjtObj.mjOBJ_SITE, self.description["hip_site"], "hip_site", model)
        torso_name = self.description["torso_site"]
        torso = self._mj_id(mujoco.mjtObj.mjOBJ_SITE, torso_name, "torso_site", model) if torso_name else None
        return MujocoIndices(tuple(points), np.array(sites), np.array(geoms), np.array(adrs), hip, torso)

    def frame_id(self, name: str, key: str = "frame") -> int:
        """Pinocchio frame of a body, joint or site (MJCF) or of a link or joint (URDF)."""
        if not self.model.existFrame(name):
            raise ModelError(f"{self._source}: key '{key}': Pinocchio model has no frame '{name}'")
        return self.model.getFrameId(name)

    def joint_index(self, name: str, key: str = "joint") -> tuple[int, int]:
        """(q index, v index) in Pinocchio coordinates of a 1-DOF MuJoCo joint."""
        jid = self._mj_id(mujoco.mjtObj.mjOBJ_JOINT, name, key)
        if self.mj_model.jnt_type[jid] not in (_HINGE, _SLIDE):
            raise ModelError(f"{self._source}: key '{key}': joint '{name}' is not a hinge or slide joint")
        return int(self._q_of_qpos[self.mj_model.jnt_qposadr[jid]]), int(self._v_of_qvel[self.mj_model.jnt_dofadr[jid]])

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """The hinge and slide joints of the MuJoCo model, by name: the joints `joint_index` takes."""
        m = self.mj_model
        return tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
                     if m.jnt_type[j] in (_HINGE, _SLIDE))

    def parameter_joint(self, name: str, key: str) -> tuple[int, int]:
        """`joint_index` of a joint that a controller parameter `key` names (not robot.toml): an
        InputError naming the key, the robot and its joints, to which a scenario adds its file."""
        if name not in self.joint_names:
            raise InputError(f"key '{key}': robot '{self.name}' has no hinge or slide joint '{name}'; its joints: "
                             f"{', '.join(self.joint_names)}")
        return self.joint_index(name, key)

    def coordinate(self, name: str, key: str = "coordinate") -> Coordinate:
        """A hinge or slide joint by name, or a floating-base coordinate (`base.roll`, `base.pitch`,
        `base.yaw`, `base.height`: bipedsim.model.coordinates)."""
        if name in BASE_COORDINATES:
            if not self._free_joints:
                raise ModelError(f"{self._source}: key '{key}': '{name}' needs a floating base (a free root "
                                 f"joint); {self.source.path.name} has none")
            _, _, iq, iv = self._free_joints[0]
            return Coordinate(name, BASE_COORDINATES[name], iq, iv, self.nv)
        iq, iv = self.joint_index(name, key)
        return Coordinate(name, JOINT, iq, iv, self.nv)

    def contact_point(self, leg: str, name: str | None = None, key: str = "point") -> ContactPoint:
        """A leg's contact point by name (None: its foot)."""
        point = self.legs[leg].contact_point(name)
        if point is None:
            raise ModelError(f"{self._source}: key '{key}': the {leg} leg has no contact point '{name}'; its "
                             f"contact points: {', '.join(c.name for c in self.legs[leg].contacts)}")
        return point

    def role(self, role: str, user: str, leg: str | None = None) -> Coordinate:
        """The coordinate that plays `role` (robot.toml `roles`, or `legs.<leg>.roles`), for `user`."""
        roles = self.roles if leg is None else self.leg_roles[leg]
        if role not in roles:
            where = "[roles]" if leg is None else f"[legs.{leg}.roles]"
            raise ModelError(f"{self._source}: {user} needs the role '{role}'; declare it in {where}")
        return roles[role]

    def _leg(self, label: str) -> Leg:
        names = self.description["legs"][label]
        ankles = names["ankle_joints"]
        if len(ankles) not in (0, 2):
            raise ModelError(f"{self._source}: key 'legs.{label}.ankle_joints': expected two joints (pitch and "
                             f"roll of the foot), got {len(ankles)}")
        ankle_q, ankle_v = (np.array(i, dtype=int).reshape(-1) for i in
                            zip(*(self.joint_index(n, f"legs.{label}.ankle_joints") for n in ankles))) \
            if ankles else (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
        entries = self._contact_entries[label]
        if not entries:
            raise ModelError(f"{self._source}: key 'legs.{label}.contacts': a leg needs at least one contact point")
        if len({e["name"] for e in entries}) != len(entries):
            raise ModelError(f"{self._source}: key 'legs.{label}.contacts': contact point names repeat")
        contacts = tuple(ContactPoint(label, e["name"], e["site"], e["geom"], e["sensor"],
                                      self.frame_id(e["site"], f"legs.{label}.contacts[{i}].site"), e["radius"])
                         for i, e in enumerate(entries))
        return Leg(name=label, contacts=contacts, ankle_q=ankle_q, ankle_v=ankle_v)

    # ------------------------------------------------------------------ qpos/qvel <-> q/v maps
    def _build_coordinate_maps(self) -> None:
        """Match every MuJoCo joint to its Pinocchio coordinates by name.

        Pinocchio merges several joints of one body into `Composite_<first joint>`; its sub-joints
        take consecutive coordinates in MuJoCo's order.
        """
        m = self.mj_model
        mj_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        q_of_qpos = np.full(m.nq, -1)
        v_of_qvel = np.full(m.nv, -1)
        self._free_joints: list[tuple[int, int, int, int]] = []  # (qposadr, dofadr, q idx, v idx)
        self._ball_joints: list[tuple[int, int]] = []  # (q idx, v idx)
        vector_q, vector_v = [], []  # Pinocchio indices of hinge and slide coordinates
        for jid in range(1, self.model.njoints):
            pin_name = self.model.names[jid]
            joint = self.model.joints[jid]
            first = pin_name.removeprefix("Composite_")
            if first not in mj_names:
                raise ModelError(f"{self.source.path}: Pinocchio joint '{pin_name}' has no MuJoCo joint; "
                                 "give every joint a unique name")
            count = len(joint.extract().joints) if pin_name.startswith("Composite_") else 1
            iq, iv = joint.idx_q, joint.idx_v
            for mj_joint in range(mj_names.index(first), mj_names.index(first) + count):
                qa, da = m.jnt_qposadr[mj_joint], m.jnt_dofadr[mj_joint]
                kind = int(m.jnt_type[mj_joint])
                nq_j, nv_j = {_FREE: (7, 6), _BALL: (4, 3)}.get(kind, (1, 1))
                v_of_qvel[da:da + nv_j] = np.arange(iv, iv + nv_j)
                # Quaternions: Pinocchio stores (x, y, z, w) where MuJoCo stores (w, x, y, z).
                if kind == _FREE:
                    q_of_qpos[qa:qa + 3] = np.arange(iq, iq + 3)
                    q_of_qpos[qa + 3:qa + 7] = iq + 3 + _WXYZ_TO_XYZW
                    self._free_joints.append((qa, da, iq, iv))
                elif kind == _BALL:
                    q_of_qpos[qa:qa + 4] = iq + _WXYZ_TO_XYZW
                    self._ball_joints.append((iq, iv))
                else:
                    q_of_qpos[qa] = iq
                    vector_q.append(iq)
                    vector_v.append(iv)
                iq, iv = iq + nq_j, iv + nv_j
        if (q_of_qpos < 0).any() or (v_of_qvel < 0).any():
            raise ModelError(f"{self.source.path}: some MuJoCo joints have no Pinocchio counterpart")
        self._q_of_qpos, self._v_of_qvel = q_of_qpos, v_of_qvel
        self.vector_q, self.vector_v = np.array(vector_q, dtype=int), np.array(vector_v, dtype=int)
        # Hinge and slide joints only, in the same order: the two conventions coincide.
        self.same_coordinates = not self._free_joints and not self._ball_joints and \
            (q_of_qpos == np.arange(m.nq)).all() and (v_of_qvel == np.arange(m.nv)).all()
        self.root_translation_dofs = self._mujoco_root_translation_dofs()
        self._base_translation_v = self._v_of_qvel[self.root_translation_dofs]

    @property
    def free_joints(self) -> tuple[tuple[int, int, int, int], ...]:
        """(qposadr, dofadr, q index, v index) of each free joint."""
        return tuple(self._free_joints)

    @property
    def ball_joints(self) -> tuple[tuple[int, int], ...]:
        """(q index, v index) of each ball joint."""
        return tuple(self._ball_joints)

    def _mujoco_root_translation_dofs(self) -> np.ndarray:
        """MuJoCo qvel indices of the root body's translational DOF (free joint or slides)."""
        m = self.mj_model
        dofs = []
        for jid in range(m.njnt):
            if m.jnt_bodyid[jid] != 1:
                continue
            if m.jnt_type[jid] == _FREE:
                dofs += list(range(m.jnt_dofadr[jid], m.jnt_dofadr[jid] + 3))
            elif m.jnt_type[jid] == _SLIDE:
                dofs.append(m.jnt_dofadr[jid])
        if not dofs:
            raise ModelError(f"{self.source.path}: the root body needs a free joint or slide joints to walk")
        return np.array(dofs)

    def translate_root(self, qpos: np.ndarray, delta_W: np.ndarray) -> None:
        """Move the robot by delta_W (m, world frame) in place: a free root joint's position, or the
        root's slide joints (their axes must be orthonormal world axes, so each takes its component)."""
        m = self.mj_model
        for jid in np.flatnonzero(m.jnt_bodyid == 1):
            adr = m.jnt_qposadr[jid]
            if m.jnt_type[jid] == _FREE:
                qpos[adr:adr + 3] += delta_W
            elif m.jnt_type[jid] == _SLIDE:
                qpos[adr] += m.jnt_axis[jid] @ delta_W

    def q_from_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio configuration q of a MuJoCo qpos."""
        q = np.empty(self.nq)
        q[self._q_of_qpos] = qpos
        return q

    def qpos_from_pin(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo qpos of a Pinocchio configuration q."""
        return q[self._q_of_qpos].copy()

    def velocity_map(self, q: np.ndarray) -> np.ndarray:
        """T(q) with qvel = T v (in MuJoCo dof order on the left, Pinocchio v order on the right)."""
        T = np.zeros((self.nv, self.nv))
        T[np.arange(self.nv), self._v_of_qvel] = 1.0
        for _, da, iq, iv in self._free_joints:
            R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
            T[da:da + 3, iv:iv + 3] = R
        return T

    def v_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio velocity v of a MuJoCo (qpos, qvel)."""
        v = np.empty(self.nv)
        v[self._v_of_qvel] = qvel
        for qa, da, _, iv in self._free_joints:
            R = pin.Quaternion(*qpos[qa + 3:qa + 7]).toRotationMatrix()  # (w, x, y, z) constructor
            v[iv:iv + 3] = R.T @ qvel[da:da + 3]
        return v

    def qvel_from_pin(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo qvel of a Pinocchio (q, v)."""
        qvel = v[self._v_of_qvel].copy()
        for _, da, iq, iv in self._free_joints:
            R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
            qvel[da:da + 3] = R @ v[iv:iv + 3]
        return qvel

    def configuration_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dq/dt of Pinocchio coordinates: v on vector joints, quaternion kinematics on free/ball joints."""
        if self.nq == self.nv:  # hinge and slide joints only: v itself
            return v
        qdot = np.empty(self.nq)
        qdot[self.vector_q] = v[self.vector_v]
        for _, _, iq, iv in self._free_joints:
            qdot[iq:iq + 3] = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix() @ v[iv:iv + 3]
            qdot[iq + 3:iq + 7] = _quaternion_rate(q[iq + 3:iq + 7], v[iv + 3:iv + 6])
        for iq, iv in self._ball_joints:
            qdot[iq:iq + 4] = _quaternion_rate(q[iq:iq + 4], v[iv:iv + 3])
        return qdot

    # ---------------------------------------------------------------------- actuation, mirror
    def _actuation_matrix(self) -> np.ndarray:
        m = self.mj_model
        for a in range(m.nu):
            trn, target = int(m.actuator_trntype[a]), m.actuator_trnid[a, 0]
            tendon = trn == int(mujoco.mjtTrn.mjTRN_TENDON)
            wraps = m.wrap_type[m.tendon_adr[target]:m.tendon_adr[target] + m.tendon_num[target]] if tendon else []
            fixed_tendon = len(wraps) > 0 and all(w == int(mujoco.mjtWrap.mjWRAP_JOINT) for w in wraps)
            if not (trn == int(mujoco.mjtTrn.mjTRN_JOINT) or fixed_tendon):
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
                raise ModelError(f"{self.source.path}: actuator '{name}': only joint and fixed-tendon "
                                 "transmissions have a constant actuation matrix")
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        moment = np.zeros((m.nu, m.nv))
        if m.nu:
            mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        # Generalized force in MuJoCo dofs is moment' u; in Pinocchio coordinates it is T' moment' u.
        q0 = self.q_from_mujoco(m.qpos0)
        return self.velocity_map(q0).T @ moment.T

    def actuator_limits(self) -> dict[str, list[float] | None]:
        """Each actuator's control range in MuJoCo (N m or N; None: unlimited), by name."""
        m = self.mj_model
        return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a):
                [float(x) for x in m.actuator_ctrlrange[a]] if m.actuator_ctrllimited[a] else None for a in range(m.nu)}

    def torque_limits(self) -> tuple[tuple[str, ...], np.ndarray]:
        """The actuators' names and the largest |u| each may apply (inf: unlimited), in MuJoCo's order."""
        limits = self.actuator_limits()
        return tuple(limits), np.array([max(abs(r[0]), abs(r[1])) if r else math.inf for r in limits.values()])

    def mirror_joint(self, name: str) -> str:
        """The joint that the left/right relabeling swaps with joint `name` (itself if none)."""
        for a, b in self.description["mirror"]["swap_joints"]:
            if name in (a, b):
                return b if name == a else a
        return name

    def _mirror(self) -> Mirror:
        spec = self.description["mirror"]
        q_index, q_sign = np.arange(self.nq), np.ones(self.nq)
        v_index, v_sign = np.arange(self.nv), np.ones(self.nv)
        for pair in spec["swap_joints"]:
            if len(pair) != 2:
                raise ModelError(f"{self._source}: key 'mirror.swap_joints': expected pairs, got {pair!r}")
            (qa, va), (qb, vb) = (self.joint_index(n, "mirror.swap_joints") for n in pair)
            q_index[[qa, qb]], v_index[[va, vb]] = [qb, qa], [vb, va]
        for name in spec["negate_joints"]:
            qa, va = self.joint_index(name, "mirror.negate_joints")
            q_sign[qa], v_sign[va] = -1.0, -1.0
        for _, _, iq, iv in self._free_joints[:1]:
            # Reflection of the floating base in the world x-z plane: y -> -y, roll and yaw flip.
            q_sign[[iq + 1, iq + 3, iq + 5]] = -1.0  # y, quaternion x, quaternion z
            v_sign[[iv + 1, iv + 3, iv + 5]] = -1.0  # v_y, omega_x, omega_z
        q_map, v_map = SignedPermutation(q_index, q_sign), SignedPermutation(v_index, v_sign)
        return Mirror(q=q_map, v=v_map, u=self._actuator_mirror(v_map))

    def _actuator_mirror(self, v_map: SignedPermutation) -> SignedPermutation:
        """The signed permutation of actuators with B u_mirrored = P_v B u (forces mirror like velocities)."""
        P = v_map.matrix()
        index, sign = np.zeros(self.nu, dtype=int), np.ones(self.nu)
        for a in range(self.nu):
            target = P @ self.B[:, a]
            for b in range(self.nu):
                for s in (1.0, -1.0):
                    if np.allclose(target, s * self.B[:, b]):
                        index[b], sign[b] = a, s
                        break
                else:
                    continue
                break
            else:
                name = mujoco.mj_id2name(self.mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
                raise ModelError(f"{self._source}: key 'mirror': actuator '{name}' has no mirror image")
        return SignedPermutation(index, sign)

    # ------------------------------------------------------------------ Poincaré coordinates
    def _section(self) -> tuple[tuple[Coordinate, ...], tuple[str, ...]]:
        spec = self.description["section"]
        names, coordinates = spec["names"], spec["coordinates"]
        if len(coordinates) != len(names) or not coordinates:
            raise ModelError(f"{self._source}: key 'section': expected as many names as coordinates")
        section = tuple(self.coordinate(n, "section.coordinates") for n in coordinates)
        for name in spec["neutral"]:
            if name not in names:
                raise ModelError(f"{self._source}: key 'section.neutral': '{name}' is not one of the section "
                                 f"names ({', '.join(names)})")
        if spec["solve"] and not any(c.kind == "height" for c in section):
            raise ModelError(f"{self._source}: key 'section.solve': only a section that fixes base.height "
                             "needs joints to place the stance foot")
        return section, tuple(names) + tuple(f"d{n}" for n in names)

    @cached_property
    def _joint_section(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(q indices, v indices) of a section of joints only; None when it has base coordinates."""
        if not all(c.is_joint for c in self.section):
            return None
        return np.array([c.q_index for c in self.section]), np.array([c.v_index for c in self.section])

    @property
    def neutral_section_index(self) -> tuple[int, ...]:
        """Indices in the section coordinates of the neutral ones (a free heading)."""
        names = self.description["section"]["names"]
        return tuple(names.index(n) for n in self.description["section"]["neutral"])

    def section_index(self, coordinate: Coordinate) -> int:
        """The position of a coordinate among the section's (its rate is `len(section)` further)."""
        for i, c in enumerate(self.section):
            if c.name == coordinate.name:
                return i
        raise ModelError(f"{self._source}: '{coordinate.name}' is not a section coordinate "
                         f"({', '.join(c.name for c in self.section)})")

    @property
    def section_velocity_index(self) -> np.ndarray:
        """Indices in v of the section joints' velocities, in section order (a section of joints only)."""
        if self._joint_section is None:
            raise ModelError(f"{self._source}: the section has floating-base coordinates, not joints only")
        return self._joint_section[1].copy()

    def section_coordinates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The Poincaré-section coordinates (named by `section_names`) of a relabeled state."""
        if self._joint_section is not None:
            qi, vi = self._joint_section
            return np.concatenate([q[qi], v[vi]])
        return np.array([c.value(q) for c in self.section] + [c.rate(q, v) for c in self.section])

    def state_from_section(self, x: np.ndarray, stance: str = "left", p_W_foot: np.ndarray | None = None,
                           q_template: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Full (q, v) with section coordinates x and the stance foot at rest at p_W_foot.

        Coordinates not in the section are taken from `q_template` (default: the model's neutral
        configuration, an upright base); the root translation and its velocity (and the joints of
        `section.solve`) are then solved so that the stance foot is at p_W_foot with zero velocity.
        """
        q = pin.neutral(self.model) if q_template is None else q_template.copy()
        n = len(self.section)
        set_values(q, self.section, x[:n])
        q = self.level_feet(q)
        v = self._section_velocity(q, x[n:])
        return self.pin_stance_foot(q, self.level_foot_rates(q, v), stance,
                                    np.zeros(3) if p_W_foot is None else p_W_foot)

    def _section_velocity(self, q: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """The v whose section coordinates have `rates` and whose open directions are zero: joint rates
        as given, the base's angular velocity from the section's Euler rates (the others 0), its
        linear velocity vertical in the world at the section's height rate (or 0)."""
        v = np.zeros(self.nv)
        if self._joint_section is not None:
            v[self._joint_section[1]] = rates
            return v
        rpy_dot, height_rate = np.zeros(3), 0.0
        for c, rate in zip(self.section, rates):
            if c.is_joint:
                v[c.v_index] = rate
            elif c.kind == "height":
                height_rate = rate
            else:
                rpy_dot[("roll", "pitch", "yaw").index(c.kind)] = rate
        _, _, iq, iv = self._free_joints[0]
        R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
        v[iv:iv + 3] = R.T @ np.array([0.0, 0.0, height_rate])
        v[iv + 3:iv + 6] = pin.rpy.computeRpyJacobian(pin.rpy.matrixToRpy(R), pin.ReferenceFrame.LOCAL) @ rpy_dot
        return v

    def open_velocity_directions(self, q: np.ndarray) -> np.ndarray:
        """N (nv x k): the velocity directions a section state leaves open, for the domain's constraints
        to fix: the root translation (its world x and y only when base.height is on the section), the
        joints outside the section and a floating base's Euler rates outside the section."""
        section_v = {c.v_index for c in self.section if c.is_joint}
        columns = self._translation_directions(q, with_solve=False)
        columns += [_unit(self.nv, iv) for iv in self.vector_v if iv not in section_v]
        names = {c.name for c in self.section}
        for _, _, iq, iv in self._free_joints[:1]:
            E = pin.rpy.computeRpyJacobian(pin.rpy.matrixToRpy(pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()),
                                           pin.ReferenceFrame.LOCAL)
            for axis, name in enumerate(("base.roll", "base.pitch", "base.yaw")):
                if name not in names:
                    column = np.zeros(self.nv)
                    column[iv + 3:iv + 6] = E[:, axis]
                    columns.append(column)
        columns.sort(key=lambda c: int(np.flatnonzero(c)[0]))
        return np.column_stack(columns) if columns else np.zeros((self.nv, 0))

    def _translation_directions(self, q: np.ndarray, with_solve: bool) -> list[np.ndarray]:
        """The directions in v that place the stance foot: every root translation dof, or, when the
        section fixes base.height, the world x and y axes in the base frame (and, `with_solve`, the
        joints of `section.solve`)."""
        if not any(c.kind == "height" for c in self.section):
            return [_unit(self.nv, iv) for iv in self._base_translation_v]
        _, _, iq, iv = self._free_joints[0]
        R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
        directions = []
        for axis in range(2):
            column = np.zeros(self.nv)
            column[iv:iv + 3] = R.T[:, axis]
            directions.append(column)
        if with_solve:
            directions += [_unit(self.nv, i) for i in self._solve_v]
        return directions

    def level_foot_rates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v with each leg's `ankle_joints` rates set so that its foot does not tilt (its angular
        velocity about the world x and y axes vanishes)."""
        data = self.model.createData()
        v = v.copy()
        for leg in self.legs.values():
            if len(leg.ankle_v):
                J = pin.computeFrameJacobian(self.model, data, q, leg.frame_id, _LWA)[3:5]
                v[leg.ankle_v] -= np.linalg.solve(J[:, leg.ankle_v], J @ v)
        return v

    def level_feet(self, q: np.ndarray) -> np.ndarray:
        """q with each leg's `ankle_joints` set so that its foot frame's z axis is vertical (a foot
        that lands level: its ankle axes are then the walker's roll and pitch axes)."""
        data = self.model.createData()
        q = q.copy()

        def tilt(leg: Leg, angles: np.ndarray) -> np.ndarray:  # the world vertical in foot axes, x and y
            q[leg.ankle_q] = angles
            pin.framesForwardKinematics(self.model, data, q)
            return data.oMf[leg.frame_id].rotation[2, :2].copy()

        for leg in self.legs.values():
            if len(leg.ankle_q):
                q[leg.ankle_q] = newton(lambda a: tilt(leg, a), q[leg.ankle_q].copy(), tol=1e-14, error=ModelError,
                                        what=f"{self._source}: levelling the {leg.name} foot with its ankle joints").x
        return q

    def pin_stance_foot(self, q: np.ndarray, v: np.ndarray, stance: str, p_W_foot: np.ndarray):
        """Shift the root so the stance foot is at p_W_foot (a planar robot's: in its plane) and solve
        the root velocity for zero foot velocity (with base.height on the section: the root's
        horizontal translation and the joints of `section.solve`).

        Raises:
            ModelError: the foot cannot be placed there.
        """
        data = self.model.createData()
        frame = self.legs[stance].frame_id
        q = q.copy()
        for _ in range(20):  # Gauss-Newton: a free-flyer root translates in its body frame, joints turn
            pin.framesForwardKinematics(self.model, data, q)
            error = p_W_foot - data.oMf[frame].translation
            if self.planar:  # a planar robot's foot stays in its plane
                error[1] = 0.0
            if np.linalg.norm(error) < 1e-13:
                break
            J = pin.computeFrameJacobian(self.model, data, q, frame, _LWA)[:3]
            D = np.column_stack(self._translation_directions(q, with_solve=True))
            q = pin.integrate(self.model, q, D @ np.linalg.lstsq(J @ D, error, rcond=None)[0])
        else:
            raise ModelError(f"{self._source}: the {stance} foot cannot be placed at {p_W_foot.tolist()} from this "
                             f"section state (left {np.linalg.norm(error):.3g} m away)")
        J = pin.computeFrameJacobian(self.model, data, q, frame, _LWA)[:3]
        D = np.column_stack(self._translation_directions(q, with_solve=True))
        v = v - D @ (D.T @ v)
        return q, v + D @ np.linalg.lstsq(J @ D, -J @ v, rcond=None)[0]

    # ------------------------------------------------------------------ rigid motions
    def rotated(self, q: np.ndarray, v: np.ndarray, R_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the whole robot turned rigidly by the rotation R_W about the world origin: every
        body's points at R_W p, moving at R_W p_dot. With R_W = R_WG of a ground through the origin
        (`Ground.axes`), a state built on level ground with its stance foot at the origin becomes the
        same state on that ground, its angles measured from the ground normal.

        The joints absorb the motion, whatever they are: a floating base's placement (its body-frame
        velocity unchanged), the angles of a hinge chain and the root's slides. They are solved, by
        Gauss-Newton, so that the points that locate every body (its origin, centre of mass and
        frames, the sites among them) land where the rotation takes them, and the velocities so that
        those points move as the rotation says; a joint that moves none of them (a spherical foot's
        ankle) keeps its value and rate. Identity: (q, v) unchanged.

        Raises:
            ModelError: the joints cannot turn the robot so (a planar robot turned out of its plane,
                a root that yaws only about the world vertical turned while yawing).
        """
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        if np.array_equal(R_W, np.eye(3)):
            return q, v
        data = self.model.createData()
        points, _ = self._material_points(q, data)
        target = points @ np.asarray(R_W).T
        turned = q.copy()
        for _ in range(30):
            points, J = self._material_points(turned, data)
            error = (target - points).ravel()
            if np.abs(error).max() < 1e-12:
                break
            turned = pin.integrate(self.model, turned, np.linalg.lstsq(J, error, rcond=None)[0])
        else:
            raise ModelError(f"{self._source}: the robot's joints cannot turn it rigidly by this rotation "
                             f"(its bodies stay up to {np.abs(error).max():.3g} m off)")
        _, J_before = self._material_points(q, data)
        velocities = (J_before @ v).reshape(-1, 3) @ np.asarray(R_W).T
        error = velocities.ravel() - J @ v
        v_turned = v + np.linalg.lstsq(J, error, rcond=None)[0]
        miss = np.abs(J @ v_turned - velocities.ravel()).max()
        if miss > 1e-9 * max(1.0, np.abs(velocities).max()):
            raise ModelError(f"{self._source}: the robot's joints cannot turn its motion rigidly by this rotation "
                             f"(its bodies' velocities stay up to {miss:.3g} m/s off)")
        return turned, v_turned

    @cached_property
    def _material_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(joint, position in the joint's frame) of the points that locate each body: the joint
        frame's origin, the body's centre of mass and the model's frames on it (bodies, sites)."""
        joints, offsets = [], []
        for j in range(1, self.model.njoints):
            joints += [j, j]
            offsets += [np.zeros(3), self.model.inertias[j].lever.copy()]
        for frame in self.model.frames:
            if frame.parentJoint > 0 and frame.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
                joints.append(frame.parentJoint)
                offsets.append(frame.placement.translation.copy())
        return np.array(joints), np.array(offsets)

    def _material_points(self, q: np.ndarray, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """The world positions (k x 3) of `_material_offsets` at q and their stacked linear-velocity
        Jacobians (3k x nv), world axes."""
        joints, offsets = self._material_offsets
        pin.computeJointJacobians(self.model, data, q)
        points, rows = [], []
        for j, r in zip(joints, offsets):
            placement = data.oMi[int(j)]
            lever = placement.rotation @ r
            J = pin.getJointJacobian(self.model, data, int(j), _LWA)
            points.append(placement.translation + lever)
            rows.append(J[:3] - pin.skew(lever) @ J[3:])
        return np.array(points), np.vstack(rows)


def _unit(n: int, i: int) -> np.ndarray:
    e = np.zeros(n)
    e[i] = 1.0
    return e


def _quaternion_rate(quat_xyzw: np.ndarray, omega_local: np.ndarray) -> np.ndarray:
    """d/dt of a unit quaternion (x, y, z, w) rotating with body-frame angular velocity omega: q * (omega, 0) / 2."""
    x, y, z, w = quat_xyzw
    wx, wy, wz = omega_local
    return 0.5 * np.array([
        w * wx + y * wz - z * wy,
        w * wy + z * wx - x * wz,
        w * wz + x * wy - y * wx,
        -x * wx - y * wy - z * wz,
    ])


@cache
def load_robot(name: str) -> Robot:
    """The robot of model folder `models/<name>/` (cached: robots are immutable)."""
    if name not in available_robots():
        raise InputError(f"unknown robot '{name}'; known robots: {', '.join(available_robots())}")
    return Robot(MODELS_DIR / name)
