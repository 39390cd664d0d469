"""The scopes, read from the matplotlib Figure objects :func:`ppp_pin.plotting.scope` returns.

Expected values come from the run's own arrays and from the robot's URDF limits (loaded here),
never from a picture.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import ppp_pin
from ppp_pin import experiments, plotting

SHORT = {"duration": 1.0}


@pytest.fixture(scope="module")
def runs() -> dict[str, experiments.ExperimentResult]:
    return {
        "joint_inverse_dynamics": experiments.run("joint_inverse_dynamics"),
        "joint_pd_gravity": experiments.run("joint_pd_gravity", duration=2.0),
        "operational_inverse_dynamics": experiments.run("operational_inverse_dynamics"),
        "operational_pd_gravity": experiments.run("operational_pd_gravity", **SHORT),
        "adaptive_ppp": experiments.run("adaptive_ppp", duration=2.0),
        "adaptive_1dof": experiments.run("adaptive_1dof", duration=2.0),
        "force_control": experiments.run("force_control"),
        "parallel_force_position": experiments.run("parallel_force_position"),
        "ur5_impedance_contact": experiments.run("ur5_impedance_contact"),
        "panda_force_control": experiments.run("panda_force_control"),
    }


def drawn(figure):
    FigureCanvasAgg(figure).draw()
    return figure


def axes_with_ylabel(figure, text):
    return [axis for axis in figure.axes if text in axis.get_ylabel()]


def line(axis, label):
    (found,) = [ln for ln in axis.get_lines() if ln.get_label() == label]
    return found


@pytest.mark.parametrize("name", ["joint_inverse_dynamics", "operational_inverse_dynamics"])
def test_report_figures_9_10_and_section_10_show_positions_and_velocities(runs, name):
    """The captions: "positions and velocities"; the velocity panels hold the run's velocities."""
    result = runs[name]
    figure = plotting.scope(result)
    velocity_axes = axes_with_ylabel(figure, "/dt [m/s]")
    assert len(velocity_axes) == 3
    sim = result.sim
    for i, axis in enumerate(velocity_axes):
        (actual, reference) = axis.get_lines()[:2]
        if name.startswith("joint"):
            np.testing.assert_array_equal(actual.get_ydata(), sim.dq[:, i])
            np.testing.assert_array_equal(reference.get_ydata(), sim.signals["dq_d"][:, i])
        else:
            # ẋ_e of the PPP is J q̇ = (ḋ1, ḋ3, ḋ2): the plotted rate of x agrees with it
            dx = sim.dq[:, [0, 2, 1]]
            np.testing.assert_allclose(actual.get_ydata()[1:-1], dx[1:-1, i], atol=2e-3)
            np.testing.assert_array_equal(reference.get_ydata(), sim.signals["dx_d"][:, i])
    assert len(axes_with_ylabel(figure, "τ")) == 3  # the torques are still there


def test_other_scopes_show_torques_beside_positions(runs):
    figure = plotting.scope(runs["joint_pd_gravity"])
    assert axes_with_ylabel(figure, "/dt") == []
    assert len(axes_with_ylabel(figure, "τ")) == 3


def test_joint_limits_are_drawn_where_a_joint_comes_within_ten_percent(runs):
    robot = ppp_pin.load_robot()
    figure = plotting.scope(runs["joint_inverse_dynamics"])
    limits = {}
    for i, name in enumerate(("d1", "d2", "d3")):
        (axis,) = axes_with_ylabel(figure, f"{name} [m]")
        limits[name] = {ln.get_gid(): ln.get_ydata()[0] for ln in axis.get_lines()
                        if str(ln.get_gid()).startswith("joint-limit")}
        q = runs["joint_inverse_dynamics"].sim.q[:, i]
        span = robot.q_upper[i] - robot.q_lower[i]
        near_upper = q.max() >= robot.q_upper[i] - 0.1 * span
        assert ("joint-limit-upper" in limits[name]) == near_upper
    # d2 passes its upper limit 0.1498 m: the line is there, at the URDF's value
    assert limits["d2"]["joint-limit-upper"] == pytest.approx(robot.q_upper[1])
    assert limits["d3"]["joint-limit-lower"] == pytest.approx(robot.q_lower[2])
    # the set point (0.1, 0.1, 0.15) m of §6 stays more than 10 % inside every range
    figure = plotting.scope(runs["joint_pd_gravity"])
    gids = [ln.get_gid() for axis in figure.axes for ln in axis.get_lines()]
    assert not any(str(gid).startswith("joint-limit") for gid in gids)


def test_limits_to_draw_margin():
    assert plotting.limits_to_draw(np.array([0.0, 0.05]), -0.2, 0.2) == []
    assert plotting.limits_to_draw(np.array([0.0, 0.17]), -0.2, 0.2) == [("upper", 0.2)]
    assert plotting.limits_to_draw(np.array([-0.19, 0.19]), -0.2, 0.2) == [
        ("lower", -0.2), ("upper", 0.2)]
    assert plotting.limits_to_draw(np.array([0.0, 1e9]), -np.inf, np.inf) == []


@pytest.mark.parametrize("name", ["panda_force_control", "ur5_impedance_contact",
                                  "operational_pd_gravity", "force_control", "adaptive_1dof"])
def test_no_axis_uses_an_offset(runs, name):
    """panda_force_control's θ stays within 1 mrad of 2.54 rad: matplotlib's default formatter
    writes that axis as "+2.541" plus small ticks."""
    figure = drawn(plotting.scope(runs[name]))
    for axis in figure.axes:
        assert axis.yaxis.get_offset_text().get_text() == "", axis.get_ylabel()
        assert axis.xaxis.get_offset_text().get_text() == ""


def test_reference_labels_name_their_axis(runs):
    figure = plotting.scope(runs["operational_pd_gravity"])
    for axis_name in ("x", "y", "z"):
        (axis,) = axes_with_ylabel(figure, f"{axis_name} [m]")
        labels = [ln.get_label() for ln in axis.get_lines()]
        assert f"$x_{{d,{axis_name}}}$" in labels
        assert f"$x_{{e,{axis_name}}}$" in labels


def test_estimates_and_truth_are_told_apart_even_for_equal_masses(runs):
    result = runs["adaptive_ppp"]
    theta = result.arrays["theta"]
    assert theta[0] == theta[1]  # m1 = m2 = 2.88 kg: one panel each keeps both visible
    figure = plotting.scope(result)
    panels = [axis for axis in figure.axes if r"\hat{\theta}" in axis.get_ylabel()]
    assert len(panels) == len(theta)
    for i, axis in enumerate(panels):
        estimate = line(axis, rf"$\hat{{\theta}}_{{{i + 1}}}$ estimate")
        (truth,) = [ln for ln in axis.get_lines() if "true" in ln.get_label()]
        assert estimate.get_linestyle() != truth.get_linestyle()
        np.testing.assert_array_equal(estimate.get_ydata(), result.sim.signals["theta_hat"][:, i])
        assert truth.get_ydata()[0] == pytest.approx(theta[i])
    # the combining hat (U+0302) draws as a plain θ in matplotlib: never used
    texts = [t.get_text() for axis in figure.axes for t in axis.get_legend().get_texts()]
    assert not any("\u0302" in text for text in texts + [a.get_ylabel() for a in figure.axes])


@pytest.mark.parametrize(("name", "unit"), [("force_control", "N"),
                                            ("parallel_force_position", "m")])
def test_identity_panels_have_labels_and_units(runs, name, unit):
    figure = plotting.scope(runs[name])
    panels = [axis for axis in figure.axes if axis.get_title().endswith("component")]
    assert [axis.get_ylabel() for axis in panels] == [f"{c} [{unit}]" for c in "xyz"]
    lhs = runs[name].arrays["identity_lhs"]
    for i, axis in enumerate(panels):
        np.testing.assert_array_equal(axis.get_lines()[0].get_ydata(), lhs[:, i])


def test_legends_readable_and_png_at_150_dpi(runs, tmp_path):
    figure = plotting.scope(runs["force_control"])
    assert figure.get_dpi() == 150
    for axis in figure.axes:
        for text in axis.get_legend().get_texts():
            assert text.get_fontsize() >= 9
    path = tmp_path / "scope.png"
    plotting.save_scope(runs["force_control"], path)
    width, height = struct.unpack(">II", path.read_bytes()[16:24])
    inches = figure.get_size_inches()
    assert (width, height) == (round(inches[0] * 150), round(inches[1] * 150))


def test_extra_experiments_are_not_given_a_report_section(runs):
    figure = plotting.scope(runs["ur5_impedance_contact"])
    assert "§" not in figure.get_suptitle()
    assert plotting.section_label(16) == "beyond the report"
    assert plotting.section_label(7) == "§7"


def test_joint_limits_on_the_task_axis_of_the_ppp(ppp_compliance):
    """§11: x_d,y = 0.5 m needs d3 = 0.3 m, past its 0.2 m limit; y = d3 + 0.2 (errata E3),
    so the limit line sits at y = 0.4 m on the y panel, and nowhere else."""
    robot = ppp_pin.load_robot()
    figure = plotting.scope(ppp_compliance)
    lines = {axis.get_ylabel(): [ln for ln in axis.get_lines()
                                 if str(ln.get_gid()).startswith("joint-limit")]
             for axis in figure.axes}
    (upper,) = lines["y [m]"]
    assert upper.get_gid() == "joint-limit-upper"
    assert upper.get_ydata()[0] == pytest.approx(robot.q_upper[2] + 0.2)
    assert "d3" in upper.get_label()
    assert lines["x [m]"] == [] and lines["z [m]"] == []


def test_task_axes_of_joints_only_for_a_cartesian_robot(runs):
    ppp = ppp_pin.load_robot()
    sim = runs["operational_pd_gravity"].sim
    mapping = plotting.task_axes_of_joints(ppp, sim.q, sim.x)
    assert [(j, s) for j, s, _ in mapping] == [(0, 1.0), (2, 1.0), (1, 1.0)]
    np.testing.assert_allclose([c for *_, c in mapping], [0.2, 0.2, 0.2502], atol=1e-12)
    arm = runs["ur5_impedance_contact"]
    from ppp_pin.viewer import robot_of

    assert plotting.task_axes_of_joints(robot_of(arm), arm.sim.q, arm.sim.x) is None


@pytest.fixture(scope="module")
def ppp_compliance():
    return experiments.run("compliance_contact")


def test_a_robots_own_regressor_draws_its_estimate_errors_in_one_panel():
    """The UR5's adaptive run estimates dozens of parameters: one panel of θ̂_i − θ_i (one line
    each, from the logged θ̂ and the npz's θ) instead of a panel per parameter, and the title
    names the robot the set-up was derived for."""
    run = experiments.run("adaptive_ppp", robot="ur5", duration=0.5)
    theta_hat, theta = run.sim.signals["theta_hat"], run.arrays["theta"]
    assert theta_hat.shape[1] > plotting.ESTIMATES_PER_ROW
    figure = drawn(plotting.scope(run))
    (panel,) = [axis for axis in figure.axes if "parameters" in axis.get_title()]
    assert len(panel.lines) == theta_hat.shape[1]
    np.testing.assert_allclose(panel.lines[0].get_ydata(), theta_hat[:, 0] - theta[0])
    assert "of ur5" in figure.get_suptitle() and "PPP" not in figure.get_suptitle()
