"""One MJCF, two engines: a robot loaded into MuJoCo and, from the same file, into Pinocchio.

A model folder `models/<name>/` holds the robot MJCF (the robot alone: Pinocchio's MJCF parser
reads one body tree), a scene MJCF that includes it (floor, slope), and `robot.toml`, which names
what bipedsim needs to know beyond the physics: the feet, the hip, the left/right mirror map and the
coordinates of the Poincaré section.

Coordinate conventions (converted here and nowhere else):
  * MuJoCo free joint: qpos = (p_W, quat_wxyz), qvel = (v_W world frame, omega_B body frame).
  * Pinocchio free flyer: q = (p_W, quat_xyzw), v = (v_B body frame, omega_B body frame).
  * Ball joints: quaternion order differs as above; angular velocity is local in both.
  * Hinge and slide joints: identical.
So qvel = T(q) v with T = blockdiag(R_WB, I) on a free joint and I elsewhere.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from bipedsim import MODELS_DIR
from bipedsim.errors import InputError, ModelError
from bipedsim.schema import Field, validate

_FREE, _BALL, _SLIDE, _HINGE = (int(t) for t in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL,
                                                  mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE))
_WXYZ_TO_XYZW = np.array([3, 0, 1, 2])  # where MuJoCo's w, x, y, z go in Pinocchio's (x, y, z, w)

LEGS = ("left", "right")
"""Leg labels. Controllers and the hybrid model work in the relabeled frame where 'left' is the stance leg."""

# Each foot's contact sensor: the number of its contacts and the net force it exerts on the floor, in
# world axes, summed over all of them (a sphere makes one contact, a box sole up to four).
CONTACT_SENSOR_LAYOUT = "num='1' reduce='netforce' data='found force'"
_REDUCE_NETFORCE = 3  # sensor_intprm[1] of a contact sensor with reduce='netforce'

_LEG_SCHEMA = {
    "foot_site": Field(str, doc="site at the foot contact point (a Pinocchio frame too)"),
    "foot_geom": Field(str, doc="collision geom of the foot"),
    "contact_sensor": Field(str, doc="MuJoCo contact sensor of the foot: " + CONTACT_SENSOR_LAYOUT),
    "ankle_joints": Field(list, item=str, default=[],
                          doc="two joints that tilt the foot: section states set them so the foot is level"),
}

DESCRIPTION_SCHEMA = {
    "description": Field(str, doc="one line describing the robot"),
    "mjcf": Field(str, doc="robot-only MJCF file, relative to the model folder"),
    "scene": Field(str, doc="scene MJCF that includes the robot"),
    "planar": Field(bool, default=False, doc="motion restricted to the sagittal (x-z) plane"),
    "leg_length_m": Field(float, positive=True, doc="hip-to-foot length in m"),
    "hip_site": Field(str, doc="site at the hip, used for speed and fall detection"),
    "torso_site": Field(str, default="", doc="site whose z axis is the torso's (tilt fall detection); none if empty"),
    "legs": {"left": _LEG_SCHEMA, "right": _LEG_SCHEMA},
    "mirror": {
        "swap_joints": Field(list, default=[], item=tuple, doc="pairs of joints exchanged by relabeling"),
        "negate_joints": Field(list, default=[], item=str, doc="joints whose sign flips (roll, yaw)"),
    },
    "section": {
        "joints": Field(list, item=str, doc="joints whose (q, v) are the Poincare-section coordinates"),
        "names": Field(list, item=str, doc="names of those coordinates in the stance-left frame"),
        "neutral": Field(list, item=str, default=[],
                         doc="names of coordinates the rigid model's motion does not depend on (a free heading): "
                             "its Poincare analysis holds them fixed (bipedsim.poincare)"),
    },
    "domains": Field(list, item=dict, doc="the hybrid model's domains (bipedsim.hybrid.DOMAIN_SCHEMA)"),
}


def available_robots() -> tuple[str, ...]:
    """Names of the model folders that have a robot.toml."""
    return tuple(sorted(p.parent.name for p in MODELS_DIR.glob("*/robot.toml")))


@dataclass(frozen=True)
class Leg:
    """Names of one leg's foot, and its Pinocchio frame."""

    name: str
    foot_site: str
    foot_geom: str
    contact_sensor: str
    frame_id: int  # Pinocchio frame of the foot site
    ankle_q: np.ndarray  # q indices of the joints that level the foot (empty: none)
    ankle_v: np.ndarray  # their v indices


@dataclass(frozen=True)
class MujocoIndices:
    """Indices of the robot's named elements in one compiled MuJoCo model (a scene adds geoms, so
    geom ids differ between the robot-only model and a scene)."""

    foot_site: dict[str, int]
    foot_geom: dict[str, int]
    contact_sensor_adr: dict[str, int]  # first of [contacts, f_x, f_y, f_z] in sensordata (CONTACT_SENSOR_LAYOUT)
    hip_site: int
    torso_site: int | None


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


def _read_description(path: Path) -> dict:
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return validate(raw, DESCRIPTION_SCHEMA, str(path))
    except InputError as exc:
        raise ModelError(str(exc)) from exc


class Robot:
    """A biped loaded from `models/<name>/`: MuJoCo and Pinocchio models of one MJCF, with name maps.

    Attributes:
        name: model folder name.
        model: Pinocchio model of the robot MJCF (gravity taken from the MuJoCo model).
        mj_model: MuJoCo model of the robot MJCF alone (the scene adds only static geoms).
        legs: the two legs, by label.
        B: actuation matrix (nv x nu) in Pinocchio velocity coordinates: generalized force = B u.
        mirror: the left/right relabeling maps.
    """

    def __init__(self, directory: Path):
        self.directory = directory
        self.name = directory.name
        toml_path = directory / "robot.toml"
        if not toml_path.is_file():
            raise ModelError(f"{directory}: no robot.toml; known robots: {', '.join(available_robots())}")
        self.description = _read_description(toml_path)
        self._source = str(toml_path)
        self.mjcf_path = directory / self.description["mjcf"]
        self.scene_path = directory / self.description["scene"]
        for key, path in (("mjcf", self.mjcf_path), ("scene", self.scene_path)):
            if not path.is_file():
                raise ModelError(f"{toml_path}: key '{key}': file {path} does not exist")
        self.planar = self.description["planar"]
        self.leg_length = self.description["leg_length_m"]

        try:
            self.mj_model = mujoco.MjModel.from_xml_path(str(self.mjcf_path))
        except ValueError as exc:
            raise ModelError(f"{self.mjcf_path}: MuJoCo cannot load it: {exc}") from exc
        self.model = pin.buildModelFromMJCF(str(self.mjcf_path))
        self.model.gravity.linear = np.array(self.mj_model.opt.gravity)
        if self.model.nv != self.mj_model.nv:
            raise ModelError(
                f"{self.mjcf_path}: Pinocchio reads {self.model.nv} DOF, MuJoCo {self.mj_model.nv}; "
                "keep the robot alone in its MJCF (no static bodies before it)"
            )
        self.nq, self.nv, self.nu = self.model.nq, self.model.nv, self.mj_model.nu
        self._build_coordinate_maps()
        self.legs = {label: self._leg(label) for label in LEGS}
        self.hip_frame_id = self.frame_id(self.description["hip_site"], "hip_site")
        self.mujoco_indices(self.mj_model)  # checks every name now
        self.B = self._actuation_matrix()
        self.mirror = self._mirror()
        self.section_names, self._section_q, self._section_v = self._section()
        # What a section state leaves open: the root's translation and the joints outside the section.
        self.completion_v = np.union1d(self._base_translation_v, np.setdiff1d(self._vector_v, self._section_v))

    # ----------------------------------------------------------------------------- name maps
    def _mj_id(self, objtype: mujoco.mjtObj, name: str, key: str, model: mujoco.MjModel | None = None) -> int:
        index = mujoco.mj_name2id(self.mj_model if model is None else model, objtype, name)
        if index < 0:
            raise ModelError(f"{self._source}: key '{key}': {self.mjcf_path.name} has no {objtype.name[6:].lower()} '{name}'")
        return index

    def mujoco_indices(self, model: mujoco.MjModel) -> MujocoIndices:
        """Ids of the feet, contact sensors and hip in `model` (the robot's MJCF or a scene including it)."""
        site, geom, sensor_adr = {}, {}, {}
        for label, names in self.description["legs"].items():
            key = f"legs.{label}"
            site[label] = self._mj_id(mujoco.mjtObj.mjOBJ_SITE, names["foot_site"], key + ".foot_site", model)
            geom[label] = self._mj_id(mujoco.mjtObj.mjOBJ_GEOM, names["foot_geom"], key + ".foot_geom", model)
            sensor = self._mj_id(mujoco.mjtObj.mjOBJ_SENSOR, names["contact_sensor"], key + ".contact_sensor", model)
            if model.sensor_type[sensor] != int(mujoco.mjtSensor.mjSENS_CONTACT) or model.sensor_dim[sensor] != 4 \
                    or model.sensor_intprm[sensor][1] != _REDUCE_NETFORCE:
                raise ModelError(f"{self._source}: key '{key}.contact_sensor': expected a contact sensor with "
                                 f"{CONTACT_SENSOR_LAYOUT}")
            sensor_adr[label] = int(model.sensor_adr[sensor])
        hip = self._mj_id(mujoco.mjtObj.mjOBJ_SITE, self.description["hip_site"], "hip_site", model)
        torso_name = self.description["torso_site"]
        torso = self._mj_id(mujoco.mjtObj.mjOBJ_SITE, torso_name, "torso_site", model) if torso_name else None
        return MujocoIndices(foot_site=site, foot_geom=geom, contact_sensor_adr=sensor_adr, hip_site=hip,
                             torso_site=torso)

    def frame_id(self, name: str, key: str = "frame") -> int:
        """Pinocchio frame of a body, joint or site (the parser makes frames of all three)."""
        if not self.model.existFrame(name):
            raise ModelError(f"{self._source}: key '{key}': Pinocchio model has no frame '{name}'")
        return self.model.getFrameId(name)

    def joint_index(self, name: str, key: str = "joint") -> tuple[int, int]:
        """(q index, v index) in Pinocchio coordinates of a 1-DOF MuJoCo joint."""
        jid = self._mj_id(mujoco.mjtObj.mjOBJ_JOINT, name, key)
        if self.mj_model.jnt_type[jid] not in (_HINGE, _SLIDE):
            raise ModelError(f"{self._source}: key '{key}': joint '{name}' is not a hinge or slide joint")
        return int(self._q_of_qpos[self.mj_model.jnt_qposadr[jid]]), int(self._v_of_qvel[self.mj_model.jnt_dofadr[jid]])

    def _leg(self, label: str) -> Leg:
        names = self.description["legs"][label]
        ankles = names["ankle_joints"]
        if len(ankles) not in (0, 2):
            raise ModelError(f"{self._source}: key 'legs.{label}.ankle_joints': expected two joints (pitch and "
                             f"roll of the foot), got {len(ankles)}")
        ankle_q, ankle_v = (np.array(i, dtype=int).reshape(-1) for i in
                            zip(*(self.joint_index(n, f"legs.{label}.ankle_joints") for n in ankles))) \
            if ankles else (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
        return Leg(name=label, foot_site=names["foot_site"], foot_geom=names["foot_geom"],
                   contact_sensor=names["contact_sensor"],
                   frame_id=self.frame_id(names["foot_site"], f"legs.{label}.foot_site"), ankle_q=ankle_q,
                   ankle_v=ankle_v)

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
                raise ModelError(f"{self.mjcf_path}: Pinocchio joint '{pin_name}' has no MuJoCo joint; "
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
            raise ModelError(f"{self.mjcf_path}: some MuJoCo joints have no Pinocchio counterpart")
        self._q_of_qpos, self._v_of_qvel = q_of_qpos, v_of_qvel
        self._vector_q, self._vector_v = np.array(vector_q, dtype=int), np.array(vector_v, dtype=int)
        # Hinge and slide joints only, in the same order: the two conventions coincide.
        self.same_coordinates = not self._free_joints and not self._ball_joints and \
            (q_of_qpos == np.arange(m.nq)).all() and (v_of_qvel == np.arange(m.nv)).all()
        self.root_translation_dofs = self._mujoco_root_translation_dofs()
        self._base_translation_v = self._v_of_qvel[self.root_translation_dofs]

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
            raise ModelError(f"{self.mjcf_path}: the root body needs a free joint or slide joints to walk")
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
        qdot = np.empty(self.nq)
        qdot[self._vector_q] = v[self._vector_v]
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
                raise ModelError(f"{self.mjcf_path}: actuator '{name}': only joint and fixed-tendon "
                                 "transmissions have a constant actuation matrix")
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        moment = np.zeros((m.nu, m.nv))
        if m.nu:
            mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        # Generalized force in MuJoCo dofs is moment' u; in Pinocchio coordinates it is T' moment' u.
        q0 = self.q_from_mujoco(m.qpos0)
        return self.velocity_map(q0).T @ moment.T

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
    def _section(self) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
        joints, names = self.description["section"]["joints"], self.description["section"]["names"]
        if len(joints) != len(names) or not joints:
            raise ModelError(f"{self._source}: key 'section': expected as many names as joints")
        qi, vi = zip(*(self.joint_index(n, "section.joints") for n in joints))
        labels = tuple(names) + tuple(f"d{n}" for n in names)
        for name in self.description["section"]["neutral"]:
            if name not in names:
                raise ModelError(f"{self._source}: key 'section.neutral': '{name}' is not one of the section "
                                 f"names ({', '.join(names)})")
        return labels, np.array(qi), np.array(vi)

    @property
    def neutral_section_index(self) -> tuple[int, ...]:
        """Indices in the section coordinates of the neutral ones (a free heading)."""
        names = self.description["section"]["names"]
        return tuple(names.index(n) for n in self.description["section"]["neutral"])

    @property
    def section_velocity_index(self) -> np.ndarray:
        """Indices in v of the section joints' velocities, in section order."""
        return self._section_v.copy()

    def section_coordinates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The Poincaré-section coordinates (named by `section_names`) of a relabeled state."""
        return np.concatenate([q[self._section_q], v[self._section_v]])

    def state_from_section(self, x: np.ndarray, stance: str = "left", p_W_foot: np.ndarray | None = None,
                           q_template: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Full (q, v) with section coordinates x and the stance foot at rest at p_W_foot.

        Coordinates not in the section are taken from `q_template` (default: the model's neutral
        configuration); the root translation and its velocity are then solved so that the stance foot
        is at p_W_foot with zero velocity.
        """
        q = pin.neutral(self.model) if q_template is None else q_template.copy()
        v = np.zeros(self.nv)
        n = len(self._section_q)
        q[self._section_q], v[self._section_v] = x[:n], x[n:]
        q = self.level_feet(q)
        return self.pin_stance_foot(q, self.level_foot_rates(q, v), stance,
                                    np.zeros(3) if p_W_foot is None else p_W_foot)

    def level_foot_rates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v with each leg's `ankle_joints` rates set so that its foot does not tilt (its angular
        velocity about the world x and y axes vanishes)."""
        data = self.model.createData()
        v = v.copy()
        for leg in self.legs.values():
            if len(leg.ankle_v):
                J = pin.computeFrameJacobian(self.model, data, q, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[3:5]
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
            if not len(leg.ankle_q):
                continue
            angles = q[leg.ankle_q].copy()
            for _ in range(20):  # Newton with a central-difference Jacobian: two unknowns, two equations
                residual = tilt(leg, angles)
                if np.abs(residual).max() < 1e-14:
                    break
                h = 1e-7
                J = np.column_stack([(tilt(leg, angles + h * e) - tilt(leg, angles - h * e)) / (2 * h) for e in np.eye(2)])
                angles = angles - np.linalg.solve(J, residual)
            else:
                raise ModelError(f"{self._source}: cannot level the {leg.name} foot with its ankle joints")
            q[leg.ankle_q] = angles
        return q

    def pin_stance_foot(self, q: np.ndarray, v: np.ndarray, stance: str, p_W_foot: np.ndarray):
        """Shift the root so the stance foot is at p_W_foot and solve the root velocity for zero foot velocity."""
        data = self.model.createData()
        frame = self.legs[stance].frame_id
        q = q.copy()
        for _ in range(3):  # a free-flyer root translates in its body frame: iterate to convergence
            pin.framesForwardKinematics(self.model, data, q)
            error = p_W_foot - data.oMf[frame].translation
            if np.linalg.norm(error) < 1e-13:
                break
            J = pin.computeFrameJacobian(self.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
            step = np.zeros(self.nv)
            step[self._base_translation_v] = np.linalg.lstsq(J[:, self._base_translation_v], error, rcond=None)[0]
            q = pin.integrate(self.model, q, step)
        J = pin.computeFrameJacobian(self.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        v = v.copy()
        v[self._base_translation_v] = 0.0
        v[self._base_translation_v] = np.linalg.lstsq(J[:, self._base_translation_v], -J @ v, rcond=None)[0]
        return q, v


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
