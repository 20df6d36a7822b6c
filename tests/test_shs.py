"""Symmetric hybrid systems (bipedsim.theory.shs) against the closed forms and tables of Razavi et al. 2017."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bipedsim.cli import main
from bipedsim.theory import shs

OMEGA2, X0, Y0 = 9.0, 0.3, 0.4  # Example 26
RNG = np.random.default_rng(3)


def test_the_3d_lip_flow_is_eqs_19_20():
    system = shs.lip3d(OMEGA2, X0, Y0)
    q_dot = np.array([1.4, -0.6])
    times = np.linspace(0.0, 0.3, 7)
    sol = solve_ivp(system.flow, (0.0, 0.3), np.concatenate([system.start, q_dot]), method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=times)
    for k, t in enumerate(times):
        np.testing.assert_allclose(sol.y[:2, k], shs.lip3d_solution(t, OMEGA2, X0, Y0, *q_dot), atol=1e-10)


@pytest.mark.parametrize("K", [1.5, 2.68, 5.0])
def test_synchronized_3d_lip_steps_are_periodic_with_eigenvalues_1_and_eq_26(K):
    """L = 0 (eq. 23) makes the step synchronized (y_dot = 0 where x = 0) and periodic (Corollary 12);
    the Poincare map's eigenvalues there are 1 (Proposition 14) and eq. 26's lambda; L != 0 is not
    synchronized."""
    system = shs.lip3d(OMEGA2, X0, Y0)
    q_dot = shs.synchronized_velocity(K, OMEGA2, X0, Y0)
    assert shs.synchronization_measure(q_dot, OMEGA2, X0, Y0) == pytest.approx(0.0, abs=1e-12)
    assert system.mid_step_rate(q_dot) == pytest.approx(0.0, abs=1e-9)
    assert abs(system.mid_step_rate(q_dot + np.array([0.0, 0.1]))) > 1e-2
    np.testing.assert_allclose(system.poincare_map(q_dot), q_dot, atol=1e-9)
    eigenvalues = shs.periodic_orbit_eigenvalues(system, q_dot)
    np.testing.assert_allclose(eigenvalues.real, [1.0, shs.lip3d_eigenvalue(K, OMEGA2, X0, Y0)], atol=1e-6)
    np.testing.assert_allclose(eigenvalues.imag, 0.0, atol=1e-9)


def test_the_3d_lip_synchronizes_itself():
    """Fig. 9 (x0 = 0.2, y0 = 0.22; omega^2 = 9, which the paper does not give): from L != 0 the measure
    L shrinks each step by eq. 26's lambda, and the walker settles on a synchronized periodic orbit."""
    x0, y0 = 0.2, 0.22
    system = shs.lip3d(OMEGA2, x0, y0)
    q_dot = np.array([1.0, -0.2])
    measures = [shs.synchronization_measure(q_dot, OMEGA2, x0, y0)]
    for _ in range(60):
        q_dot = system.poincare_map(q_dot)
        measures.append(shs.synchronization_measure(q_dot, OMEGA2, x0, y0))
    lam = shs.lip3d_eigenvalue(shs.kinetic_energy(q_dot), OMEGA2, x0, y0)
    print(f"L over the first steps {np.round(measures[:6], 5)}, ratio {measures[-1] / measures[-2]:.4f}, eq. 26: {lam:.4f}")
    assert abs(measures[0]) > 0.1 and abs(measures[-1]) < 1e-6 * abs(measures[0])
    assert measures[-1] / measures[-2] == pytest.approx(lam, abs=1e-3)
    np.testing.assert_allclose(system.poincare_map(q_dot), q_dot, atol=1e-6)


def random_states(n: int) -> np.ndarray:
    return RNG.uniform([-0.3, -0.3, -1.0, -1.0], [0.3, 0.3, 1.0, 1.0], size=(n, 4))


@pytest.mark.parametrize("system", [shs.lip3d(OMEGA2, X0, Y0), shs.ip3d(9.81, 1.0, 0.2, 0.22), shs.system16(0.3, 0.35)],
                         ids=["3D LIP", "3D IP", "system 16"])
def test_the_odd_even_test_of_definition_4(system):
    """The 3D LIP, the 3D IP (Example 10) and system 16 (Example 11) are symmetric; the 3D LIP pushed
    along x (eq. 44) is not."""
    assert shs.odd_even_residual(system.acceleration, 1, random_states(50)) < 1e-12
    pushed = shs.lip3d(OMEGA2, X0, Y0, force=1.0)
    assert shs.odd_even_residual(pushed.acceleration, 1, random_states(5)) == pytest.approx(2.0)


@pytest.mark.parametrize("system, phi_dot, bracket", [
    (shs.ip3d(9.81, 1.0, 0.2, 0.22), 0.8, (-1.0, -0.1)),
    (shs.system16(0.3, 0.35), 2.0, (-0.5, 0.0)),
], ids=["3D IP", "system 16"])
def test_a_synchronized_step_of_an_shs_is_periodic_with_an_eigenvalue_1(system, phi_dot, bracket):
    """Corollary 12 and Proposition 14 for SHSs without a closed form: the synchronized step (found by
    the mid-step rate's root) repeats, and its Poincare map has the eigenvalue 1."""
    q_dot = system.synchronized_velocity(phi_dot, bracket)
    np.testing.assert_allclose(system.poincare_map(q_dot), q_dot, atol=1e-8)
    eigenvalues = shs.periodic_orbit_eigenvalues(system, q_dot)
    print(f"synchronized step-start velocity {np.round(q_dot, 6)}, eigenvalues {np.round(eigenvalues, 6)}")
    assert np.min(np.abs(eigenvalues - 1.0)) < 1e-6


def test_the_2d_lip_with_a_force_has_the_limit_cycle_of_proposition_24():
    """Example 23 with F0(x) = 1 + 0.3 x (W0 = 2 x0): K* = c2^2 c1 W0 / (1 - c2^2), lambda = c2^2."""
    x0, c1, c2 = 0.2, 0.5, 0.9
    system = shs.lip2d_with_force(OMEGA2, x0, c1, c2, lambda x: 1.0 + 0.3 * x)
    K, lam = shs.planar_fixed_point(c1, c2, 2 * x0)
    cycle = shs.limit_cycle(system, np.array([1.0]))
    assert shs.kinetic_energy(cycle.q_dot) == pytest.approx(K, rel=1e-9)
    assert cycle.eigenvalues[0].real == pytest.approx(lam, abs=1e-6)


def test_the_pendulum_on_a_slope_has_the_limit_cycle_of_eq_43():
    """Example 25: K* of eq. 43 and lambda = cos^2(2 theta0)."""
    omega2, slope, theta0 = 9.81, math.radians(3.0), 0.2
    K, lam = shs.slope_fixed_point(omega2, slope, theta0)
    cycle = shs.limit_cycle(shs.pendulum_on_slope(omega2, slope, theta0), np.array([math.sqrt(2 * K) * 1.1]))
    assert shs.kinetic_energy(cycle.q_dot) == pytest.approx(K, rel=1e-9)
    assert cycle.eigenvalues[0].real == pytest.approx(lam, abs=1e-6)


def test_table_2():
    """Example 26: every case of Table 1 has a stable limit cycle, (L*, K*) and eigenvalues within
    0.005 of the paper's Table 2, and the SHS at the same K* has the eigenvalues 1 and eq. 26's lambda."""
    for row in shs.lip3d_force_table():
        paper = dict(zip(("L", "K", "lambda1", "lambda1_shs", "lambda2", "lambda2_shs"), shs.TABLE2[row["case"]]))
        for key, value in paper.items():
            assert row[key] == pytest.approx(value, abs=0.005), (row["case"], key)
        assert abs(row["lambda1"]) < 1 and abs(row["lambda2"]) < 1 and row["L"] > 0
        assert row["lambda1_shs"] == pytest.approx(1.0, abs=1e-6)
        assert row["lambda2_shs"] == pytest.approx(shs.lip3d_eigenvalue(row["K"], OMEGA2, X0, Y0), abs=1e-6)


def test_the_shs_table_command_writes_the_json_rows(tmp_path, capsys):
    out = tmp_path / "table.json"
    assert main(["shs-table", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [row["case"] for row in rows] == [1, 2, 3]
    assert all(set(row) == {"case", "L", "K", "lambda1", "lambda2", "lambda1_shs", "lambda2_shs"} for row in rows)
    assert "paper (Table 2)" in capsys.readouterr().out
