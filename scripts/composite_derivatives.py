"""Pinocchio's analytic derivatives against central differences on a robot's own model: why the Routhian
controller differentiates its reduced inertia numerically.

    .venv/bin/python scripts/composite_derivatives.py [ROBOT...] [--seed N]

For a random state of each robot, the largest error (and the largest entry, for scale) of
  * dM/dt along v, against C(q, v) + C(q, v)' from `computeCoriolisMatrix`;
  * the derivative of a foot's LOCAL_WORLD_ALIGNED Jacobian along v, against
    `computeJointJacobiansTimeVariation` / `getFrameJacobianTimeVariation`;
  * the derivative of RNEA(q, 0, a) along v, against `computeRNEADerivatives`;
  * the foot's classical acceleration at zero joint acceleration, against d/dt (J v): the drift
    every constrained solve of bipedsim uses.
Pinocchio's MJCF parser merges the joints of one body into a composite joint; for the robots whose
models have one (the compass3d's root: slides and hinges), the first three are wrong while the drift
is right (stack-of-tasks/pinocchio issue 2053 reports the Coriolis matrix of composite joints). Bolt,
from a URDF with a free flyer and no composite joint, gets all four right.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from bipedsim.model.robot import load_robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_STEP = 1e-6


def _along(model: pin.Model, q: np.ndarray, v: np.ndarray, f) -> np.ndarray:
    """d/dt f(q(t)) at t = 0 along q' = v, by central differences."""
    return (f(pin.integrate(model, q, _STEP * v)) - f(pin.integrate(model, q, -_STEP * v))) / (2 * _STEP)


def errors(name: str, seed: int) -> dict[str, tuple[float, float]]:
    """(largest error, largest entry) of each analytic derivative against its central difference."""
    robot = load_robot(name)
    model, frame = robot.model, robot.legs["left"].frame_id
    rng = np.random.default_rng(seed)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v, a, zero = rng.normal(size=model.nv), rng.normal(size=model.nv), np.zeros(model.nv)
    data = model.createData()

    def mass_matrix(q):
        pin.crba(model, data, q)
        return np.triu(data.M) + np.triu(data.M, 1).T

    def jacobian(q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, frame, _LWA).copy()

    numeric = {
        "dM/dt = C + C'": _along(model, q, v, mass_matrix),
        "dJ/dt (time variation)": _along(model, q, v, jacobian),
        "d RNEA / dq v": _along(model, q, v, lambda q: pin.rnea(model, data, q, zero, a).copy()),
        "drift J_dot v (classical acceleration)": _along(model, q, v, lambda q: jacobian(q) @ v),
    }
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    dJ = pin.getFrameJacobianTimeVariation(model, data, frame, _LWA).copy()
    dtau_dq = pin.computeRNEADerivatives(model, data, q, zero, a)[0].copy()
    pin.forwardKinematics(model, data, q, v, zero)
    pin.updateFramePlacements(model, data)
    drift = pin.getFrameClassicalAcceleration(model, data, frame, _LWA).vector.copy()
    analytic = {"dM/dt = C + C'": C + C.T, "dJ/dt (time variation)": dJ, "d RNEA / dq v": dtau_dq @ v,
                "drift J_dot v (classical acceleration)": drift}
    return {k: (float(np.abs(analytic[k] - numeric[k]).max()), float(np.abs(numeric[k]).max())) for k in numeric}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=["compass3d", "five_link", "atrias8", "bolt"])
    parser.add_argument("--seed", type=int, default=0, help="seed of the random state")
    args = parser.parse_args()
    for name in args.robots:
        model = load_robot(name).model
        composites = sum("Composite" in model.joints[j].shortname() for j in range(1, model.njoints))
        print(f"{name}: {composites} composite joint(s)")
        for what, (error, scale) in errors(name, args.seed).items():
            print(f"  {what:40s} error {error:9.2e}   largest entry {scale:8.3f}")


if __name__ == "__main__":
    main()
