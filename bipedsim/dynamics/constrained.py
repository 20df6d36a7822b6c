"""Rigid-body terms of a robot under contact and joint constraints, from Pinocchio (tutorial sec. 4).

All quantities are in Pinocchio coordinates. The constraints (`bipedsim.model.constraints`) hold some
velocity components at zero: rows of a contact frame's spatial velocity, or a joint's velocity.
Constrained accelerations and multipliers come from one KKT solve (eqs. 14-18, 22), impacts from
the same system on velocities (eqs. 43-46). Admissibility of the multipliers is in
`bipedsim.dynamics.admissibility`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bipedsim.errors import InputError
from bipedsim.model.constraints import Constraint, FrameContact, JointLock
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import GROUND, SECTION_FRAMES, WORLD

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Dynamics:
    """M(q), h(q, v), constraint Jacobians, constrained accelerations and impacts for one robot.

    Args:
        robot: the robot.
        R_WG: rotation of the ground frame (columns: forward, lateral, normal) in the world, the
            axes of point contacts. Identity: flat ground.
    """

    def __init__(self, robot: Robot, R_WG: np.ndarray | None = None):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.R_WG = np.eye(3) if R_WG is None else np.asarray(R_WG)
        self.mass = robot.mass
        self._lower = np.tril_indices(self.model.nv, -1)
        self._ground_selections: dict[tuple[int, ...], np.ndarray] = {}
        self._dependent: dict[bytes, np.ndarray] = {}  # velocity_basis: the components the held rows fix

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        pin.crba(self.model, self.data, q)
        return self._symmetric_mass_matrix()

    def _symmetric_mass_matrix(self) -> np.ndarray:
        """M from the upper triangle that `crba` and `computeAllTerms` leave in data.M."""
        M = self.data.M.copy()
        M[self._lower] = M.T[self._lower]
        return M

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Total mechanical energy in J (potential relative to the world origin)."""
        kinetic = pin.computeKineticEnergy(self.model, self.data, q, v)
        return kinetic + pin.computePotentialEnergy(self.model, self.data, q)

    def kinetic_energy_per_kg(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy per unit of the robot's mass, J/kg (the K of Razavi et al. 2017)."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v)) / self.mass

    def contact_axes(self, c: FrameContact) -> np.ndarray:
        """R_WC: the contact's axes in the world (the frame's own, or the ground's), for the
        kinematics last computed."""
        return pin.updateFramePlacement(self.model, self.data, c.frame_id).rotation if c.local_axes else self.R_WG

    def _selection(self, c: FrameContact) -> np.ndarray:
        """S (rows x 6): a contact's held rows of a world-aligned [linear; angular] quantity, in its
        axes. The held point's world velocity and acceleration vanish, so they vanish in any axes;
        the angular rows in the frame's own axes obey (R' omega)' = R' alpha (omega x omega = 0)."""
        if c.local_axes:
            return _held_rows(self.contact_axes(c), c.row_index)
        key = (c.rows, c.rolling_radius)
        if key not in self._ground_selections:
            self._ground_selections[key] = _held_rows(self.R_WG, c.row_index) @ _rolling(self.R_WG[:, 2],
                                                                                         c.rolling_radius)
        return self._ground_selections[key]

    def _held(self, constraints: tuple[Constraint, ...], with_drift: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Stacked J and (with_drift) J_dot v of the constraints, from the kinematics last computed:
        joint Jacobians in data.J and, for the drift, accelerations at zero joint acceleration in data.a."""
        model, data = self.model, self.data
        jacobians, drifts = [], []
        for c in constraints:
            if isinstance(c, JointLock):
                row = np.zeros((1, model.nv))
                row[0, c.v_index] = 1.0
                jacobians.append(row)
                drifts.append(np.zeros(1))
                continue
            S = self._selection(c)  # ndarray.dot: half of `@`'s call overhead on arrays this small (a hot path)
            jacobians.append(S.dot(pin.getFrameJacobian(model, data, c.frame_id, _LWA)))
            if with_drift:
                drifts.append(S.dot(pin.getFrameClassicalAcceleration(model, data, c.frame_id, _LWA).vector))
        if len(jacobians) == 1:
            return jacobians[0], drifts[0] if with_drift else None
        return np.vstack(jacobians), np.concatenate(drifts) if with_drift else None

    def constraint_jacobian(self, q: np.ndarray, constraints: tuple[Constraint, ...]) -> np.ndarray:
        """Stacked constraint Jacobian J(q): the rows each constraint holds."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return self._held(constraints, with_drift=False)[0]

    def jacobian_and_drift(self, q: np.ndarray, v: np.ndarray, constraints: tuple[Constraint, ...]):
        """Stacked constraint Jacobian J and drift J_dot v (the held velocity components'
        acceleration at zero joint acceleration, tutorial eq. 22)."""
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.model.nv))
        pin.computeJointJacobians(self.model, self.data)
        pin.updateFramePlacements(self.model, self.data)
        return self._held(constraints, with_drift=True)

    def velocity_basis(self, q: np.ndarray, constraints: tuple[Constraint, ...], independent: np.ndarray) -> np.ndarray:
        """N(q), nv x k: the velocities v = N zeta that satisfy the constraints (J v = 0) and have
        v[independent] = zeta, for k independent components that with the held rows span every
        direction (minimal coordinates of the constrained robot; its inertia is N' M N)."""
        J = self.constraint_jacobian(q, constraints)
        key = independent.tobytes()
        if key not in self._dependent:
            self._dependent[key] = np.setdiff1d(np.arange(self.model.nv), independent)
        dependent, k = self._dependent[key], len(independent)
        # J_dep v_dep + J_ind zeta = 0: the held rows fix the other components (J_dep is square).
        N = np.zeros((self.model.nv, k))
        N[independent, np.arange(k)] = 1.0
        N[dependent] = -np.linalg.solve(J[:, dependent], J[:, independent])
        return N

    def constrained_acceleration(self, q, v, tau, constraints: tuple[Constraint, ...]):
        """Acceleration and constraint multipliers (tutorial eqs. 14-18 and 22).

        Solves  [M  -J'] [a     ]   [tau - h   ]
                [J   0 ] [lambda] = [-J_dot v  ]  with Pinocchio's `forwardDynamics` (C++: one pass
        of `computeAllTerms` gives M, h, the Jacobians and the drift accelerations).

        Returns:
            (a, lambda): joint acceleration and the stacked multipliers: contact forces and moments
            on the robot in each contact's axes, and locking torques.
        """
        pin.computeAllTerms(self.model, self.data, q, v)
        J, drift = self._held(constraints, with_drift=True)
        a = pin.forwardDynamics(self.model, self.data, tau, J, drift)
        return a, self.data.lambda_c.copy()

    def acceleration_map(self, q, v, B: np.ndarray, constraints: tuple[Constraint, ...]):
        """The constrained acceleration as an affine function of the actuator torques, a = a0 + A u
        (the KKT system of `constrained_acceleration` solved for tau = 0 and for each column of B).

        Returns:
            (a0, A): drift acceleration (nv,) and input map (nv, nu).
        """
        self.update_terms(q, v)
        J, drift = self._held(constraints, with_drift=True)
        n = self.model.nv
        rhs = np.zeros((n + J.shape[0], 1 + B.shape[1]))
        rhs[:n, 0], rhs[n:, 0], rhs[:n, 1:] = -self.data.nle, -drift, B
        solution = np.linalg.solve(self._kkt_matrix(J), rhs)
        return solution[:n, 0], solution[:n, 1:]

    def update_terms(self, q: np.ndarray, v: np.ndarray) -> None:
        """One Pinocchio pass at (q, v) (`computeAllTerms`, then the frame placements): M, h, the joint
        Jacobians, the accelerations at zero joint acceleration, the centre of mass and its Jacobian,
        for `output_torques` and for a `Kinematics` that shares this data."""
        pin.computeAllTerms(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)

    def held_rows(self, constraints: tuple[Constraint, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Stacked J and J_dot v of constraints (or of frames' held rows) from the last `update_terms`."""
        return self._held(constraints, with_drift=True)

    def output_torques(self, B: np.ndarray, constraints: tuple[Constraint, ...], J_y: np.ndarray,
                       target: np.ndarray) -> np.ndarray:
        """Input-output linearization under constraints (tutorial eq. 57): the torques u for which
        outputs with dy/dt = J_y v get J_y dv/dt = target, from the terms of the last `update_terms`,
        in one solve of the KKT system extended by the outputs' rows,

            [M    -J'  -B] [a     ]   [-h      ]
            [J     0    0] [lambda] = [-J_dot v]
            [J_y   0    0] [u     ]   [target  ],

        which is singular exactly when the decoupling matrix J_y A (L_g L_f h) is.

        Raises:
            numpy.linalg.LinAlgError: the system is singular.
        """
        J, drift = self._held(constraints, with_drift=True)
        n, m = self.model.nv, J.shape[0]
        rhs = np.concatenate([-self.data.nle, -drift, target])
        return np.linalg.solve(self._kkt_matrix(J, B, J_y), rhs)[n + m:]

    def _kkt_matrix(self, J: np.ndarray, B: np.ndarray | None = None, J_y: np.ndarray | None = None) -> np.ndarray:
        """[[M, -J', -B], [J, 0, 0], [J_y, 0, 0]] from the last `update_terms` (without B and J_y:
        the KKT matrix of the constraints alone)."""
        n, m, nu = self.model.nv, J.shape[0], 0 if B is None else B.shape[1]
        K = np.zeros((n + m + nu, n + m + nu))
        K[:n, :n] = self._symmetric_mass_matrix()
        K[:n, n:n + m], K[n:n + m, :n] = -J.T, J
        if B is not None:
            K[:n, n + m:], K[n + m:, :n] = -B, J_y
        return K

    def impact(self, q, v_minus, constraints: tuple[Constraint, ...]):
        """Rigid, plastic impact onto the constraints (tutorial eq. 45).

        Solves  [M  -J'] [v+   ]   [M v-]
                [J   0 ] [F_imp] = [0   ]  with Pinocchio's `impulseDynamics`.

        Returns:
            (v_plus, F_imp): post-impact velocity and the stacked impulses (N s, N m s), laid out
            like the multipliers of `constrained_acceleration`.
        """
        J = self.constraint_jacobian(q, constraints)
        v_plus = pin.impulseDynamics(self.model, self.data, q, v_minus, J)
        return v_plus, self.data.impulse_c.copy()

    def section_state(self, x: np.ndarray, constraints: tuple[Constraint, ...],
                      frame: str = WORLD) -> tuple[np.ndarray, np.ndarray]:
        """The full relabeled state with section coordinates x, the stance foot at the origin, and the
        velocities the section leaves open (`Robot.open_velocity_directions`) solved so that the held
        velocity components of `constraints` vanish.

        `frame` (`bipedsim.model.terrain.SECTION_FRAMES`) says what x's angles are measured from:
        WORLD, the world's vertical; GROUND, the normal of this ground (`R_WG`): the state is built on
        level ground and turned with the ground about the origin, where the stance foot stands
        (`Robot.rotated`), so that the same x gives the same motion relative to any ground. The held
        rows are in the frame's own axes or the ground's, which turn with it: they still vanish.

        Raises:
            InputError: an unknown frame.
            ModelError: the robot's joints cannot turn it with the ground (`Robot.rotated`).
        """
        if frame == GROUND:
            return self.robot.rotated(*Dynamics(self.robot).section_state(x, constraints), self.R_WG)
        if frame != WORLD:
            raise InputError(f"section frame: expected one of {', '.join(SECTION_FRAMES)}; got {frame!r}")
        q, v = self.robot.state_from_section(x)
        J, _ = self.jacobian_and_drift(q, v, constraints)
        N = self.robot.open_velocity_directions(q)
        return q, v - N @ np.linalg.lstsq(J @ N, J @ v, rcond=None)[0]

    def frame_position(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[frame_id].translation.copy()

    def frame_rotation(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        """A frame's orientation, its axes in world axes (columns)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[frame_id].rotation.copy()

    def frame_velocity(self, q: np.ndarray, v: np.ndarray, frame_id: int) -> np.ndarray:
        """Linear velocity of a frame's origin in world axes, m/s."""
        pin.forwardKinematics(self.model, self.data, q, v)
        return pin.getFrameVelocity(self.model, self.data, frame_id, _LWA).linear.copy()


def split_multipliers(constraints: tuple[Constraint, ...], multipliers: np.ndarray) -> list[np.ndarray]:
    """Per constraint: a contact's full wrench (6, zeros on free rows) in its axes, or a lock's (1,) torque."""
    parts, start = [], 0
    for c in constraints:
        if isinstance(c, JointLock):
            parts.append(multipliers[start:start + 1])
            start += 1
        else:
            wrench = np.zeros(6)
            wrench[c.row_index] = multipliers[start:start + len(c.rows)]
            parts.append(wrench)
            start += len(c.rows)
    return parts


def _held_rows(R_WC: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The rows of blockdiag(R_WC', R_WC'): a world-aligned [linear; angular] quantity in contact axes."""
    S = np.zeros((6, 6))
    S[:3, :3] = S[3:, 3:] = R_WC.T
    return S[rows]


def _rolling(normal: np.ndarray, radius: float) -> np.ndarray:
    """T (6 x 6): [v; omega] of a frame to [v_P; omega] of the lowest point P of a sphere of `radius`
    about it, v_P = v + omega x (-r n) = v + r [n]x omega. n is constant, so the same T maps the
    frame's classical acceleration to d/dt v_P: the rolling sphere's drift. Identity for radius 0."""
    T = np.eye(6)
    T[:3, 3:] = radius * pin.skew(normal)
    return T
