"""Trajectories: derivatives against finite differences, waypoints, end conditions, rules."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_pin.trajectory import Constant, CubicSpline, Sinusoid

H = 1e-6


def _check_derivatives(trajectory, times):
    for t in times:
        _, v, a = trajectory(t)
        p_plus, v_plus, _ = trajectory(t + H)
        p_minus, v_minus, _ = trajectory(t - H)
        np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * H), atol=1e-7)
        np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * H), atol=1e-6)


@pytest.fixture(params=["continuous", "heuristic"])
def spline(request):
    # the report's section 7 waypoints, plus an uneven fourth joint with a slope sign change
    return CubicSpline.per_axis(
        (0.0, 1.0, 2.5, 3.0),
        (0.0, 0.1, 0.2, 0.25),
        (0.0, 0.1, 0.2, 0.2),
        (0.0, -0.1, -0.2, -0.15),
        (0.3, -0.2, 0.4, 0.1),
        velocities=request.param,
    )


def test_spline_derivatives_match_finite_differences(spline):
    rng = np.random.default_rng(7)
    # avoid the waypoints themselves (acceleration may jump there under the heuristic rule)
    times = [t for t in rng.uniform(0.0, 3.0, 40) if min(abs(t - k) for k in spline.times) > 1e-4]
    _check_derivatives(spline, times)


def test_spline_hits_waypoints_with_zero_end_velocities(spline):
    for t, point in zip(spline.times, spline.waypoints):
        np.testing.assert_allclose(spline(t)[0], point, atol=1e-12)
    for t in (spline.times[0], spline.times[-1]):
        np.testing.assert_allclose(spline(t)[1], 0.0, atol=1e-12)
    # at rest outside [t_0, t_K]
    np.testing.assert_allclose(spline(-1.0)[0], spline.waypoints[0])
    np.testing.assert_allclose(spline(10.0)[0], spline.waypoints[-1])
    np.testing.assert_allclose(spline(10.0)[1], 0.0)


def test_continuous_rule_has_continuous_acceleration():
    spline = CubicSpline.per_axis((0.0, 1.0, 2.5, 3.0), (0.3, -0.2, 0.4, 0.1))
    for t in spline.times[1:-1]:
        before, after = spline(t - 1e-9)[2], spline(t + 1e-9)[2]
        np.testing.assert_allclose(before, after, atol=1e-6)
        # and velocity is continuous too
        np.testing.assert_allclose(spline(t - 1e-9)[1], spline(t + 1e-9)[1], atol=1e-7)


def test_heuristic_rule_velocities():
    times, points = (0.0, 1.0, 2.5, 3.0), (0.3, -0.2, 0.4, 0.5)
    spline = CubicSpline.per_axis(times, points, velocities="heuristic")
    # slope changes sign at t = 1 -> zero velocity; same sign at t = 2.5 -> mean slope
    assert spline(1.0)[1][0] == pytest.approx(0.0, abs=1e-12)
    slopes = np.diff(points) / np.diff(times)
    assert spline(2.5)[1][0] == pytest.approx(0.5 * (slopes[1] + slopes[2]))
    # the acceleration of the heuristic rule is not continuous in general
    assert abs(spline(1.0 - 1e-9)[2][0] - spline(1.0 + 1e-9)[2][0]) > 1e-3


def test_sinusoid_and_constant():
    wave = Sinusoid(amplitude=(0.1, 1.0), omega=(np.pi, 2.0), offset=(0.0, 0.5))
    _check_derivatives(wave, np.linspace(0.0, 3.0, 17))
    np.testing.assert_allclose(wave(0.25)[0], [0.1 * np.sin(np.pi / 4), 0.5 + np.sin(0.5)])
    point = Constant((0.1, 0.1, 0.15))
    p, v, a = point(3.0)
    np.testing.assert_array_equal(p, [0.1, 0.1, 0.15])
    assert not v.any() and not a.any()


@pytest.mark.parametrize(
    ("times", "points", "match"),
    [
        ((0.0, 1.0), (0.0,), "2 times but 1 waypoints"),
        ((0.0, 0.0), (0.0, 1.0), "strictly increasing"),
        ((0.0, 1.0), (0.0, np.nan), "finite"),
    ],
)
def test_spline_rejects_bad_input(times, points, match):
    with pytest.raises(ValueError, match=match):
        CubicSpline(times=times, waypoints=points)


def test_spline_rejects_unknown_rule():
    with pytest.raises(ValueError, match="velocities must be one of"):
        CubicSpline(times=(0.0, 1.0), waypoints=(0.0, 1.0), velocities="linear")
