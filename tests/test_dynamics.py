"""Report sections 2-5: energies, the Lagrangian and RNE models, the operational space.

References are independent of the code under test: the report's own data (ρ = 8000 kg/m³,
its volumes and centres of mass, g = 9.81 m/s²), Pinocchio's algorithms cross-checked against
each other, finite differences, a hand-written RNE recursion, and the Euler-Lagrange
equations differentiated by sympy.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import ppp_pin
from ppp_pin import dynamics, kinematics, symbolic
from ppp_pin.robot import example_robot_data_dir

PPP_URDF = Path(__file__).resolve().parent.parent / "urdf" / "ppp.urdf"
LOWER = np.array([-0.2, -0.2502, -0.2])
UPPER = np.array([0.2, 0.1498, 0.2])
H = 1e-6

# The report's data (§2.1): ρ = 8000 kg/m³ times the volumes, g = 9.81 m/s².
RHO, VOLUMES, G = 8000.0, np.array([0.36e-3, 0.36e-3, 0.25e-3]), 9.81
M1, M2, M3 = RHO * VOLUMES  # 2.88, 2.88, 2.0 kg


def report_com_positions(q: np.ndarray) -> list[np.ndarray]:
    """p_l1, p_l2, p_l3 of report §2.1 (without the homogeneous 1)."""
    d1, d2, d3 = q
    return [
        np.array([d1, 0.0, 0.4]),
        np.array([d1 + 0.2, 0.0, d2 + 0.4]),
        np.array([d1 + 0.2, d3, d2 + 0.2502]),
    ]


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def ur5() -> ppp_pin.Robot:
    path = example_robot_data_dir() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    return ppp_pin.load_robot(path, ee_frame="tool0")


@pytest.fixture(scope="module")
def model() -> symbolic.SymbolicModel:
    return symbolic.derive()


def random_ppp_state(rng: np.random.Generator):
    return rng.uniform(LOWER, UPPER), rng.normal(size=3), rng.normal(size=3)


def random_ur5_state(rng: np.random.Generator):
    return rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6), rng.normal(size=6)


def evaluate(model: symbolic.SymbolicModel, expr, q, dq=None, ddq=None) -> np.ndarray:
    values = dict(zip(model.q, q))
    if dq is not None:
        values.update(zip(model.dq, dq))
    if ddq is not None:
        values.update(zip(model.ddq, ddq))
    return np.array(sp.Matrix(expr).subs(values).evalf(), dtype=float)


# --- symbolic Lagrangian vs Pinocchio --------------------------------------------------------


def test_symbolic_lagrangian_matches_crba_rnea_at_random_states(ppp, model):
    rng = np.random.default_rng(21)
    for _ in range(25):
        q, dq, ddq = random_ppp_state(rng)
        np.testing.assert_allclose(
            evaluate(model, model.B, q), dynamics.mass_matrix(ppp, q), atol=1e-12
        )
        np.testing.assert_allclose(
            evaluate(model, model.C, q, dq), dynamics.coriolis_matrix(ppp, q, dq), atol=1e-12
        )
        np.testing.assert_allclose(
            evaluate(model, model.g, q).ravel(), dynamics.gravity(ppp, q), atol=1e-12
        )
        np.testing.assert_allclose(
            evaluate(model, model.tau, q, dq, ddq).ravel(),
            pin.rnea(ppp.model, ppp.data, q, dq, ddq),
            atol=1e-12,
        )


def test_symbolic_model_is_the_report_model_from_the_report_data(model):
    """§2-§3: B = diag(m1+m2+m3, m2+m3, m3), C = 0, g = (0, g(m2+m3), 0), exact rationals."""
    to_rational = sp.Rational
    m1, m2, m3 = (to_rational(repr(round(float(m), 12))) for m in (M1, M2, M3))
    g = to_rational("9.81")
    assert sp.diag(m1 + m2 + m3, m2 + m3, m3) == model.B
    assert sp.zeros(3, 3) == model.C
    assert model.g == sp.Matrix([0, g * (m2 + m3), 0])
    assert symbolic.to_text(model.B[0, 0]) == "7.76"
    assert [symbolic.to_text(t) for t in model.tau] == [
        "7.76 d̈1",
        "4.88 d̈2 + 47.8728",
        "2 d̈3",
    ]
    assert symbolic.to_text(model.T) == "3.88 ḋ1² + 2.44 ḋ2² + ḋ3²"


def test_symbolic_transforms_and_ik_match_the_dh_chain(model):
    rng = np.random.default_rng(22)
    for _ in range(10):
        q = rng.uniform(LOWER, UPPER)
        chain = kinematics.dh_chain(q)
        for key, T in model.transforms.items():
            np.testing.assert_allclose(evaluate(model, T, q), chain[key], atol=1e-12)
        x, y, z = chain["B_T_E"][:3, 3]
        values = {sym: val for sym, val in zip(sp.symbols("x y z", real=True), (x, y, z))}
        ik = [float(model.inverse_kinematics[f"d{i + 1}"].subs(values)) for i in range(3)]
        np.testing.assert_allclose(ik, q, atol=1e-12)


def test_partial_jacobians_and_report_labels(ppp, model):
    """Erratum §2.1: the matrices printed as J_3 and J_2 are J_P2 and J_P3."""
    q = np.array([0.05, -0.1, 0.12])
    for index in range(3):  # J_Pi by central differences of the report's p_li
        expected = np.column_stack(
            [
                (report_com_positions(q + H * e)[index] - report_com_positions(q - H * e)[index])
                / (2 * H)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(evaluate(model, model.J_P[index], q), expected, atol=1e-9)
        np.testing.assert_allclose(evaluate(model, model.J_O[index], q), np.zeros((3, 3)))
    printed_J3 = np.array([[1, 0, 0], [0, 0, 0], [0, 1, 0]])
    printed_J2 = np.array([[1, 0, 0], [0, 0, 1], [0, 1, 0]])
    np.testing.assert_array_equal(evaluate(model, model.J_P[1], q), printed_J3)
    np.testing.assert_array_equal(evaluate(model, model.J_P[2], q), printed_J2)
    # With the labels as printed, B_33 would be m2 = 2.88 instead of the report's 2.0.
    B_as_labelled = sum(
        m * J.T @ J
        for m, J in zip((M1, M2, M3), (evaluate(model, model.J_P[0], q), printed_J2, printed_J3))
    )
    assert B_as_labelled[2, 2] == pytest.approx(M2)
    assert dynamics.mass_matrix(ppp, q)[2, 2] == pytest.approx(M3)


def test_report_com_positions_match_pinocchio(ppp):
    rng = np.random.default_rng(23)
    for _ in range(10):
        q = rng.uniform(LOWER, UPPER)
        pin.forwardKinematics(ppp.model, ppp.data, q)
        for joint, expected in zip((1, 2, 3), report_com_positions(q)):
            com = ppp.data.oMi[joint].act(ppp.model.inertias[joint].lever)
            np.testing.assert_allclose(com, expected, atol=1e-12)


# --- energies (report §2) --------------------------------------------------------------------


def test_energies_match_the_report_formulas(ppp, model):
    """T = 3.88 ḋ1² + 2.44 ḋ2² + ḋ3², U = 47.8728 d2 + 27.511164 from the report's data."""
    rng = np.random.default_rng(24)
    for _ in range(20):
        q, dq, _ = random_ppp_state(rng)
        d1, d2, d3 = dq
        T_expected = 0.5 * ((M1 + M2 + M3) * d1**2 + (M2 + M3) * d2**2 + M3 * d3**2)
        U_expected = sum(m * G * p[2] for m, p in zip((M1, M2, M3), report_com_positions(q)))
        assert dynamics.kinetic_energy(ppp, q, dq) == pytest.approx(T_expected, rel=1e-12)
        assert dynamics.potential_energy(ppp, q) == pytest.approx(U_expected, rel=1e-12)
        values = {**dict(zip(model.q, q)), **dict(zip(model.dq, dq))}
        assert float(model.T.subs(values)) == pytest.approx(T_expected, rel=1e-12)
        assert float(model.U.subs(values)) == pytest.approx(U_expected, rel=1e-12)
    slope, constant = G * (M2 + M3), G * (0.4 * M1 + 0.4 * M2 + 0.2502 * M3)
    assert slope == pytest.approx(47.8728, abs=1e-10)
    assert constant == pytest.approx(27.511164, abs=1e-10)
    assert abs(slope - 47.873) < 5e-4  # the report's 47.873 is a 3-decimal rounding
    assert round(constant, 4) == 27.5112  # ...but its 27.5113 is not a 4-decimal rounding


def test_homogeneous_g0_would_offset_U_by_the_total_mass(ppp):
    """Erratum §2.2: g0 = (0, 0, −9.81, 1) against homogeneous p_li adds −Σm to U."""
    q = np.array([0.1, -0.03, 0.05])
    g0_homogeneous = np.array([0, 0, -G, 1.0])
    U_printed = sum(
        -m * g0_homogeneous @ np.append(p, 1.0)
        for m, p in zip((M1, M2, M3), report_com_positions(q))
    )
    U = dynamics.potential_energy(ppp, q)
    assert U_printed == pytest.approx(U - (M1 + M2 + M3), abs=1e-12)
    assert U_printed != pytest.approx(U, abs=1.0)


# --- Christoffel symbols (report §3.1) -------------------------------------------------------


def planar_2r_inertia(q: sp.Matrix) -> sp.Matrix:
    """B(q) of a planar 2R arm, b11 = a + 2b cos q2, b12 = c + b cos q2, b22 = c."""
    a, b, c = sp.Integer(3), sp.Integer(1), sp.Rational(1, 2)
    return sp.Matrix([[a + 2 * b * sp.cos(q[1]), c + b * sp.cos(q[1])], [c + b * sp.cos(q[1]), c]])


def euler_lagrange_torque(B: sp.Matrix, q, dq, ddq) -> sp.Matrix:
    """d/dt ∂L/∂q̇ − ∂L/∂q for L = ½ q̇ᵀ B q̇, differentiated directly."""
    L = (dq.T @ B @ dq)[0, 0] / 2
    out = []
    for i in range(len(q)):
        dL_ddq = sp.diff(L, dq[i])
        d_dt = sum(
            sp.diff(dL_ddq, q[k]) * dq[k] + sp.diff(dL_ddq, dq[k]) * ddq[k] for k in range(len(q))
        )
        out.append(d_dt - sp.diff(L, q[i]))
    return sp.Matrix(out)


def test_christoffel_coriolis_equals_euler_lagrange_and_the_printed_sign_does_not():
    q = sp.Matrix(sp.symbols("q1 q2", real=True))
    dq = sp.Matrix(sp.symbols("dq1 dq2", real=True))
    ddq = sp.Matrix(sp.symbols("ddq1 ddq2", real=True))
    B = planar_2r_inertia(q)
    C = symbolic.coriolis_from_christoffel(symbolic.christoffel_symbols(B, list(q)), list(dq))
    tau_expected = euler_lagrange_torque(B, q, dq, ddq)
    assert sp.simplify(B @ ddq + C @ dq - tau_expected) == sp.zeros(2, 1)
    B_dot = sum((sp.diff(B, q[k]) * dq[k] for k in range(2)), sp.zeros(2, 2))
    N = B_dot - 2 * C
    assert sp.simplify(N + N.T) == sp.zeros(2, 2)
    # The report's §3.1 formula with "+ ∂b_jk/∂q_i":
    printed = sp.Matrix(
        2,
        2,
        lambda i, j: sum(
            sp.Rational(1, 2)
            * (sp.diff(B[i, j], q[k]) + sp.diff(B[i, k], q[j]) + sp.diff(B[j, k], q[i]))
            * dq[k]
            for k in range(2)
        ),
    )
    assert sp.simplify(B @ ddq + printed @ dq - tau_expected) != sp.zeros(2, 1)


def test_report_gravity_term_sums_over_the_free_index(ppp):
    """Erratum §3.1: "− Σ_i m_li g0ᵀ ∂p_li/∂q_i" is one number for every τ_i (28.2528 here)."""
    q = np.zeros(3)
    g0 = np.array([0, 0, -G])
    J_P = [
        np.column_stack(
            [
                (report_com_positions(q + H * e)[i] - report_com_positions(q - H * e)[i]) / (2 * H)
                for e in np.eye(3)
            ]
        )
        for i in range(3)
    ]
    masses = (M1, M2, M3)
    printed = -sum(masses[i] * g0 @ J_P[i][:, i] for i in range(3))
    corrected = [-sum(masses[j] * g0 @ J_P[j][:, i] for j in range(3)) for i in range(3)]
    np.testing.assert_allclose(corrected, dynamics.gravity(ppp, q), atol=1e-8)
    assert printed == pytest.approx(G * M2, abs=1e-8)
    assert not np.allclose(np.full(3, printed), dynamics.gravity(ppp, q))


# --- generic properties: B SPD, Ḃ − 2C skew, RNE --------------------------------------------


@pytest.mark.parametrize("name", ["ppp", "ur5"])
def test_mass_matrix_is_symmetric_positive_definite(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(25)
    for _ in range(20):
        q = random_ppp_state(rng)[0] if name == "ppp" else random_ur5_state(rng)[0]
        B = dynamics.mass_matrix(robot, q)
        np.testing.assert_array_equal(B, B.T)
        assert np.linalg.eigvalsh(B).min() > 1e-6


def test_mass_matrix_depends_on_q_for_ur5(ur5):
    q = np.zeros(6)
    q2 = q.copy()
    q2[2] = 1.0
    assert np.abs(dynamics.mass_matrix(ur5, q) - dynamics.mass_matrix(ur5, q2)).max() > 1e-2


def test_B_dot_minus_2C_is_skew_symmetric_on_ur5(ur5):
    rng = np.random.default_rng(26)
    for _ in range(10):
        q, dq, _ = random_ur5_state(rng)
        B_dot = (dynamics.mass_matrix(ur5, q + H * dq) - dynamics.mass_matrix(ur5, q - H * dq)) / (
            2 * H
        )
        N = B_dot - 2 * dynamics.coriolis_matrix(ur5, q, dq)
        assert np.abs(N).max() > 1e-3  # not trivially zero
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7)


@pytest.mark.parametrize("name", ["ppp", "ur5"])
def test_rne_model_equals_crba_coriolis_gravity(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(27)
    for _ in range(10):
        q, dq, ddq = random_ppp_state(rng) if name == "ppp" else random_ur5_state(rng)
        rne = dynamics.rne_model(robot, q, dq)
        np.testing.assert_allclose(rne.B, dynamics.mass_matrix(robot, q), atol=1e-10)
        np.testing.assert_allclose(
            rne.C_dq, dynamics.coriolis_matrix(robot, q, dq) @ dq, atol=1e-10
        )
        np.testing.assert_allclose(rne.g, dynamics.gravity(robot, q), atol=1e-10)
        np.testing.assert_allclose(
            dynamics.inverse_dynamics(robot, q, dq, ddq),
            rne.B @ ddq + rne.C_dq + rne.g,
            atol=1e-10,
        )
        np.testing.assert_allclose(
            dynamics.forward_dynamics(robot, q, dq, dynamics.inverse_dynamics(robot, q, dq, ddq)),
            ddq,
            atol=1e-8,
        )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.cross(a, b)


def report_rne(q, ddq, moment_term: str):
    """Report §4.1's recursion for the PPP (ω = 0), in the DH frames; returns τ and f_i, μ_i.

    ``moment_term`` is "corrected" (R f_{i+1} × r_{i,ci}) or "printed" (R μ_{i+1} × r_{i,ci}).
    μ_i is the moment about the origin of frame i−1, expressed in frame i (Siciliano).
    """
    table = kinematics.dh_table()[1:]
    A = [kinematics.dh_transform(r.theta, r.alpha, r.a, r.d + q[r.joint]) for r in table]
    frames = kinematics.dh_chain(q)
    R_base = [frames["B_T_1"][:3, :3], frames["B_T_2"][:3, :3], frames["B_T_E"][:3, :3]]
    o_base = [frames["B_T_1"][:3, 3], frames["B_T_2"][:3, 3], frames["B_T_E"][:3, 3]]
    r_prev = [A[i][:3, :3].T @ A[i][:3, 3] for i in range(3)]  # r^i_{i-1,i}
    r_com = [R_base[i].T @ (p - o_base[i]) for i, p in enumerate(report_com_positions(q))]
    z0 = np.array([0.0, 0.0, 1.0])
    acc = np.array([0.0, -G, 0.0])  # report: p̈_0 = (0, −9.81, 0) in frame 0
    accelerations = []
    for i in range(3):
        acc = A[i][:3, :3].T @ (acc + ddq[i] * z0)
        accelerations.append(acc)
    masses = (M1, M2, M3)
    f_next, mu_next, R_next = np.zeros(3), np.zeros(3), np.eye(3)
    forces, moments, tau = [None] * 3, [None] * 3, np.zeros(3)
    for i in (2, 1, 0):
        f = R_next @ f_next + masses[i] * accelerations[i]
        carried = R_next @ (f_next if moment_term == "corrected" else mu_next)
        mu = -cross(f, r_prev[i] + r_com[i]) + R_next @ mu_next + cross(carried, r_com[i])
        tau[i] = f @ (A[i][:3, :3].T @ z0)
        forces[i], moments[i] = f, mu
        f_next, mu_next, R_next = f, mu, A[i][:3, :3]
    return tau, forces, moments, r_prev


def test_report_rne_recursion_forces_and_moments(ppp):
    """§4.1: forward equations and p̈_0 = (0, −9.81, 0) are right; the printed moment term
    "R μ × r" is wrong (erratum), "R f × r" matches Pinocchio's joint wrenches."""
    rng = np.random.default_rng(28)
    for _ in range(10):
        q, _, ddq = random_ppp_state(rng)
        pin.rnea(ppp.model, ppp.data, q, np.zeros(3), ddq)
        tau, forces, moments, r_prev = report_rne(q, ddq, "corrected")
        np.testing.assert_allclose(tau, pin.rnea(ppp.model, ppp.data, q, np.zeros(3), ddq))
        _, _, printed_moments, _ = report_rne(q, ddq, "printed")
        for i in range(3):
            wrench = ppp.data.f[i + 1]  # joint i+1 frame = DH frame i+1
            np.testing.assert_allclose(forces[i], wrench.linear, atol=1e-10)
            about_previous_origin = wrench.angular + cross(r_prev[i], wrench.linear)
            np.testing.assert_allclose(moments[i], about_previous_origin, atol=1e-10)
        assert np.abs(printed_moments[0] - moments[0]).max() > 1e-3


# --- rotational inertias do not enter the PPP's dynamics ---------------------------------------


def write_modified_copy(tmp_path: Path, change: str) -> Path:
    tree = ET.parse(PPP_URDF)
    for inertial in tree.getroot().iter("inertial"):
        if change == "inertia":
            inertial.find("inertia").attrib.update(
                ixx="0.7", iyy="1.3", izz="0.9", ixy="0.05", ixz="-0.02", iyz="0.01"
            )
        else:
            mass = inertial.find("mass")
            mass.set("value", str(2 * float(mass.get("value"))))
    path = tmp_path / f"ppp_{change}.urdf"
    tree.write(path)
    return path


def test_rotational_inertias_do_not_enter_the_ppp_dynamics(ppp, tmp_path):
    other = ppp_pin.load_robot(write_modified_copy(tmp_path, "inertia"))
    assert not np.allclose(other.model.inertias[1].inertia, ppp.model.inertias[1].inertia)
    heavier = ppp_pin.load_robot(write_modified_copy(tmp_path, "mass"))
    rng = np.random.default_rng(29)
    for _ in range(10):
        q, dq, ddq = random_ppp_state(rng)
        np.testing.assert_allclose(dynamics.mass_matrix(other, q), dynamics.mass_matrix(ppp, q))
        np.testing.assert_allclose(
            dynamics.coriolis_matrix(other, q, dq), dynamics.coriolis_matrix(ppp, q, dq)
        )
        np.testing.assert_allclose(dynamics.gravity(other, q), dynamics.gravity(ppp, q))
        np.testing.assert_allclose(
            dynamics.inverse_dynamics(other, q, dq, ddq),
            dynamics.inverse_dynamics(ppp, q, dq, ddq),
        )
        # the comparison can fail: masses do enter
        assert not np.allclose(dynamics.mass_matrix(heavier, q), dynamics.mass_matrix(ppp, q))
    derived = symbolic.derive(other.urdf)
    assert all(sp.zeros(3, 3) == J_O for J_O in derived.J_O)  # no joint rotates
    assert derived.B_rotational == sp.zeros(3, 3)
    assert derived.B == symbolic.derive().B


# --- operational space (report §5) ---------------------------------------------------------


def test_operational_space_of_the_ppp_is_the_report_model(ppp, model):
    """B_A = diag(m1+m2+m3, m3, m2+m3), C_A ẋ = 0, g_A = (0, 0, g(m2+m3))."""
    B_A = np.diag([M1 + M2 + M3, M3, M2 + M3])
    g_A = np.array([0.0, 0.0, G * (M2 + M3)])
    rng = np.random.default_rng(30)
    for _ in range(10):
        q, dq, _ = random_ppp_state(rng)
        ops = dynamics.operational_space(ppp, q, dq)
        np.testing.assert_allclose(ops.B_A, B_A, atol=1e-10)
        np.testing.assert_allclose(ops.C_A_xdot, 0.0, atol=1e-12)
        np.testing.assert_allclose(ops.g_A, g_A, atol=1e-10)
        ddx, u_e = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(ops.u(ddx, u_e), B_A @ ddx + g_A + u_e, atol=1e-10)
        values = {**dict(zip(model.ddx, ddx)), **dict(zip(model.u_e, u_e))}
        u_symbolic = np.array(model.u.subs(values).evalf(), dtype=float).ravel()
        np.testing.assert_allclose(u_symbolic, B_A @ ddx + g_A + u_e, atol=1e-12)
    np.testing.assert_allclose(evaluate(model, model.B_A, np.zeros(3)), B_A, atol=1e-12)
    np.testing.assert_allclose(evaluate(model, model.g_A, np.zeros(3)).ravel(), g_A, atol=1e-12)


def well_conditioned_ur5_states(robot, rng, count):
    """Random UR5 states whose pose-task J_A is far from singular (cond < 50)."""
    found = 0
    while found < count:
        q, dq, ddq = random_ur5_state(rng)
        if np.linalg.cond(kinematics.analytical_jacobian(robot, q)) < 50:
            found += 1
            yield q, dq, ddq


def test_operational_space_identities_on_ur5(ur5):
    """Pose task, square J_A: B_A = J_A⁻ᵀ B J_A⁻¹ and u = J_A⁻ᵀ (B q̈ + C q̇ + g) with
    ẍ = J_A q̈ + J̇_A q̇; the report's C_A ẋ without its minus sign fails."""
    rng = np.random.default_rng(31)
    for q, dq, ddq in well_conditioned_ur5_states(ur5, rng, 8):
        ops = dynamics.operational_space(ur5, q, dq, task="pose")
        assert not ops.damped
        J_A = kinematics.analytical_jacobian(ur5, q)
        J_A_inv = np.linalg.inv(J_A)
        B = dynamics.mass_matrix(ur5, q)
        np.testing.assert_allclose(ops.B_A, J_A_inv.T @ B @ J_A_inv, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(
            ops.g_A, J_A_inv.T @ dynamics.gravity(ur5, q), rtol=1e-6, atol=1e-8
        )
        ddx = J_A @ ddq + kinematics.analytical_jacobian_dot_times_dq(ur5, q, dq)
        u_joint = J_A_inv.T @ dynamics.inverse_dynamics(ur5, q, dq, ddq)
        np.testing.assert_allclose(ops.u(ddx), u_joint, rtol=1e-6, atol=1e-6)
        C_dq = dynamics.coriolis_matrix(ur5, q, dq) @ dq
        dJ_dq = kinematics.analytical_jacobian_dot_times_dq(ur5, q, dq)
        C_A_printed = ops.B_A @ J_A @ np.linalg.solve(B, C_dq) + ops.B_A @ dJ_dq
        u_printed = ops.B_A @ ddx + C_A_printed + ops.g_A
        assert np.abs(u_printed - u_joint).max() > 1e-3
