"""Controlled functional Routhian reduction (Ames, Gregg & Spong; tutorial sec. 6.2-6.4, eqs. 72-86).

In single support, with the light swing foot's ankle held, the robot has minimal coordinates
zeta = (phi, theta): the section joints, with phi the roll (lean) of the walker about its stance foot
and theta the sagittal shape. Its inertia M_r(theta) = N' M N (N: `Dynamics.velocity_basis`) does not
depend on phi when the stance foot is level (its ankle axes along the walker's roll and pitch axes).
Full actuation lets the feedback impose the Euler-Lagrange equations of the almost-cyclic Lagrangian
(eqs. 72-73, 82-83)

    L_alpha = 1/2 zeta_dot' D_alpha zeta_dot - W_alpha - V_alpha,   lambda(phi) = -alpha phi,
    D_alpha = M_r + [[0, 0], [0, D_phitheta' D_phi^-1 D_phitheta]]   (blocks of M_r: D_phi, D_phitheta),
    W_alpha = lambda(phi) D_phi^-1 D_phitheta theta_dot,
    V_alpha = V_fct(theta) - 1/2 lambda(phi)^2 / D_phi,

whose functional Routhian (eq. 76) is the sagittal walker 1/2 theta_dot' D_theta theta_dot - V_fct with
D_theta = M_r's theta block (the sagittal restriction) and V_fct the potential of gravity rotated by
gamma in the walker's sagittal plane (controlled symmetries, sec. 6.3; gamma = `gait_slope_deg` -
`ground_slope_deg`, as in `controllers.symmetry`). By Theorem 16 a solution
that starts on the surface y_z = 0 (eqs. 84-85),

    y_z = phi_dot + D_phi^-1 (alpha phi + D_phitheta theta_dot),

stays on it, its sagittal part is a solution of the 2D controlled-symmetry walker, and its roll obeys
phi_dot = -(alpha phi + D_phitheta theta_dot) / D_phi: the lean decays at the rate alpha / D_phi.
Off the surface (after an impact) the correction of eq. 86 acts on phi_ddot alone, so that
dy_z/dt = -epsilon y_z.

The theta-derivatives of M_r (the Coriolis terms of D_alpha, the gradients of W_alpha and V_alpha) are
central differences along the constrained motions: Pinocchio's analytic route (dM along w =
C(q, w) + C(q, w)', dJ from the Jacobians' time variation) is wrong for the composite joints its MJCF
parser makes of a body's several joints, as the compass's root is (`scripts/composite_derivatives.py`:
errors of the order of the entries themselves, where the constraint drifts every solve uses are right
to 1e-10). The swing foot is kept level with the ground by its ankle (its tilt from the ground
normal follows a critically damped response at `level_rate`), so that it lands flat. The torques
then follow from the dynamics under the active domain's constraints, a = a0 + A u, solved for
zeta_ddot and the swing foot's tilting acceleration together.

On a slope the roll joint still turns about the world's forward axis, not the ground's, so M_r depends
a little on phi and the reduction holds only approximately: on the compass3d, 2 deg up or down, the
hybrid fixed point measured from the ground normal is within 1.6e-3 (the roll rate; the rest 3e-4) of
flat ground's, and admissible.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedsim.dynamics import Dynamics
from bipedsim.errors import ControllerError, InputError, ModelError
from bipedsim.model.constraints import Constraint, FrameContact, JointLock
from bipedsim.model.terrain import Ground
from bipedsim.schema import Field
from controllers.base import ControlInput, Controller
from controllers.symmetry import SLOPE_PARAMETERS, rotated_gravity, shaping_rotation_deg

_DERIVATIVE_STEP = 1e-5  # rad, for the central differences of M_r along the shape coordinates


class RouthianController(Controller):
    """Lagrangian shaping into L_alpha plus reduction-surface stabilization; see the module doc."""

    parameters = {
        **SLOPE_PARAMETERS,  # the sagittal controlled symmetry's gait and ground slopes
        "roll_joint": Field(str, doc="the almost-cyclic coordinate phi: a section joint whose body carries the "
                                     "walker's sagittal frame (the lean about the stance foot)"),
        "alpha": Field(float, positive=True, doc="lambda(phi) = -alpha phi, N m s/rad: roll decays at alpha / D_phi"),
        "epsilon": Field(float, positive=True, doc="rate at which y_z returns to 0 after an impact, 1/s"),
        "level_rate": Field(float, default=60.0, positive=True,
                            doc="natural frequency of the swing foot's levelling, rad/s"),
    }

    def __init__(self, robot, params):
        super().__init__(robot, params)
        # The ground's axes (forward, lateral, normal), in which the swing foot is levelled (a Ground's
        # friction does not enter its axes).
        self.R_WG = Ground(math.radians(self.params["ground_slope_deg"]), friction=1.0).axes
        self.dynamics = Dynamics(robot, self.R_WG)
        swing = robot.legs["right"]
        if not len(swing.ankle_q):
            raise InputError(f"key 'controller.type': controller 'routhian': robot '{robot.name}' names no "
                             "ankle_joints for its feet (robot.toml, legs.<leg>.ankle_joints): the swing foot must "
                             "be kept level")
        # The swing ankle held, for the minimal coordinates; the swing foot's tilt, for its levelling.
        self._swing_ankle_locks = tuple(JointLock(f"swing ankle {i}", int(i)) for i in swing.ankle_v)
        self.swing_tilt = (FrameContact(label="swing foot tilt", kind="flat", frame_id=swing.frame_id,
                                        rows=(3, 4), local_axes=False),)
        self.gamma_deg = shaping_rotation_deg(self.params)
        self.gravity_local = rotated_gravity(robot.model, self.gamma_deg)
        self._shaped = pin.Model(robot.model)  # gravity rotated into the walker's sagittal frame, per call
        self._shaped_data, self._data = self._shaped.createData(), robot.model.createData()
        self.independent = robot.section_velocity_index
        roll_q, roll_v = robot.parameter_joint(self.params["roll_joint"], "controller.params.roll_joint")
        if roll_v not in self.independent:
            raise InputError(f"key 'controller.params.roll_joint': '{self.params['roll_joint']}' is not a section "
                             f"joint of robot '{robot.name}' (section: {', '.join(robot.section_names)})")
        self._roll_q = roll_q
        self.roll = int(np.flatnonzero(self.independent == roll_v)[0])  # phi's place in zeta
        self.shape = np.setdiff1d(np.arange(len(self.independent)), [self.roll])  # theta's places
        self._shape_block = np.ix_(self.shape, self.shape)
        self._sagittal_joint = _joint_of_velocity(robot.model, roll_v)
        # Full actuation in single support: the actuators set every minimal coordinate's acceleration
        # and the swing foot's tilt.
        q0 = robot.level_feet(pin.neutral(robot.model))
        _, A = self.dynamics.acceleration_map(q0, np.zeros(robot.nv), robot.B, robot.first_domain.constraints)
        drive = self._task_rows(q0, A)
        if drive.shape[0] != drive.shape[1] or np.linalg.matrix_rank(drive) < drive.shape[0]:
            raise InputError(f"key 'controller.type': controller 'routhian': robot '{robot.name}' is not fully "
                             f"actuated in single support ({robot.nu} actuators for {len(self.independent)} minimal "
                             "coordinates and the swing foot's two tilts)")

    # ------------------------------------------------------------------ the reduced robot
    def reduced_inertia(self, q: np.ndarray, constraints: tuple[Constraint, ...] | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """M_r(q) = N' M N and the basis N of the velocities that the domain's constraints (default: the
        robot's first domain, the single support the reduction is built on) and the held swing ankle allow."""
        held = (self.robot.first_domain.constraints if constraints is None else constraints) + self._swing_ankle_locks
        N = self.dynamics.velocity_basis(q, held, self.independent)
        return N.T @ self.dynamics.mass_matrix(q) @ N, N

    def reduced_inertia_derivatives(self, q: np.ndarray, N: np.ndarray,
                                    constraints: tuple[Constraint, ...] | None = None) -> np.ndarray:
        """dM_r / dtheta_k for each shape coordinate k (len(shape) x n x n), by central differences
        along the constrained motions N e_k."""
        model, h = self.robot.model, _DERIVATIVE_STEP
        return np.array([(self.reduced_inertia(pin.integrate(model, q, h * N[:, k]), constraints)[0]
                          - self.reduced_inertia(pin.integrate(model, q, -h * N[:, k]), constraints)[0]) / (2 * h)
                         for k in self.shape])

    def fct_gravity(self, q: np.ndarray, N: np.ndarray) -> np.ndarray:
        """dV_fct/dtheta: the shape components of the generalized force of gravity rotated by gamma in
        the walker's sagittal frame (the body of the roll joint), N m."""
        pin.forwardKinematics(self.robot.model, self._data, q)
        self._shaped.gravity.linear = self._data.oMi[self._sagittal_joint].rotation @ self.gravity_local
        return (N.T @ pin.computeGeneralizedGravity(self._shaped, self._shaped_data, q))[self.shape]

    def surface_output(self, q: np.ndarray, v: np.ndarray, constraints: tuple[Constraint, ...] | None = None) -> float:
        """y_z of eq. 84, rad/s: zero on the surface where the reduction holds."""
        M_r, _ = self.reduced_inertia(q, constraints)
        zeta_dot = v[self.independent]
        D_phi, D_pt = M_r[self.roll, self.roll], M_r[self.roll, self.shape]
        return float(zeta_dot[self.roll] + (self.params["alpha"] * q[self._roll_q] + D_pt @ zeta_dot[self.shape]) / D_phi)

    # ------------------------------------------------------------------ the feedback
    def shaped_acceleration(self, q: np.ndarray, v: np.ndarray, constraints: tuple[Constraint, ...]) -> np.ndarray:
        """zeta_ddot of the closed loop under the domain's constraints: the Euler-Lagrange equations of
        L_alpha (eq. 83) with the eq. 86 correction on phi_ddot."""
        alpha, r, s = self.params["alpha"], self.roll, self.shape
        M_r, N = self.reduced_inertia(q, constraints)
        dM = self.reduced_inertia_derivatives(q, N, constraints)  # (k, n, n)
        phi = q[self._roll_q]
        zeta_dot = v[self.independent]
        phi_dot, theta_dot = zeta_dot[r], zeta_dot[s]

        D_phi, c = M_r[r, r], M_r[r, s]  # D_phi and the row D_phitheta
        dD_phi, dc = dM[:, r, r], dM[:, r][:, s]  # d/dtheta_k of each: (k,), (k, len(s))
        b = c / D_phi
        db = dc / D_phi - np.outer(dD_phi, c) / D_phi**2  # db[k] = d b / d theta_k
        # D_alpha and its derivatives: M_r plus the kinetic shaping D_phitheta' D_phi^-1 D_phitheta.
        D_alpha, dD_alpha = M_r.copy(), dM.copy()
        cc = np.outer(c, c)
        D_alpha[self._shape_block] += cc / D_phi
        dc_c = dc[:, :, None] * c  # (k, i, j): dc[k, i] c[j]
        dD_alpha[(slice(None), *self._shape_block)] += ((dc_c + dc_c.transpose(0, 2, 1)) / D_phi
                                                       - cc * (dD_phi / D_phi**2)[:, None, None])
        # Kinetic terms: D_dot zeta_dot - 1/2 d/dzeta (zeta_dot' D zeta_dot); D depends on theta only.
        dD_zeta = dD_alpha @ zeta_dot  # (k, n): dD_alpha/dtheta_k zeta_dot
        forces = theta_dot @ dD_zeta
        forces[s] -= 0.5 * (dD_zeta @ zeta_dot)
        # -EL(W), EL(W) = d/dt dW/dzeta_dot - dW/dzeta for W = -alpha phi b' theta_dot (db_matrix[i, k] = db_i/dtheta_k).
        db_matrix = db.T
        forces[r] -= alpha * b @ theta_dot
        forces[s] -= -alpha * phi_dot * b - alpha * phi * db_matrix @ theta_dot + alpha * phi * db_matrix.T @ theta_dot
        # dV_alpha/dzeta.
        forces[r] += -alpha**2 * phi / D_phi
        forces[s] += self.fct_gravity(q, N) + 0.5 * alpha**2 * phi**2 * dD_phi / D_phi**2
        zeta_ddot = -np.linalg.solve(D_alpha, forces)

        # Reduction surface (eqs. 84-86): y_z and its rate under L_alpha, then phi_ddot corrected.
        y = phi_dot + (alpha * phi + c @ theta_dot) / D_phi
        y_dot = (zeta_ddot[r] + (alpha * phi_dot + (theta_dot @ dc) @ theta_dot + c @ zeta_ddot[s]) / D_phi
                 - (alpha * phi + c @ theta_dot) * (dD_phi @ theta_dot) / D_phi**2)
        zeta_ddot[r] += -y_dot - self.params["epsilon"] * y
        return zeta_ddot

    def _task_rows(self, q: np.ndarray, A: np.ndarray) -> np.ndarray:
        """How the torques drive the tasks: the minimal coordinates' and the swing foot's tilting accelerations."""
        J_tilt = self.dynamics.constraint_jacobian(q, self.swing_tilt)
        return np.vstack([A[self.independent], J_tilt @ A])

    def swing_tilt_acceleration(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J, J_dot v, target) of the swing foot's angular acceleration about the ground's forward and
        lateral axes, at the state of the dynamics' last `update_terms` (velocity v): the target levels
        the foot (its z axis turned toward the ground normal) with critical damping."""
        J, drift = self.dynamics.held_rows(self.swing_tilt)
        R = self.dynamics.data.oMf[self.swing_tilt[0].frame_id].rotation
        (ax, ay, az), (bx, by, bz) = R[:, 2], self.R_WG[:, 2]  # z x n, the rotation that would level the foot
        tilt = (self.R_WG.T @ np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx]))[:2]
        omega = J @ v
        w = self.params["level_rate"]
        return J, drift, w**2 * tilt - 2.0 * w * omega

    def torques(self, x: ControlInput) -> np.ndarray:
        robot, idx = self.robot, self.independent
        a0, A = self.dynamics.acceleration_map(x.q, x.v, robot.B, x.domain.constraints)  # its terms: the tilt's
        J_tilt, drift, tilt_target = self.swing_tilt_acceleration(x.v)
        drive = np.vstack([A[idx], J_tilt @ A])
        target = np.concatenate([self.shaped_acceleration(x.q, x.v, x.domain.constraints) - a0[idx],
                                 tilt_target - J_tilt @ a0 - drift])
        try:
            return np.linalg.solve(drive, target)
        except np.linalg.LinAlgError as exc:
            raise ControllerError("Routhian reduction: singular actuation") from exc


def _joint_of_velocity(model: pin.Model, v_index: int) -> int:
    """The Pinocchio joint whose velocity coordinates include v_index."""
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.idx_v <= v_index < joint.idx_v + joint.nv:
            return j
    raise ModelError(f"no joint has velocity index {v_index}")
