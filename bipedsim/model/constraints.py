"""What a domain holds: contacts of declared contact points and joint locks (tutorial sec. 4, 6.1).

Pure descriptions (a frame, the velocity rows held, the geometry the admissibility conditions need);
`bipedsim.dynamics` computes with them.

  * a `FrameContact` holds rows of a frame's spatial velocity [v; omega] expressed in contact axes,
    either the ground's (point feet: the force is then split into a normal and a tangential part
    along the ground) or the frame's own (flat feet and foot edges, whose axes are those of the
    sole: tutorial eqs. 16-18). Its multipliers are the contact wrench components on those rows;
  * a `JointLock` holds one joint velocity (a locked knee, tutorial sec. 6.1). Its multiplier is the
    torque that keeps the joint locked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from bipedsim.model.robot import Robot

POINT, PIVOT, FLAT, EDGE = "point", "pivot", "flat", "edge"
"""Contact kinds: point foot without yaw rotation (eqs. 37-38), point foot free to turn about the
ground normal (a pivot: the rotating divider of Gregg 2005), flat foot (eqs. 19-21), foot rotating
about an edge along the contact frame's y axis (eqs. 31-33)."""
CONTACT_KINDS = (POINT, PIVOT, FLAT, EDGE)

_ROWS = {POINT: (0, 1, 2, 5), PIVOT: (0, 1, 2), FLAT: (0, 1, 2, 3, 4, 5), EDGE: (0, 1, 2, 3, 5)}
_PLANAR_ROWS = {POINT: (0, 2), PIVOT: (0, 2), FLAT: (0, 2, 4), EDGE: (0, 2)}  # in-plane rows (x, z, rotation about y)


@dataclass(frozen=True)
class FrameContact:
    """A frame held at rest in some rows of its velocity.

    Attributes:
        label: e.g. 'left point', used in reports.
        kind: POINT, PIVOT, FLAT or EDGE.
        frame_id: Pinocchio frame of the contact point (the contact point's site).
        rows: held rows of [v_x, v_y, v_z, omega_x, omega_y, omega_z] in the contact axes.
        local_axes: rows in the frame's own axes (flat, edge) rather than the ground's (point).
        support: (L_a, L_b, l_a, l_b) of tutorial Fig. 3, m: extent of the sole in front of, behind,
            left and right of the frame, for the ZMP conditions (eq. 26, 34); None for a point.
        sole_depth: for a foot held flat whose frame is above its contact surface (the centre of
            a spherical foot held by rolling friction, the ankle inside a box foot), the distance down
            to that surface, m: the rows and the wrench are in the ground's axes, and the ZMP
            conditions bound the moment about the point that distance below the frame. 0: the
            frame is on the sole.
        leg, point: the declared contact point held (robot.toml `legs.<leg>.contacts`); empty for a
            frame that is not one (a controller's task frame).
        rolling_radius: for a point contact of a sphere about the frame (a URDF robot's foot), its
            radius, m: the held point is the sphere's lowest point, r down the ground normal n from
            the frame, v_P = v + omega x (-r n), which moves over the sphere as it rolls (its rolling
            about the ground's x and y is free; Dynamics holds the rows of v_P, omega). 0: the frame
            is the contact point.
    """

    label: str
    kind: str
    frame_id: int
    rows: tuple[int, ...]
    local_axes: bool
    support: tuple[float, float, float, float] | None = None
    sole_depth: float = 0.0
    leg: str = ""
    point: str = ""
    rolling_radius: float = 0.0
    row_index: np.ndarray = field(init=False, compare=False, repr=False)  # `rows` as an index array

    def __post_init__(self):
        object.__setattr__(self, "row_index", np.array(self.rows, dtype=np.intp))


@dataclass(frozen=True)
class JointLock:
    """One joint held at rest. `pushes` is the sign the locking torque must have (+1 or -1: the
    joint is against a one-sided stop) or 0 (a two-sided lock)."""

    label: str
    v_index: int
    pushes: int = 0
    joint: str = ""


Constraint = FrameContact | JointLock


def contact(robot: Robot, leg: str, kind: str = POINT, point: str | None = None,
            support: tuple[float, float, float, float] | None = None, sole_depth: float = 0.0) -> FrameContact:
    """The contact of one of a leg's declared contact points (default: its first, the foot)."""
    contact_point = robot.contact_point(leg, point)
    rows = (_PLANAR_ROWS if robot.planar else _ROWS)[kind]
    return FrameContact(label=f"{leg} {kind}" if point is None else f"{leg} {contact_point.name} {kind}",
                        kind=kind, frame_id=contact_point.frame_id, rows=rows,
                        local_axes=kind not in (POINT, PIVOT) and not sole_depth, support=support,
                        sole_depth=sole_depth, leg=leg, point=contact_point.name,
                        rolling_radius=contact_point.radius if kind in (POINT, PIVOT) else 0.0)


def point_foot(robot: Robot, leg: str) -> FrameContact:
    """Point-foot contact without yaw rotation (tutorial eqs. 37-38); in-plane rows for a planar model."""
    return contact(robot, leg, POINT)


def joint_lock(robot: Robot, joint: str, pushes: int = 0) -> JointLock:
    return JointLock(label=f"{joint} lock", v_index=robot.joint_index(joint, "lock")[1], pushes=pushes, joint=joint)
