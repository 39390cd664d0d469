"""Hand-written URDFs as people write them (issues 13 and 14): what is accepted, what is refused
before anything runs, and with which message; continuous joints take angles."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import dynamics, kinematics, load_robot
from ppp_pin.errors import DimensionError, InvalidArgumentError, URDFError
from ppp_pin.robot import (
    angles_from_q,
    configuration,
    effort_limit_notes,
    q_from_angles,
    urdf_path,
)
from ppp_pin.sim import simulate

PPP = urdf_path("ppp").read_text()
LINK3_INERTIAL = PPP[PPP.index("<inertial>", PPP.index('<link name="link3">')) :]
LINK3_INERTIAL = LINK3_INERTIAL[: LINK3_INERTIAL.index("</inertial>") + len("</inertial>")]
LINK3_INERTIA = '<inertia ixx="0.0267708333" ixy="0" ixz="0" iyy="0.0267708333" iyz="0" izz="0.0002083333"/>'  # noqa: E501


def _write(tmp_path, text: str, name: str = "robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _edit(old: str, new: str, count: int = 1) -> str:
    assert old in PPP, old
    return PPP.replace(old, new, count)


# --- effort limits --------------------------------------------------------------------------


def test_effort_zero_or_absent_is_no_limit(tmp_path):
    text = _edit('effort="50" velocity', 'effort="0" velocity')
    text = text.replace('effort="50" velocity', "velocity", 1)  # d2: no effort attribute
    robot = load_robot(_write(tmp_path, text))
    assert robot.effort_limit.tolist() == [np.inf, np.inf, 50.0]
    assert robot.unlimited_effort_joints == ["d1", "d2"]
    assert effort_limit_notes(robot) == [
        "effort limits: the URDF gives none for joint(s) d1, d2 (effort 0 or absent): their "
        "torques are not saturated"
    ]
    assert effort_limit_notes(load_robot()) == []

    class Push:
        def reset(self):
            pass

        def __call__(self, t, q, dq, h_e):
            return np.array([200.0, 200.0, 200.0]), {}

    sim = simulate(robot, Push(), np.zeros(3), duration=0.01, joint_limits="record")
    # d1, d2: no saturation (200 N applied); d3 saturates at its 50 N.
    np.testing.assert_allclose(sim.tau[:-1], np.tile([200.0, 200.0, 50.0], (len(sim.t) - 1, 1)))


# --- mass and inertia -----------------------------------------------------------------------


def test_a_moving_link_without_mass_is_refused_naming_it(tmp_path):
    path = _write(tmp_path, _edit(LINK3_INERTIAL, ""))
    with pytest.raises(URDFError, match=r"joint 'd3' moves links \['link3', 'ee'\] and none has"):
        load_robot(path)
    with pytest.raises(URDFError, match=r"add an <inertial> with <mass .* to link 'link3'"):
        load_robot(path)


def test_a_massless_link_carried_with_massive_ones_is_fine(tmp_path):
    link2 = PPP.index('<link name="link2">')
    start = PPP.index("<inertial>", link2)
    end = PPP.index("</inertial>", link2) + len("</inertial>")
    robot = load_robot(_write(tmp_path, PPP[:start] + PPP[end:]))
    B = dynamics.mass_matrix(robot, np.zeros(3))
    # d2 now moves link3 alone: b22 = m3 = 2 kg; d1 moves link2 (massless) and link3.
    np.testing.assert_allclose(np.diag(B), [2.88 + 2.0, 2.0, 2.0], atol=1e-12)


@pytest.mark.parametrize(
    ("inertia", "problem"),
    [
        ('ixx="-0.01" iyy="0.02" izz="0.02"', "negative principal moment"),
        ('ixx="0.01" iyy="0.01" izz="0.05"', "triangle inequality"),
    ],
)
def test_a_non_physical_inertia_is_refused_naming_the_link(tmp_path, inertia, problem):
    text = _edit(LINK3_INERTIA, f'<inertia {inertia} ixy="0" ixz="0" iyz="0"/>')
    with pytest.raises(URDFError, match=rf"link 'link3' has a non-physical inertia.*{problem}"):
        load_robot(_write(tmp_path, text))


def test_a_point_mass_is_physical(tmp_path):
    text = _edit(LINK3_INERTIA, '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>')
    assert load_robot(_write(tmp_path, text)).nv == 3


# --- structure ------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_a_floating_or_planar_base_is_refused(tmp_path, kind):
    text = _edit(
        '<link name="base_link">',
        f'<link name="world"/><joint name="free" type="{kind}"><parent link="world"/>'
        '<child link="base_link"/></joint><link name="base_link">',
    )
    with pytest.raises(URDFError, match=rf"joint 'free' is '{kind}': a {kind} base is not"):
        load_robot(_write(tmp_path, text))


_BRANCH = (
    '<joint name="{name}" type="{kind}"><parent link="link1"/><child link="{name}_link"/>'
    '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    '<link name="{name}_link"><inertial><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>'
)


def test_several_end_effectors_are_refused(tmp_path):
    text = _edit("</robot>", _BRANCH.format(name="second", kind="prismatic"))
    with pytest.raises(URDFError, match=r"link 'link1' branches into 2 chains of moving joints"):
        load_robot(_write(tmp_path, text))
    # Locking the second branch makes it one serial chain again.
    assert load_robot(_write(tmp_path, text), locked_joints=["second"]).nv == 3


def test_a_fixed_sensor_branch_is_fine(tmp_path):
    text = _edit("</robot>", _BRANCH.format(name="camera", kind="fixed"))
    robot = load_robot(_write(tmp_path, text))
    assert robot.nv == 3 and robot.model.existFrame("camera_link")


def test_a_closed_loop_is_refused(tmp_path):
    text = _edit(
        "</robot>",
        '<joint name="loop" type="fixed"><parent link="link1"/><child link="link3"/></joint>'
        "</robot>",
    )
    with pytest.raises(URDFError, match="closed kinematic loops are not supported"):
        load_robot(_write(tmp_path, text))


def test_no_moving_joint_is_refused(tmp_path):
    text = PPP
    for joint in ("d1", "d2", "d3"):
        old = f'<joint name="{joint}" type="prismatic">'
        text = text.replace(old, old.replace("prismatic", "fixed"))
    with pytest.raises(URDFError, match="has no moving joint"):
        load_robot(_write(tmp_path, text))
    with pytest.raises(URDFError, match=r"no moving joint .*after locking \['d1', 'd2', 'd3'\]"):
        load_robot(locked_joints=["d1", "d2", "d3"])


def test_rpy_written_as_3_14_is_accepted(tmp_path):
    text = _edit('<origin xyz="0 0 0.2" rpy="0 0 0"/>', '<origin xyz="0 0 0.2" rpy="0 3.14 0"/>')
    robot = load_robot(_write(tmp_path, text))
    reference = load_robot()
    q = np.array([0.1, -0.05, 0.07])
    # d3's joint frame is turned by Ry(3.14) about its origin: the ee follows that rotation.
    T_2 = kinematics.forward(reference, q, "link2")
    Ry = pin.utils.rotate("y", 3.14)
    expected_p = T_2[:3, 3] + T_2[:3, :3] @ (np.array([0, 0, 0.2]) + Ry @ np.array([0, 0, q[2]]))
    np.testing.assert_allclose(kinematics.forward(robot, q)[:3, 3], expected_p, atol=1e-12)


# --- bad arguments --------------------------------------------------------------------------


def test_bad_paths_are_urdf_errors():
    with pytest.raises(URDFError, match="NUL byte"):
        load_robot("robot\0.urdf")
    with pytest.raises(URDFError, match=r"\(5000 characters\)' cannot be used"):
        load_robot("x" * 4995 + ".urdf")
    with pytest.raises(URDFError, match="cannot be used"):
        load_robot("/tmp/" + "y" * 300 + ".urdf")


@pytest.mark.parametrize(
    ("locked", "message"),
    [
        (5, "locked_joints must be a list of joint names"),
        ([1, 2], "locked_joints must be a list of joint names"),
        (["d1", "d1"], r"locked_joints lists joint\(s\) \['d1'\] more than once"),
    ],
)
def test_bad_locked_joints(locked, message):
    with pytest.raises(InvalidArgumentError, match=message):
        load_robot(locked_joints=locked)


# --- continuous joints take angles ----------------------------------------------------------


@pytest.fixture(scope="module")
def continuous_pair(tmp_path_factory):
    """The link1dof robot with its revolute joint, and the same with a continuous joint."""
    folder = tmp_path_factory.mktemp("continuous")
    text = urdf_path("link1dof").read_text()
    assert 'type="revolute"' in text
    revolute = folder / "revolute.urdf"
    revolute.write_text(text)
    continuous = folder / "continuous.urdf"
    continuous.write_text(text.replace('type="revolute"', 'type="continuous"', 1))
    return load_robot(revolute), load_robot(continuous)


def test_continuous_joint_takes_its_angle(continuous_pair):
    revolute, continuous = continuous_pair
    assert (continuous.nq, continuous.nv) == (2, 1)
    rng = np.random.default_rng(3)
    for theta in rng.uniform(-np.pi, np.pi, 10):
        q = np.array([theta])
        np.testing.assert_allclose(
            kinematics.forward(continuous, q), kinematics.forward(revolute, q), atol=1e-12
        )
        np.testing.assert_allclose(
            kinematics.geometric_jacobian(continuous, q),
            kinematics.geometric_jacobian(revolute, q),
            atol=1e-12,
        )
        np.testing.assert_allclose(
            dynamics.gravity(continuous, q), dynamics.gravity(revolute, q), atol=1e-12
        )
        np.testing.assert_allclose(
            dynamics.mass_matrix(continuous, q), dynamics.mass_matrix(revolute, q), atol=1e-12
        )
        pair = q_from_angles(continuous, q)
        np.testing.assert_allclose(pair, [np.cos(theta), np.sin(theta)])
        np.testing.assert_allclose(angles_from_q(continuous, pair), q)
        # The internal (cos, sin) form is still accepted, and gives the same.
        np.testing.assert_allclose(
            kinematics.forward(continuous, pair), kinematics.forward(continuous, q)
        )


def test_a_degenerate_cos_sin_pair_is_refused(continuous_pair):
    _, continuous = continuous_pair
    with pytest.raises(InvalidArgumentError, match=r"continuous joint 'q' takes an angle"):
        kinematics.forward(continuous, [0.0, 0.0])
    with pytest.raises(DimensionError, match="must hold 1 joint values"):
        configuration(continuous, [0.0, 0.0, 0.0])


def test_a_joint_without_an_effort_limit_is_said_in_the_notes(tmp_path):
    """effort 0 in a URDF means no limit: a run on the URDF's limits says which joints."""
    from ppp_pin.experiments.result import saturation_notes
    from ppp_pin.robot import urdf_path

    text = urdf_path("ppp").read_text()
    first = text.index('effort="')
    end = text.index('"', first + len('effort="'))
    unlimited = text[:first] + 'effort="0"' + text[end + 1 :]
    path = tmp_path / "ppp_free_d1.urdf"
    path.write_text(unlimited)
    robot = load_robot(path)
    sim = simulate(robot, lambda t, q, dq, h: np.zeros(3), np.zeros(3), duration=0.01)
    notes = saturation_notes(sim)
    assert any("no effort limit" in note and robot.joint_names[0] in note for note in notes)
    assert not any(robot.joint_names[1] in note for note in notes if "effort" in note)
