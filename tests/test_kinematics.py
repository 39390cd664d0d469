"""Report section 1: DH chain, frames, inverse kinematics, Jacobians, ZYZ angles.

Every check uses a reference that does not go through the code under test: elementary
rotation/translation matrices, yourdfpy's own URDF forward kinematics, finite differences, the
report's printed formulas.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st

import ppp_pin
from ppp_pin import kinematics
from ppp_pin.errors import ReachabilityError
from ppp_pin.robot import example_robot_data_dir

PPP_URDF = Path(__file__).resolve().parent.parent / "urdf" / "ppp.urdf"
LOWER = np.array([-0.2, -0.2502, -0.2])  # report §1.1
UPPER = np.array([0.2, 0.1498, 0.2])
H = 1e-6  # finite-difference step [m or rad]


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def ur5() -> ppp_pin.Robot:
    path = example_robot_data_dir() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    return ppp_pin.load_robot(path, ee_frame="tool0")


def random_ppp_q(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(LOWER, UPPER)


def random_ur5_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6)


# --- independent references ----------------------------------------------------------------


def Rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def Ry(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def Rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def homogeneous(R: np.ndarray | None = None, p: tuple[float, float, float] = (0, 0, 0)):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def dh_reference(q: np.ndarray) -> dict[str, np.ndarray]:
    """The report's Table 1 composed from elementary motions, Rz(θ) Tz(d) Tx(a) Rx(α)."""
    d1, d2, d3 = q
    rows = {
        "B_T_0": (-np.pi / 2, -np.pi / 2, 0.0, 0.4),
        "B_T_1": (0.0, np.pi / 2, 0.0, d1 + 0.2),
        "B_T_2": (-np.pi / 2, np.pi / 2, 0.0, d2 - 0.1498),
        "B_T_E": (0.0, 0.0, 0.0, d3 + 0.2),
    }
    out, T = {}, np.eye(4)
    for key, (theta, alpha, a, d) in rows.items():
        T = (
            T
            @ homogeneous(Rz(theta))
            @ homogeneous(p=(0, 0, d))
            @ homogeneous(p=(a, 0, 0))
            @ homogeneous(Rx(alpha))
        )
        out[key] = T
    return out


def report_transforms(q: np.ndarray) -> dict[str, np.ndarray]:
    """B_T_i exactly as printed in report §1.3."""
    d1, d2, d3 = q
    return {
        "B_T_0": np.array([[0, 1, 0, d1 + 0.2], [-1, 0, 0, 0], [0, 0, 1, 0.4], [0, 0, 0, 1]]),
        "B_T_1": np.array([[0, 1, 0, d1 + 0.2], [-1, 0, 0, 0], [0, 0, 1, 0.4], [0, 0, 0, 1]]),
        "B_T_2": np.array(
            [[-1, 0, 0, d1 + 0.2], [0, 0, 1, 0], [0, 1, 0, d2 + 0.2502], [0, 0, 0, 1]]
        ),
        "B_T_E": np.array(
            [[-1, 0, 0, d1 + 0.2], [0, 0, 1, d3 + 0.2], [0, 1, 0, d2 + 0.2502], [0, 0, 0, 1]]
        ),
    }


def rotation_error(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Rotation vector of R_a R_bᵀ (base axes)."""
    return pin.log3(R_a @ R_b.T)


# --- DH chain, Pinocchio frames, yourdfpy ---------------------------------------------------


def _elementary(theta: float, alpha: float, a: float, d: float) -> np.ndarray:
    """Rz(θ) Tz(d) Tx(a) Rx(α), the four elementary transforms multiplied out."""
    Rz, Tz, Tx, Rx = np.eye(4), np.eye(4), np.eye(4), np.eye(4)
    Rz[:2, :2] = [[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]
    Tz[2, 3] = d
    Tx[0, 3] = a
    Rx[1:3, 1:3] = [[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]]
    return Rz @ Tz @ Tx @ Rx


def test_dh_transform_is_rz_tz_tx_rx_and_the_one_cards_use():
    from ppp_pin import rotations
    from ppp_pin.robot import card_urdf, cards

    rng = np.random.default_rng(26)
    for theta, alpha, a, d in rng.uniform(-4.0, 4.0, (100, 4)):
        np.testing.assert_allclose(
            kinematics.dh_transform(theta, alpha, a, d), _elementary(theta, alpha, a, d),
            atol=1e-14,
        )  # fmt: skip
    assert kinematics.dh_transform is rotations.dh_transform is card_urdf.dh_transform
    assert cards.dh_transform is rotations.dh_transform  # a card's base and ee offsets
    # The same entries, symbolic (what symbolic.derive multiplies): Rz Tz Tx Rx with symbols.
    import sympy as sp

    t, al, a, d = sp.symbols("theta alpha a d", real=True)
    Rz = sp.Matrix([[sp.cos(t), -sp.sin(t), 0, 0], [sp.sin(t), sp.cos(t), 0, 0], [0, 0, 1, 0],
                    [0, 0, 0, 1]])  # fmt: skip
    Rx = sp.Matrix([[1, 0, 0, 0], [0, sp.cos(al), -sp.sin(al), 0], [0, sp.sin(al), sp.cos(al), 0],
                    [0, 0, 0, 1]])  # fmt: skip
    Tz, Tx = sp.eye(4), sp.eye(4)
    Tz[2, 3], Tx[0, 3] = d, a
    entries = rotations.dh_entries(sp.cos(t), sp.sin(t), sp.cos(al), sp.sin(al), a, d)
    assert sp.simplify(sp.Matrix(entries) - Rz * Tz * Tx * Rx) == sp.zeros(4, 4)
    assert kinematics.dh_transform.__doc__.startswith("A = Rz(θ) Tz(d) Tx(a) Rx(α)")


def test_dh_table_is_the_reports_table_1():
    c0, c1, c2, c3 = 0.4, 0.2, 0.1498, 0.2502
    half_pi = np.pi / 2
    table_1 = (
        kinematics.DHRow("B-0", -half_pi, -half_pi, 0.0, c0),
        kinematics.DHRow("0-1", 0.0, half_pi, 0.0, c1, joint=0),
        kinematics.DHRow("1-2", -half_pi, half_pi, 0.0, -c2, joint=1),
        kinematics.DHRow("2-E", 0.0, 0.0, 0.0, c1, joint=2),
    )
    assert kinematics.dh_table() == table_1
    assert [row.d_text for row in table_1[1:]] == ["d1 + 0.2", "d2 - 0.1498", "d3 + 0.2"]
    robot = ppp_pin.load_robot()
    assert (robot.q_lower[1], robot.q_upper[1]) == (-c3, c2)  # d2 in [-c3, c2]


def test_dh_table_reads_the_card(tmp_path, monkeypatch):
    from ppp_pin.robot import data_dir

    text = (data_dir() / "ppp.toml").read_text()
    assert text.count("d = 0.4\n") == 1
    (tmp_path / "ppp.toml").write_text(text.replace("d = 0.4\n", "d = 0.5\n"))
    monkeypatch.setattr(kinematics, "data_dir", lambda: tmp_path)
    table = kinematics.dh_table()
    assert table[0].d == 0.5
    np.testing.assert_allclose(kinematics.dh_chain(np.zeros(3))["B_T_E"][2, 3], 0.2502 + 0.1)
    revolute = tmp_path / "revolute"
    revolute.mkdir()
    (revolute / "ppp.toml").write_text(text.replace('type = "prismatic"', 'type = "revolute"', 1))
    monkeypatch.setattr(kinematics, "data_dir", lambda: revolute)
    with pytest.raises(ppp_pin.errors.URDFError, match=r"prismatic joints, got \['d1'\]"):
        kinematics.dh_table()



def test_dh_chain_pinocchio_and_yourdfpy_agree_at_random_q(ppp):
    rng = np.random.default_rng(20240101)
    urdf = yourdfpy.URDF.load(str(PPP_URDF), load_meshes=False, load_collision_meshes=False)
    for _ in range(50):
        q = random_ppp_q(rng)
        reference = dh_reference(q)
        chain = kinematics.dh_chain(q)
        frames = kinematics.frame_transforms(ppp, q)
        urdf.update_cfg(q)
        for key, link in kinematics.PPP_DH_FRAMES.items():
            from_yourdfpy = urdf.get_transform(link, urdf.base_link)
            np.testing.assert_allclose(chain[key], reference[key], atol=1e-12, err_msg=key)
            np.testing.assert_allclose(frames[key], reference[key], atol=1e-12, err_msg=key)
            np.testing.assert_allclose(from_yourdfpy, reference[key], atol=1e-12, err_msg=key)
        np.testing.assert_allclose(kinematics.forward(ppp, q), reference["B_T_E"], atol=1e-12)


def test_report_transforms_B_T_1_B_T_2_B_T_E_are_right(ppp):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = random_ppp_q(rng)
        printed, frames = report_transforms(q), kinematics.frame_transforms(ppp, q)
        for key in ("B_T_1", "B_T_2", "B_T_E"):
            np.testing.assert_allclose(frames[key], printed[key], atol=1e-12, err_msg=key)


def test_report_B_T_0_is_misprinted(ppp):
    """Erratum §1.3: the printed B_T_0 is B_T_1; row B-0 of Table 1 gives a constant frame."""
    q = np.array([0.1, -0.05, 0.07])
    B_T_0 = kinematics.frame_transforms(ppp, q)["B_T_0"]
    expected = np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0.4], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(B_T_0, expected, atol=1e-12)
    assert np.abs(report_transforms(q)["B_T_0"] - B_T_0).max() > 0.2


def test_q_zero_is_the_report_home_position(ppp):
    np.testing.assert_allclose(kinematics.forward(ppp, np.zeros(3))[:3, 3], [0.2, 0.2, 0.2502])


# --- inverse kinematics --------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    st.tuples(
        st.floats(-0.2, 0.2),
        st.floats(-0.2502, 0.1498),
        st.floats(-0.2, 0.2),
    )
)
def test_closed_form_ik_inverts_fk_over_the_joint_box(ppp, q_tuple):
    robot = ppp
    q = np.array(q_tuple)
    T = kinematics.forward(robot, q)
    np.testing.assert_allclose(kinematics.inverse(robot, T[:3, 3]), q, atol=1e-12)
    np.testing.assert_allclose(kinematics.inverse(robot, T), q, atol=1e-12)
    # the closed form, corrected (erratum §1.4): d1 = x − 0.2, d2 = z − 0.2502, d3 = y − 0.2
    x, y, z = T[:3, 3]
    np.testing.assert_allclose([x - 0.2, z - 0.2502, y - 0.2], q, atol=1e-12)


def test_report_ik_vector_has_d2_and_d3_swapped(ppp):
    """Erratum §1.4: (x − 0.2, y − 0.2, z − 0.2502) read as (d1, d2, d3) misses the target."""
    target = np.array([0.3, 0.1, 0.3])
    x, y, z = target
    printed = np.array([x - 0.2, y - 0.2, z - 0.2502])
    assert np.linalg.norm(kinematics.forward(ppp, printed)[:3, 3] - target) > 0.1
    np.testing.assert_allclose(
        kinematics.forward(ppp, kinematics.inverse(ppp, target))[:3, 3], target, atol=1e-12
    )


def test_ik_outside_the_joint_limits_raises(ppp):
    with pytest.raises(ReachabilityError, match=r"d1 = 0\.3"):
        kinematics.inverse(ppp, [0.5, 0.2, 0.2502])  # d1 = 0.3 > 0.2
    with pytest.raises(ReachabilityError, match="d2"):
        kinematics.inverse(ppp, [0.2, 0.2, 0.45])  # d2 = 0.1998 > 0.1498


def test_ik_wrong_orientation_raises(ppp):
    pose = np.eye(4)
    pose[:3, 3] = [0.2, 0.2, 0.2502]
    with pytest.raises(ReachabilityError, match="orientation"):
        kinematics.inverse(ppp, pose)


def test_dls_ik_on_ur5_reaches_pose_and_position_targets(ur5):
    rng = np.random.default_rng(7)
    for _ in range(15):
        q_true = rng.uniform(-np.pi, np.pi, 6)
        T = kinematics.forward(ur5, q_true)
        q0 = q_true + rng.normal(scale=0.3, size=6)
        q_pose = kinematics.inverse_numeric(ur5, T, q0=q0)
        T_reached = kinematics.forward(ur5, q_pose)
        np.testing.assert_allclose(T_reached[:3, 3], T[:3, 3], atol=1e-8)
        assert np.linalg.norm(rotation_error(T_reached[:3, :3], T[:3, :3])) < 1e-8
        q_position = kinematics.inverse(ur5, T[:3, 3], q0=q0)  # generic robot: numeric path
        np.testing.assert_allclose(kinematics.forward(ur5, q_position)[:3, 3], T[:3, 3], atol=1e-8)
        assert np.all(q_pose >= ur5.q_lower) and np.all(q_pose <= ur5.q_upper)


def test_dls_ik_unreachable_target_raises(ur5):
    with pytest.raises(ReachabilityError, match="remaining error"):
        kinematics.inverse_numeric(ur5, [3.0, 0.0, 0.0], max_iterations=200)


# --- Jacobians -------------------------------------------------------------------------------


def jacobian_by_differences(robot: ppp_pin.Robot, q: np.ndarray) -> np.ndarray:
    """Columns [Δp; Δθ]/(2h) from central differences of forward()."""
    J = np.zeros((6, robot.nv))
    for i in range(robot.nv):
        step = np.zeros(robot.nv)
        step[i] = H
        T_plus, T_minus = kinematics.forward(robot, q + step), kinematics.forward(robot, q - step)
        J[:3, i] = (T_plus[:3, 3] - T_minus[:3, 3]) / (2 * H)
        J[3:, i] = rotation_error(T_plus[:3, :3], T_minus[:3, :3]) / (2 * H)
    return J


@pytest.mark.parametrize("name", ["ppp", "ur5"])
def test_geometric_jacobian_matches_finite_differences(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = random_ppp_q(rng) if name == "ppp" else random_ur5_state(rng)[0]
        J = kinematics.geometric_jacobian(robot, q)
        assert J.shape == (6, robot.nv)
        np.testing.assert_allclose(J, jacobian_by_differences(robot, q), atol=1e-7)


def test_ppp_jacobian_is_the_constant_permutation(ppp):
    """ẋ = ḋ1, ẏ = ḋ3, ż = ḋ2 (from B_T_E), no angular motion."""
    expected = np.zeros((6, 3))
    expected[0, 0] = expected[1, 2] = expected[2, 1] = 1.0
    q = np.array([0.05, -0.1, 0.15])
    np.testing.assert_allclose(kinematics.geometric_jacobian(ppp, q), expected, atol=1e-12)
    np.testing.assert_allclose(kinematics.analytical_jacobian(ppp, q), expected, atol=1e-12)


def test_jacobian_dot_matches_finite_differences_along_dq(ur5):
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, dq = random_ur5_state(rng)
        expected = (
            kinematics.geometric_jacobian(ur5, q + H * dq)
            - kinematics.geometric_jacobian(ur5, q - H * dq)
        ) / (2 * H)
        np.testing.assert_allclose(kinematics.jacobian_dot(ur5, q, dq), expected, atol=1e-7)
        np.testing.assert_allclose(
            kinematics.jacobian_dot_times_dq(ur5, q, dq), expected @ dq, atol=1e-7
        )


def wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("branch", [1, -1])
def test_analytical_jacobian_matches_differences_of_zyz_angles(ur5, branch):
    rng = np.random.default_rng(13)
    checked = 0
    while checked < 10:
        q, direction = random_ur5_state(rng)
        R = kinematics.forward(ur5, q)[:3, :3]
        if np.hypot(R[0, 2], R[1, 2]) < 0.2:  # stay away from the ZYZ singularity
            continue
        angles_plus = kinematics.euler_zyz(
            kinematics.forward(ur5, q + H * direction)[:3, :3], branch
        )
        angles_minus = kinematics.euler_zyz(
            kinematics.forward(ur5, q - H * direction)[:3, :3], branch
        )
        rates = wrap(angles_plus - angles_minus) / (2 * H)
        J_A = kinematics.analytical_jacobian(ur5, q, branch=branch)
        np.testing.assert_allclose(J_A[3:] @ direction, rates, atol=1e-6)
        np.testing.assert_allclose(J_A[:3], kinematics.geometric_jacobian(ur5, q)[:3], atol=1e-12)
        J_A_plus = kinematics.analytical_jacobian(ur5, q + H * direction, branch=branch)
        J_A_minus = kinematics.analytical_jacobian(ur5, q - H * direction, branch=branch)
        np.testing.assert_allclose(
            kinematics.analytical_jacobian_dot_times_dq(ur5, q, direction, branch=branch),
            (J_A_plus - J_A_minus) @ direction / (2 * H),
            atol=1e-6,
        )
        checked += 1


# --- ZYZ Euler angles -------------------------------------------------------------------------


def zyz_reference(angles: np.ndarray) -> np.ndarray:
    phi, theta, psi = angles
    return Rz(phi) @ Ry(theta) @ Rz(psi)


def test_euler_zyz_both_branches_rebuild_random_rotations():
    rng = np.random.default_rng(14)
    for _ in range(200):
        quaternion = rng.normal(size=4)
        R = pin.Quaternion(*(quaternion / np.linalg.norm(quaternion))).toRotationMatrix()
        upper = kinematics.euler_zyz(R, branch=1)
        lower = kinematics.euler_zyz(R, branch=-1)
        assert 0.0 <= upper[1] <= np.pi
        assert -np.pi <= lower[1] <= 0.0
        np.testing.assert_allclose(zyz_reference(upper), R, atol=1e-12)
        np.testing.assert_allclose(zyz_reference(lower), R, atol=1e-12)
        np.testing.assert_allclose(kinematics.rotation_zyz(upper), R, atol=1e-12)


def test_euler_zyz_of_the_end_effector_both_branches(ppp):
    """Report §1.4 prints (−π/2, −π/2, −π/2): the θ < 0 branch; θ > 0 gives (π/2, π/2, π/2)."""
    R_E = kinematics.forward(ppp, np.zeros(3))[:3, :3]
    np.testing.assert_allclose(R_E, [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-12)
    report = np.full(3, -np.pi / 2)
    other = report * -1  # (φ + π, −θ, ψ + π)
    np.testing.assert_allclose(zyz_reference(report), R_E, atol=1e-12)
    np.testing.assert_allclose(zyz_reference(other), R_E, atol=1e-12)
    np.testing.assert_allclose(kinematics.euler_zyz(R_E), other, atol=1e-12)
    np.testing.assert_allclose(kinematics.euler_zyz(R_E, branch=-1), report, atol=1e-12)


@pytest.mark.parametrize("theta", [0.0, np.pi])
def test_euler_zyz_singular_case_rebuilds_and_sets_phi_zero(theta):
    rng = np.random.default_rng(15)
    for _ in range(20):
        phi, psi = rng.uniform(-np.pi, np.pi, 2)
        R = Rz(phi) @ Ry(theta) @ Rz(psi)
        angles = kinematics.euler_zyz(R)
        assert angles[0] == 0.0
        assert angles[1] == pytest.approx(theta, abs=1e-12)
        np.testing.assert_allclose(zyz_reference(angles), R, atol=1e-12)
