"""Bad input gets the package's own exceptions, with messages that say what was wrong."""

from __future__ import annotations

import re

import numpy as np
import pytest

import ppp_pin
from ppp_pin import dynamics, kinematics, symbolic
from ppp_pin.errors import (
    DimensionError,
    FrameNotFoundError,
    InvalidArgumentError,
    NonFiniteError,
    PppPinError,
    URDFError,
)


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


ZERO = np.zeros(3)

CALLS = {
    "forward": lambda robot, q: kinematics.forward(robot, q),
    "geometric_jacobian": lambda robot, q: kinematics.geometric_jacobian(robot, q),
    "analytical_jacobian": lambda robot, q: kinematics.analytical_jacobian(robot, q),
    "frame_transforms": lambda robot, q: kinematics.frame_transforms(robot, q),
    "jacobian_dot": lambda robot, q: kinematics.jacobian_dot(robot, q, ZERO),
    "mass_matrix": lambda robot, q: dynamics.mass_matrix(robot, q),
    "coriolis_matrix": lambda robot, q: dynamics.coriolis_matrix(robot, q, ZERO),
    "gravity": lambda robot, q: dynamics.gravity(robot, q),
    "inverse_dynamics": lambda robot, q: dynamics.inverse_dynamics(robot, q, ZERO, ZERO),
    "potential_energy": lambda robot, q: dynamics.potential_energy(robot, q),
    "operational_space": lambda robot, q: dynamics.operational_space(robot, q, ZERO),
}


@pytest.mark.parametrize("name", sorted(CALLS))
def test_wrong_shape_is_a_dimension_error_naming_the_shapes(ppp, name):
    with pytest.raises(DimensionError, match=r"q must have shape \(3,\), got shape \(2,\)"):
        CALLS[name](ppp, [0.0, 0.0])
    with pytest.raises(DimensionError, match=r"got shape \(3, 3\)"):
        CALLS[name](ppp, np.zeros((3, 3)))
    with pytest.raises(DimensionError, match="vector of 3 numbers"):
        CALLS[name](ppp, "abc")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("name", sorted(CALLS))
def test_non_finite_input_is_a_non_finite_error(ppp, name, bad):
    with pytest.raises(NonFiniteError, match="q must be finite"):
        CALLS[name](ppp, [0.0, bad, 0.0])


def test_non_finite_velocity_and_acceleration_name_the_argument(ppp):
    with pytest.raises(NonFiniteError, match="dq must be finite"):
        dynamics.coriolis_matrix(ppp, ZERO, [np.nan, 0, 0])
    with pytest.raises(NonFiniteError, match="ddq must be finite"):
        dynamics.inverse_dynamics(ppp, ZERO, ZERO, [0, 0, np.inf])
    with pytest.raises(DimensionError, match="ddx must have shape"):
        dynamics.operational_space(ppp, ZERO, ZERO).u([1.0, 2.0])
    with pytest.raises(DimensionError, match=r"target must be a 3-vector position"):
        kinematics.inverse(ppp, [0.2, 0.2])
    with pytest.raises(DimensionError, match=r"R must have shape \(3, 3\)"):
        kinematics.euler_zyz(np.eye(4))
    with pytest.raises(NonFiniteError, match="target must be finite"):
        kinematics.inverse(ppp, [0.2, np.nan, 0.25])


def test_errors_are_also_builtins(ppp):
    with pytest.raises(ValueError):
        kinematics.forward(ppp, [0.0])
    with pytest.raises(KeyError):
        kinematics.forward(ppp, ZERO, frame="tool0")


def test_unknown_frame_lists_the_frames_that_exist(ppp):
    with pytest.raises(FrameNotFoundError, match=r"no frame 'tool0'.*'ee'") as info:
        kinematics.forward(ppp, ZERO, frame="tool0")
    assert "link2" in str(info.value)
    with pytest.raises(FrameNotFoundError, match="'ee'"):
        kinematics.geometric_jacobian(ppp, ZERO, frame="gripper")
    with pytest.raises(FrameNotFoundError, match=r"no frame 'tool0' in ppp\.urdf.*'ee'"):
        ppp_pin.load_robot(ee_frame="tool0")


def test_frame_transforms_of_a_robot_without_the_dh_frames(tmp_path):
    path = tmp_path / "one.urdf"
    path.write_text(
        '<robot name="one"><link name="base"/><link name="tip"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="prismatic"><parent link="base"/><child link="tip"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>"
    )
    robot = ppp_pin.load_robot(path, ee_frame="tip")
    with pytest.raises(FrameNotFoundError, match="lacks the DH frames"):
        kinematics.frame_transforms(robot, [0.0])


BAD_URDFS = {
    "not_xml": ("this is not <xml", "not well-formed XML"),
    "wrong_root": ("<model><link name='a'/></model>", "root <model>, expected <robot>"),
    "no_link": ("<robot name='x'/>", "has no <link>"),
    "bad_joint_type": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='banana'>"
        "<parent link='a'/><child link='b'/></joint></robot>",
        "joint 'j' has type 'banana'",
    ),
    "missing_child_link": (
        "<robot name='x'><link name='a'/><joint name='j' type='fixed'>"
        "<parent link='a'/><child link='b'/></joint></robot>",
        "child link 'b' is not a <link>",
    ),
    "prismatic_without_limit": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='prismatic'>"
        "<parent link='a'/><child link='b'/></joint></robot>",
        "prismatic joint 'j' has no <limit>",
    ),
    "bad_mass": (
        "<robot name='x'><link name='a'><inertial><mass value='heavy'/></inertial></link></robot>",
        "link 'a' mass must be 1 finite number",
    ),
    "nan_origin": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='fixed'>"
        "<origin xyz='0 nan 0'/><parent link='a'/><child link='b'/></joint></robot>",
        "joint 'j' origin xyz must be 3 finite",
    ),
    "negative_mass": (
        "<robot name='x'><link name='a'><inertial><mass value='-2'/></inertial></link></robot>",
        "link 'a' mass must be >= 0 [kg], got -2",
    ),
    "limits_reversed": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='prismatic'>"
        "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
        "<limit lower='0.5' upper='-0.5' effort='1' velocity='1'/></joint></robot>",
        "joint 'j' has limit lower=0.5 > upper=-0.5",
    ),
    "negative_effort": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='prismatic'>"
        "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
        "<limit lower='-1' upper='1' effort='-5' velocity='1'/></joint></robot>",
        "joint 'j' limit effort must be >= 0, got -5",
    ),
    "zero_axis": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='prismatic'>"
        "<parent link='a'/><child link='b'/><axis xyz='0 0 0'/>"
        "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>",
        "joint 'j' has a zero axis '0 0 0'",
    ),
    "two_roots": (
        "<robot name='x'><link name='a'/><link name='b'/></robot>",
        "one root link, found root links ['a', 'b']",
    ),
    "two_parents": (
        "<robot name='x'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j1' type='fixed'><parent link='a'/><child link='c'/></joint>"
        "<joint name='j2' type='fixed'><parent link='b'/><child link='c'/></joint></robot>",
        "link 'c' is the child of two joints",
    ),
    "no_root": (
        "<robot name='x'><link name='a'/><link name='b'/>"
        "<joint name='j1' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='j2' type='fixed'><parent link='b'/><child link='a'/></joint></robot>",
        "found root links []",
    ),
    "cycle": (
        "<robot name='x'><link name='r'/><link name='a'/><link name='b'/>"
        "<joint name='j1' type='fixed'><parent link='b'/><child link='a'/></joint>"
        "<joint name='j2' type='fixed'><parent link='a'/><child link='b'/></joint></robot>",
        "the joints form a loop through",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_malformed_urdf_is_a_urdf_error_naming_the_fault(tmp_path, case):
    text, message = BAD_URDFS[case]
    path = tmp_path / f"{case}.urdf"
    path.write_text(text)
    with pytest.raises(URDFError, match=re.escape(message)) as info:
        ppp_pin.load_robot(path, ee_frame="a")
    assert str(path) in str(info.value)
    with pytest.raises(URDFError):
        symbolic.derive(path)


def test_missing_urdf_file(tmp_path):
    missing = tmp_path / "nowhere.urdf"
    with pytest.raises(URDFError, match=r"URDF file not found: .*nowhere\.urdf"):
        ppp_pin.load_robot(missing)
    with pytest.raises(URDFError, match=r"no robot .*nowhere\.urdf.*not a URDF or robot card"):
        symbolic.derive(missing)


def test_missing_mesh_is_a_urdf_error(tmp_path):
    path = tmp_path / "mesh.urdf"
    path.write_text(
        "<robot name='x'><link name='a'><visual><geometry>"
        "<mesh filename='package://nowhere/part.stl'/></geometry></visual></link></robot>"
    )
    with pytest.raises(URDFError, match=r"nowhere/part\.stl"):
        ppp_pin.load_robot(path, ee_frame="a")


def test_arguments_of_the_wrong_type_name_what_is_valid(ppp):
    with pytest.raises(URDFError, match=r"urdf must be a path to a URDF file or None, got 5"):
        ppp_pin.load_robot(5)
    with pytest.raises(FrameNotFoundError, match=r"ee_frame must be a frame name"):
        ppp_pin.load_robot(ee_frame=5)
    with pytest.raises(FrameNotFoundError, match=r"no frame 3 in 'ppp'; frames are .*'ee'"):
        kinematics.forward(ppp, ZERO, frame=3)
    with pytest.raises(DimensionError, match=r"target must be a 3-vector position .* got 'abc'"):
        kinematics.inverse(ppp, "abc")


def test_a_single_package_dir_or_locked_joint_may_be_a_string(tmp_path):
    robot = ppp_pin.load_robot(package_dirs=str(tmp_path), locked_joints="d1")
    assert robot.package_dirs == (str(tmp_path),)
    assert robot.locked_joints == ("d1",)
    assert robot.joint_names == ["d2", "d3"]


@pytest.mark.parametrize(
    "R, message",
    [
        (np.ones((3, 3)), r"R must be a rotation matrix .* got \|R\^T R - I\| = 3"),
        (np.diag([1.0, 1.0, -1.0]), r"det R = -1"),
        (2.0 * np.eye(3), r"\|R\^T R - I\| = 3"),
    ],
)
def test_euler_zyz_refuses_a_matrix_that_is_not_a_rotation(R, message):
    with pytest.raises(InvalidArgumentError, match=message):
        kinematics.euler_zyz(R)


def test_every_error_is_a_ppp_pin_error(ppp):
    for call in (
        lambda: kinematics.forward(ppp, [np.nan] * 3),
        lambda: kinematics.forward(ppp, ZERO, frame="x"),
        lambda: ppp_pin.load_robot("/nonexistent/robot.urdf"),
        lambda: kinematics.inverse(ppp, [1.0, 1.0, 1.0]),
    ):
        with pytest.raises(PppPinError):
            call()


def _boundary(robot):
    """Every public entry that takes arrays, with valid arguments: (name, callable, {argument:
    value}). Laws take a RobotState and a reference, checked when built; the helper methods of
    the interaction laws take arrays."""
    from ppp_pin.control import interaction
    from ppp_pin.control.references import ForceReference, JointReference, TaskReference
    from ppp_pin.state import RobotState

    x = ZERO + 0.1
    Md = np.eye(3)
    admittance = interaction.Admittance(model=robot, Mt=Md, Kdt=1.0, Kpt=1.0, Kp=1.0, Kd=1.0)
    force = interaction.ForceControl(model=robot, Md=Md, Kd=1.0, Kp=1.0, Kf=1.0, Ki=1.0)
    return [
        ("RobotState", lambda **a: RobotState(robot, **a).q, {"q": x, "dq": ZERO, "h_e": ZERO}),
        ("JointReference", lambda **a: JointReference(**a).q, {"q": x, "dq": ZERO, "ddq": ZERO}),
        ("TaskReference", lambda **a: TaskReference(**a).x, {"x": x, "dx": ZERO, "ddx": ZERO}),
        ("ForceReference", lambda **a: ForceReference(**a).f, {"f": x, "x_F": ZERO, "x": ZERO}),
        ("Admittance.frame", admittance.compliant_frame_acceleration,
         {"z": ZERO, "dz": ZERO, "h_A": ZERO}),
        ("ForceControl.x_F", force.position_reference, {"force_error": ZERO, "x_I": ZERO}),
        ("ForceControl.rate", force.integral_rate, {"force_error": ZERO}),
        ("ForceControl.error", force.force_error, {"f_d": ZERO, "h_e": ZERO}),
    ]  # fmt: skip


def test_every_array_argument_is_checked_and_named(ppp):
    """Each array argument at the public boundary (the robot state, the references, the
    interaction laws' helpers), made the wrong size or non-finite in turn, is refused with its
    own name (never a numpy broadcast error or Pinocchio's own)."""
    for label, method, arguments in _boundary(ppp):
        assert np.all(np.isfinite(np.ravel(method(**arguments)))), label
        prefix = f"{label}." if label.endswith("Reference") else ""
        for name, value in arguments.items():
            first = name == next(iter(arguments))
            short = dict(arguments, **{name: np.asarray(value)[:2]})
            if not (prefix and first):  # a reference's size is that of its first field
                with pytest.raises(DimensionError, match=rf"^{prefix}{name} must have shape"):
                    method(**short)
            bad = np.array(value, dtype=float)
            bad[0] = np.nan
            with pytest.raises(NonFiniteError, match=rf"^{prefix}{name} must be finite"):
                method(**dict(arguments, **{name: bad}))


def test_every_law_refuses_a_bad_old_style_call_by_name(ppp):
    """The 0.1 signatures (deprecated shims) check their arguments through the state and the
    references: a wrong-sized q is named."""
    from ppp_pin.control import joint, operational

    laws = [
        (joint.JointPD(model=ppp, Kp=1.0, Kd=1.0), (ZERO, ZERO, ZERO)),
        (operational.OperationalPD(model=ppp, Kp=1.0, Kd=1.0), (ZERO, ZERO, ZERO + 0.3)),
    ]
    for law, arguments in laws:
        with pytest.warns(DeprecationWarning, match="torque"):
            assert law.torque(*arguments).shape == (3,)
        with (
            pytest.warns(DeprecationWarning),
            pytest.raises(DimensionError, match=r"^q must have shape"),
        ):
            law.torque(ZERO[:2], *arguments[1:])


