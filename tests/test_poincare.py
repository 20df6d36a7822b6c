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
