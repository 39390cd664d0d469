"""The one spring-balance equilibrium (environment.spring_balance) and the force-control rest
(environment.force_balance), against closed forms worked out by hand in this file."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_pin.environment import ElasticPlane, force_balance, spring_balance
from ppp_pin.errors import DimensionError, NonFiniteError, SingularMatrixError

WALL_Y = ElasticPlane(stiffness=1000.0, normal=(0.0, 1.0, 0.0), rest_position=(0.0, 0.3, 0.0))


def test_diagonal_gain_and_axis_normal_are_springs_in_series_along_n():
    """The report's case (§11): K_P = diag(500, 500, 500), n = y, K = 1000 N/m, y_r = 0.3 m,
    y_d = 0.4 m: y* = (500 · 0.4 + 1000 · 0.3) / 1500 = 1/3 m; x and z stay at x_d."""
    x_star = spring_balance(np.diag([500.0, 500.0, 500.0]), [0.1, 0.4, 0.2], WALL_Y)
    np.testing.assert_allclose(x_star, [0.1, 1.0 / 3.0, 0.2], rtol=0, atol=1e-15)


def test_coupled_gain_moves_the_rest_across_the_normal_too():
    """K_P = [[400, 100, 0], [100, 300, 0], [0, 0, 500]] N/m, n = y, x_d = (0.1, 0.5, 0.2) m.

    By hand (Sherman-Morrison): K_P⁻¹ n = (−100, 400, 0) / 110000, nᵀK_P⁻¹n = 1/275, the
    penetration p = 0.2 m, so the contact force is K p / (1 + K/275) = 2200/51 N and
    x* = x_d − (2200/51) K_P⁻¹ n = x_d + (2/51, −8/51, 0) m. The scalar rule along n with
    k_n = nᵀK_P n = 300 N/m (what experiments/arms.py and verification.py used to compute)
    gives y* = (300 · 0.5 + 1000 · 0.3) / 1300 = 0.34615 m instead of 0.34314 m."""
    K_P = np.array([[400.0, 100.0, 0.0], [100.0, 300.0, 0.0], [0.0, 0.0, 500.0]])
    x_d = np.array([0.1, 0.5, 0.2])
    x_star = spring_balance(K_P, x_d, WALL_Y)
    np.testing.assert_allclose(x_star, x_d + np.array([2.0, -8.0, 0.0]) / 51.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(WALL_Y.force(x_star), [0.0, 2200.0 / 51.0, 0.0], rtol=1e-14)
    assert abs(x_star[1] - (300.0 * 0.5 + 1000.0 * 0.3) / 1300.0) > 2e-3  # not the scalar rule


def test_general_symmetric_gain_and_tilted_normal_balance_the_forces():
    """A full SPD K_P and n off every axis: x* of the Sherman-Morrison form
    x_d − K p / (1 + K nᵀK_P⁻¹n) · K_P⁻¹ n, and K_P (x_d − x*) = K n nᵀ (x* − x_r)."""
    n = np.array([1.0, 2.0, -2.0]) / 3.0
    plane = ElasticPlane(stiffness=2500.0, normal=tuple(n), rest_position=(0.1, 0.2, -0.1))
    A = np.array([[3.0, 1.0, 0.5], [0.2, 2.0, -0.4], [0.1, 0.3, 1.5]])
    K_P = 200.0 * A @ A.T
    x_d = np.array([0.3, 0.4, -0.3])
    p = n @ (x_d - np.array(plane.rest_position))
    assert p > 0
    K_P_inv_n = np.linalg.inv(K_P) @ n
    expected = x_d - plane.stiffness * p / (1.0 + plane.stiffness * n @ K_P_inv_n) * K_P_inv_n
    x_star = spring_balance(K_P, x_d, plane)
    np.testing.assert_allclose(x_star, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(K_P @ (x_d - x_star), plane.force(x_star), rtol=0, atol=1e-10)
    assert plane.penetration(x_star) == pytest.approx(p / (1 + plane.stiffness * n @ K_P_inv_n))


@pytest.mark.parametrize("x_d", [(0.1, 0.25, 0.2), (0.1, 0.3, 0.2)])
def test_free_or_touching_set_point_is_the_rest(x_d):
    K_P = np.diag([500.0, 400.0, 300.0])
    np.testing.assert_array_equal(spring_balance(K_P, x_d, WALL_Y), x_d)
    np.testing.assert_array_equal(spring_balance(K_P, [0.1, 0.9, 0.2], None), [0.1, 0.9, 0.2])


def test_free_rest_is_a_copy_of_the_set_point():
    x_d = np.array([0.1, 0.2, 0.3])
    x_star = spring_balance(np.eye(3), x_d, WALL_Y)
    x_star[0] = 9.0
    assert x_d[0] == 0.1


def test_bad_gain_or_set_point_is_refused():
    with pytest.raises(DimensionError, match="K_P"):
        spring_balance(np.eye(6), [0.1, 0.4, 0.2], WALL_Y)
    with pytest.raises(DimensionError, match="x_d"):
        spring_balance(np.eye(3), [0.1, 0.4], WALL_Y)
    with pytest.raises(NonFiniteError, match="x_d"):
        spring_balance(np.eye(3), [0.1, np.nan, 0.2], WALL_Y)
    with pytest.raises(SingularMatrixError, match="positive definite"):
        spring_balance(np.diag([1.0, -1000.0, 1.0]), [0.1, 0.4, 0.2], WALL_Y)


def test_force_balance_meets_f_d_along_n_and_holds_across():
    """§14-15: K nᵀ(x* − x_r) = nᵀ f_d and x* = held across n. With n = (0, 0.6, 0.8),
    K = 2000 N/m, x_r = 0, f_d = 10 n N: nᵀx* = 10/2000 = 0.005 m."""
    n = np.array([0.0, 0.6, 0.8])
    plane = ElasticPlane(stiffness=2000.0, normal=tuple(n), rest_position=(0.0, 0.0, 0.0))
    held = np.array([0.2, 0.1, -0.3])
    x_star = force_balance(held, 10.0 * n, plane)
    assert n @ x_star == pytest.approx(0.005, abs=1e-15)
    tangent = np.array([0.0, 0.8, -0.6])
    assert tangent @ x_star == pytest.approx(tangent @ held, abs=1e-15)
    assert x_star[0] == pytest.approx(0.2, abs=1e-15)
    np.testing.assert_allclose(plane.force(x_star), 10.0 * n, rtol=1e-12)
