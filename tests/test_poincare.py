"""Newton's method on return maps with known fixed points, with and without a neutral coordinate."""

import numpy as np
import pytest

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.errors import FixedPointError


def turning_map(x):
    """A heading x[0] that shifts by whatever the turn rate x[1] is, a turn rate that decays to 0.4 with
    factor 0.5, and a sagittal pair x[2:] with eigenvalues 0.3 and -0.2."""
    A = np.array([[0.3, 0.0], [0.1, -0.2]])
    return np.concatenate([[x[0] + x[1] - 0.4], [0.5 * x[1] + 0.2], A @ (x[2:] - 1.0) + 1.0])


def test_a_neutral_heading_is_held_and_its_eigenvalue_left_out():
    fp = find_fixed_point(turning_map, np.array([0.7, 0.0, 0.0, 0.0]), neutral=(0,))
    np.testing.assert_allclose(fp.x, [0.7, 0.4, 1.0, 1.0], atol=1e-10)
    np.testing.assert_allclose(sorted(fp.eigenvalues.real), [-0.2, 0.3, 0.5], atol=1e-8)
    assert fp.neutral == (0,) and fp.jacobian.shape == (4, 4)


def test_a_coordinate_the_map_depends_on_is_not_neutral():
    with pytest.raises(FixedPointError, match="declared neutral"):
        find_fixed_point(turning_map, np.zeros(4), neutral=(2,))


def test_a_kept_jacobian_finds_the_same_fixed_point_with_fewer_maps():
    """Newton's method keeps DP while its steps cut the residual tenfold: on the passive compass from
    a start 1e-3 off the gait it needs fewer return maps than Newton with a fresh DP at every iterate,
    for the same fixed point and eigenvalues."""
    import math

    from bipedsim.engines.hybrid import HybridModel
    from bipedsim.model.robot import load_robot
    from bipedsim.model.terrain import Ground
    from bipedsim.numerics import newton
    from controllers import CONTROLLERS

    robot = load_robot("compass")
    model = HybridModel(robot, Ground(math.radians(3.0), 1.0), CONTROLLERS["passive"](robot, {}))
    calls = []

    def P(x):
        calls.append(1)
        return model.return_map(x)

    first = model.step(*robot.state_from_section(np.array([0.2187, -0.3234, -1.0924, -0.3774])))  # Spong's, g = 9.81
    reference = find_fixed_point(model.return_map, robot.section_coordinates(first.q_minus, first.v_minus))
    start = reference.x + 1e-3
    kept = find_fixed_point(P, start)
    maps_kept = len(calls)
    calls.clear()
    fresh = newton(lambda x: P(x) - x, start, tol=1e-10, step=1e-6, final_jacobian=True, halvings=10)
    print(f"maps: {maps_kept} with the kept Jacobian, {len(calls)} with a fresh one each iteration")
    assert maps_kept < len(calls)
    np.testing.assert_allclose(kept.x, fresh.x, atol=1e-9)
    np.testing.assert_allclose(kept.eigenvalues, reference.eigenvalues, atol=1e-6)


def _falls_past_one(x):
    """A map that fails (a walker that falls) where x[0] > 1."""
    from bipedsim.errors import Fall

    if x[0] > 1:
        raise Fall("hip below 0.3 m", 0.25)
    return turning_map(x)


def test_a_jacobian_in_worker_processes_is_the_serial_one_bit_for_bit():
    """The 2n maps of a central-difference Jacobian run in forked workers with the same result, in
    order; a nested `forked_map` (a worker's own Jacobian) runs serially in its worker."""
    from bipedsim.numerics import central_difference_jacobian, forked_map

    x = np.array([0.7, 0.1, 0.3, -0.2])
    serial = central_difference_jacobian(turning_map, x, 1e-6)
    assert np.array_equal(central_difference_jacobian(turning_map, x, 1e-6, workers=2), serial)
    nested = forked_map(lambda y: central_difference_jacobian(turning_map, y, 1e-6, workers=2), [x, x + 0.1], 2)
    assert np.array_equal(nested[0], serial)
    np.testing.assert_allclose(nested[1], central_difference_jacobian(turning_map, x + 0.1, 1e-6), atol=0)


def test_a_fall_in_a_worker_reaches_the_caller_as_a_fall():
    from bipedsim.errors import Fall
    from bipedsim.numerics import forked_map

    with pytest.raises(Fall, match="hip below 0.3 m at t = 0.250 s") as raised:
        forked_map(_falls_past_one, [np.zeros(4), np.full(4, 2.0)], 2)
    assert raised.value.time == 0.25


def test_broydens_update_meets_the_secant_condition_and_changes_nothing_across_the_step():
    from bipedsim.numerics import broyden_update

    rng = np.random.default_rng(3)
    J, dx, df = rng.normal(size=(5, 3)), rng.normal(size=3), rng.normal(size=5)
    updated = broyden_update(J, dx, df)
    np.testing.assert_allclose(updated @ dx, df, atol=1e-12)
    across = np.cross(dx, rng.normal(size=3))  # orthogonal to the step
    np.testing.assert_allclose(updated @ across, J @ across, atol=1e-12)
