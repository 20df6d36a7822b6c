"""The dynamics layer: Pinocchio terms, constrained accelerations and rigid impacts from one KKT
solve, and the admissibility conditions of contact wrenches, impulses, locks and swing-foot clearance."""

from bipedsim.dynamics.constrained import Dynamics, split_multipliers

__all__ = ["Dynamics", "split_multipliers"]
