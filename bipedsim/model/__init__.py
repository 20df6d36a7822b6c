"""The robot model layer: one source (MJCF, or a URDF from an installed package) for MuJoCo and
Pinocchio, with its coordinates, contact points, roles, section and domains, and the ground."""

from bipedsim.model.constraints import Constraint, FrameContact, JointLock, contact, joint_lock, point_foot
from bipedsim.model.coordinates import Coordinate
from bipedsim.model.domains import LEGS, Domain, Guard, other_leg
from bipedsim.model.robot import ContactPoint, Leg, Robot, available_robots, load_robot
from bipedsim.model.terrain import Ground

__all__ = ["LEGS", "Constraint", "ContactPoint", "Coordinate", "Domain", "FrameContact", "Ground", "Guard",
           "JointLock", "Leg", "Robot", "available_robots", "contact", "joint_lock", "load_robot", "other_leg",
           "point_foot"]
