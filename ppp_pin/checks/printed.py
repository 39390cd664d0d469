"""The report's printed numbers and errata, beside the values ppp-pin computes.

Used when the robot is the report's PPP by its model (:func:`applies`), whatever its name or
path. Each check compares a printed value (transcribed from the report) with the value
computed here, over seeded random states where the printed value depends on the state; a
value the report prints wrongly is an ``"erratum"`` (documented in ``docs/errata.md``), its
computed value confirmed by an independent reference named in ``evidence``. The formulas the
PPP cannot test (its B is constant) are evaluated on a UR5.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import lru_cache
from typing import Any

import numpy as np

from ppp_pin import dynamics, kinematics
from ppp_pin.checks.check import Check, make_check
from ppp_pin.robot import Robot, load_robot

__all__ = ["SUBSECTIONS", "applies", "model_checks"]

_SEED = 20240601
_STATES = 25

#: The report's subsection that prints each experiment section's figures and claims: the ids
#: of the run checks in the report's voice (``"6.1/joint_pd_gravity"``).
SUBSECTIONS = {6: "6.1", 7: "7.1", 8: "8.2", 9: "9.1", 10: "10.1", 11: "11.1", 12: "12.1",
               13: "13.1", 14: "14.1", 15: "15.1"}  # fmt: skip


@lru_cache(maxsize=1)
def _ppp() -> Robot:
    return load_robot()


def applies(robot: Robot) -> bool:
    """Whether ``robot`` is the report's PPP by its model: the packaged ``urdf/ppp.urdf`` (the
    URDF of the card ``urdf/ppp.toml``), compared joint by joint (type, placement, inertia,
    within 1e-9 in SI units: the card rounds an inertia to 3e-11 kg m²),
    with the same end-effector frame placement, gravity and the frames of the DH chain that
    :func:`~ppp_pin.kinematics.frame_transforms` reads; its name and path do not count."""
    a, b = robot.model, _ppp().model
    if (a.njoints, a.nq) != (b.njoints, b.nq):
        return False
    ee_a, ee_b = a.frames[robot.ee_frame_id], b.frames[_ppp().ee_frame_id]
    pairs = [(ee_a.placement.homogeneous, ee_b.placement.homogeneous),
             (a.gravity.vector, b.gravity.vector)]
    for i in range(1, a.njoints):
        if a.joints[i].shortname() != b.joints[i].shortname():
            return False
        pairs += [(a.jointPlacements[i].homogeneous, b.jointPlacements[i].homogeneous),
                  (a.inertias[i].toDynamicParameters(), b.inertias[i].toDynamicParameters())]
    frames = all(a.existFrame(frame) for frame in kinematics.PPP_DH_FRAMES.values())
    return frames and ee_a.parentJoint == ee_b.parentJoint and all(
        np.allclose(x, y, rtol=0.0, atol=1e-9) for x, y in pairs)  # fmt: skip


def _worst(
    states: Iterable[Any], printed: Callable[[Any], Any], computed: Callable[[Any], Any]
) -> float:
    return max(
        float(np.max(np.abs(np.asarray(printed(s), float) - np.asarray(computed(s), float))))
        for s in states
    )


def _gap(printed: Any, computed: Any) -> float:
    return float(np.max(np.abs(np.asarray(printed, float) - np.asarray(computed, float))))


def _row(id: str, quantity: str, printed: Any, computed: Any, deviation: float,
         tolerance: float, evidence: str, erratum: str | None = None) -> Check:  # fmt: skip
    """:func:`~ppp_pin.checks.make_check` in the section its id starts with."""
    return make_check(id, id.split("/")[0], quantity, printed, computed, deviation, tolerance,
                      evidence, erratum)  # fmt: skip


def _random_q(robot: Robot, rng: np.random.Generator, count: int = _STATES) -> list[np.ndarray]:
    return [rng.uniform(robot.q_lower, robot.q_upper) for _ in range(count)]


# --- the report's printed values, as functions of the state --------------------------------


def _printed_B_T_1(q: np.ndarray) -> np.ndarray:  # §1.3, B_T_0 is printed identical to it
    return np.array([[0, 1, 0, q[0] + 0.2], [-1, 0, 0, 0], [0, 0, 1, 0.4], [0, 0, 0, 1]])


def _printed_B_T_2(q: np.ndarray) -> np.ndarray:
    return np.array([[-1, 0, 0, q[0] + 0.2], [0, 0, 1, 0], [0, 1, 0, q[1] + 0.2502], [0, 0, 0, 1]])


def _printed_B_T_E(q: np.ndarray) -> np.ndarray:
    d1, d2, d3 = q
    return np.array(
        [[-1, 0, 0, d1 + 0.2], [0, 0, 1, d3 + 0.2], [0, 1, 0, d2 + 0.2502], [0, 0, 0, 1]]
    )


_PRINTED_TRANSFORMS = {
    "B_T_0": ("[[0,1,0,d1+0.2],[-1,0,0,0],[0,0,1,0.4]]", _printed_B_T_1, "E2"),
    "B_T_1": ("[[0,1,0,d1+0.2],[-1,0,0,0],[0,0,1,0.4]]", _printed_B_T_1, None),
    "B_T_2": ("[[-1,0,0,d1+0.2],[0,0,1,0],[0,1,0,d2+0.2502]]", _printed_B_T_2, None),
    "B_T_E": ("[[-1,0,0,d1+0.2],[0,0,1,d3+0.2],[0,1,0,d2+0.2502]]", _printed_B_T_E, None),
}


def _kinematics_checks(robot: Robot, rng: np.random.Generator) -> list[Check]:
    states = _random_q(robot, rng)
    pinocchio_frames = [kinematics.frame_transforms(robot, q) for q in states]
    dh_frames = [kinematics.dh_chain(q) for q in states]
    consistency = max(_gap(p[key], d[key]) for p, d in zip(pinocchio_frames, dh_frames)
                      for key in p)  # fmt: skip
    checks = [_row("1.3/pinocchio-vs-dh", "Pinocchio frames = DH chain of Table 1 (all four)",
                   "Table 1", "URDF frames", consistency, 1e-12, "kinematics.frame_transforms "
                   "(Pinocchio) vs kinematics.dh_chain (numpy, from Table 1)")]  # fmt: skip
    for key, (text, printed, erratum) in _PRINTED_TRANSFORMS.items():
        deviation = max(_gap(printed(q), frames[key]) for q, frames in zip(states, dh_frames))
        computed = np.round(kinematics.dh_chain(np.zeros(3))[key][:3], 6)
        checks.append(_row(f"1.3/{key}", f"{key} over {len(states)} random q", text,
                           f"at q = 0: {computed.tolist()}", deviation, 1e-12, "DH chain of "
                           "Table 1 (equal to Pinocchio's frames, check 1.3/pinocchio-vs-dh)",
                           erratum))  # fmt: skip
    # §1.4: the printed inverse kinematics (d1, d2, d3) = (x - 0.2, y - 0.2, z - 0.2502)
    targets = [kinematics.forward(robot, q)[:3, 3] for q in states]
    ik = _worst(targets, lambda p: [p[0] - 0.2, p[1] - 0.2, p[2] - 0.2502],
                lambda p: kinematics.inverse(robot, p))  # fmt: skip
    roundtrip = _worst(targets, lambda p: p,
                       lambda p: kinematics.forward(robot, kinematics.inverse(robot, p))[:3, 3])
    start = kinematics.forward(robot, np.zeros(3))[:3, 3]
    R_E = kinematics.forward(robot, np.zeros(3))[:3, :3]
    angles = kinematics.euler_zyz(R_E, branch=-1)
    rebuild = max(_gap(kinematics.rotation_zyz(kinematics.euler_zyz(R_E, b)), R_E)
                  for b in (1, -1))  # fmt: skip
    return [*checks,
        _row("1.4/ik", "inverse kinematics (d1, d2, d3) of a position (x, y, z)",
             "(x - 0.2, y - 0.2, z - 0.2502)", "(x - 0.2, z - 0.2502, y - 0.2)", ik, 1e-12,
             "kinematics.inverse, confirmed by forward(inverse(x)) = x", "E3"),
        _row("1.4/ik-roundtrip", "forward(inverse(x)) = x", "-", "-", roundtrip, 1e-12,
             "closed-form inverse kinematics against Pinocchio's forward kinematics"),
        _row("9.1/start", "end-effector start position at d = 0 [m] (printed in §9-15)",
             "[0.2; 0.2; 0.2502]", start, _gap(start, [0.2, 0.2, 0.2502]), 1e-12,
             "kinematics.forward (Pinocchio) at q = 0"),
        _row("1.4/zyz", "end-effector ZYZ angles (theta < 0 branch)", "(-pi/2, -pi/2, -pi/2)",
             angles, _gap([-np.pi / 2] * 3, angles), 1e-12, "kinematics.euler_zyz(R_E, "
             "branch=-1); the default branch gives (pi/2, pi/2, pi/2); both rebuild R_E (check "
             "1.4/zyz-rebuild)"),
        _row("1.4/zyz-rebuild", "both ZYZ branches rebuild R_E", "R_E", "R_E", rebuild, 1e-12,
             "rotation_zyz(euler_zyz(R_E, branch)) for branch = +1 and -1"),
    ]  # fmt: skip


def _dynamics_checks(robot: Robot, rng: np.random.Generator) -> list[Check]:
    from ppp_pin import symbolic

    model = symbolic.derive(robot.urdf)
    rho, volumes = 8000.0, np.array([0.36e-3, 0.36e-3, 0.25e-3])
    masses = np.array([robot.model.inertias[i].mass for i in range(1, robot.model.njoints)])
    checks = [
        _row("2.1/masses", "link masses m_i = rho V_i [kg]", "2.88, 2.88, 2", masses,
             _gap(rho * volumes, masses), 1e-12,
             "URDF masses against rho = 8000 kg/m^3 times the report's volumes"),
        _row("2.1/masses-printed", "printed masses [kg]", "2.88, 2.88, 2", masses,
             _gap([2.88, 2.88, 2.0], masses), 1e-12, "URDF masses"),
    ]  # fmt: skip
    printed_J = {  # as printed under each label
        "J_1": np.array([[1, 0, 0], [0, 0, 0], [0, 0, 0]]),
        "J_2": np.array([[1, 0, 0], [0, 0, 1], [0, 1, 0]]),
        "J_3": np.array([[1, 0, 0], [0, 0, 0], [0, 1, 0]]),
    }
    for index, label, erratum in ((0, "J_1", None), (1, "J_2", "E6"), (2, "J_3", "E6")):
        true_J = np.array(model.J_P[index].tolist(), dtype=float)
        checks.append(_row(f"2.1/{label}", f"partial Jacobian {label} of link {index + 1}'s "
                           "centre", printed_J[label].tolist(), true_J,
                           _gap(printed_J[label], true_J), 1e-12, "symbolic.derive: d p_li / dq "
                           "with p_li the report's own centres of mass", erratum))  # fmt: skip
    printed_B = np.diag([7.76, 4.88, 2.0])
    states = _random_q(robot, rng)
    velocities = [rng.uniform(-1, 1, 3) for _ in states]
    zero = np.zeros(3)
    for section in ("2.1", "3.2", "4.2"):
        computed_B = ((lambda q: dynamics.rne_model(robot, q, zero).B) if section == "4.2"
                      else (lambda q: dynamics.mass_matrix(robot, q)))  # fmt: skip
        checks.append(_row(f"{section}/B", "B(q) [kg] over random q", "diag(7.76, 4.88, 2.0)",
                           np.round(computed_B(zero), 10),
                           _worst(states, lambda q: printed_B, computed_B), 1e-9,
                           "RNEA columns tau(q, 0, e_i) - g" if section == "4.2"
                           else "Pinocchio CRBA"))  # fmt: skip
    symbolic_B = np.array(model.B.tolist(), dtype=float)
    U = lambda q: 47.873 * q[1] + 27.5113  # noqa: E731  (the printed potential energy)
    checks += [
        _row("3.2/B-symbolic", "sympy Lagrangian B = Pinocchio CRBA", "-", symbolic_B,
             _worst(states, lambda q: symbolic_B, lambda q: dynamics.mass_matrix(robot, q)),
             1e-9, "symbolic.derive (the chain's sympy Lagrangian from the URDF) vs CRBA"),
        _row("2.1/T", "kinetic energy T [J] over random (q, dq)",
             "3.88 dd1^2 + 2.44 dd2^2 + dd3^2", "pinocchio.computeKineticEnergy",
             _worst(zip(states, velocities),
                    lambda s: 3.88 * s[1][0] ** 2 + 2.44 * s[1][1] ** 2 + s[1][2] ** 2,
                    lambda s: dynamics.kinetic_energy(robot, s[0], s[1])),
             1e-9, "Pinocchio's kinetic energy of the URDF's links"),
        _row("2.2/U", "potential energy U [J] over random q (report rounds to 3-4 decimals)",
             "47.873 d2 + 27.5113", "47.8728 d2 + 27.511164",
             _worst(states, U, lambda q: dynamics.potential_energy(robot, q)), 5e-4,
             "Pinocchio's potential energy, -sum m_i g0^T p_li"),
        _row("2.2/g0", "U with g0 = (0, 0, -9.81, 1) as printed (homogeneous 1)",
             "47.873 d2 + 27.5113", "47.8728 d2 + 27.511164 - 7.76",
             _worst(states, U, lambda q: dynamics.potential_energy(robot, q) - masses.sum()),
             5e-4, "-sum m_i g0^T p_li with the printed 4-vector g0 adds -sum m_i = -7.76 J; "
             "the printed constant matches only with a direction (last entry 0)", "E7"),
    ]  # fmt: skip
    printed_g = np.array([0.0, 47.8728, 0.0])
    for section, computed_g in (
        ("3.2", lambda q: dynamics.gravity(robot, q)),
        ("4.2", lambda q: dynamics.inverse_dynamics(robot, q, zero, zero)),
    ):
        checks.append(_row(f"{section}/g", "g(q) [N] over random q", "(0, 47.8728, 0)",
                           np.round(computed_g(zero), 10),
                           _worst(states, lambda q: printed_g, computed_g), 1e-9,
                           "RNEA tau(q, 0, 0)" if section == "4.2"
                           else "Pinocchio computeGeneralizedGravity"))  # fmt: skip
    accelerations = [rng.uniform(-2, 2, 3) for _ in states]
    printed_tau = lambda s: [7.76 * s[2][0], 4.88 * s[2][1] + 47.8728, 2.0 * s[2][2]]  # noqa: E731
    for section in ("3.2", "4.2"):
        checks.append(_row(f"{section}/tau", "tau over random (q, dq, ddq) [N]",
                           "(7.76 ddd1, 4.88 ddd2 + 47.8728, 2 ddd3)", "pinocchio.rnea",
                           _worst(zip(states, velocities, accelerations), printed_tau,
                                  lambda s: dynamics.inverse_dynamics(robot, *s)),
                           1e-9, "Pinocchio RNEA"))  # fmt: skip
    return [*checks,
        _row("3.2/C", "C(q, dq) over random states", "0 (3x3)", "pinocchio.computeCoriolisMatrix",
             _worst(zip(states, velocities), lambda s: np.zeros((3, 3)),
                    lambda s: dynamics.coriolis_matrix(robot, *s)),
             1e-12, "Pinocchio's Coriolis matrix"),
        _row("4.2/C_dq", "C dq over random states (RNE)", "0", "rnea(q, dq, 0) - g",
             _worst(zip(states, velocities), lambda s: zero,
                    lambda s: dynamics.rne_model(robot, *s).C_dq),
             1e-12, "Pinocchio RNEA"),
    ]  # fmt: skip


def _operational_checks(robot: Robot, rng: np.random.Generator) -> list[Check]:
    states = _random_q(robot, rng)
    velocities = [rng.uniform(-1, 1, 3) for _ in states]
    ddx = [rng.uniform(-2, 2, 3) for _ in states]
    u_e = [rng.uniform(-5, 5, 3) for _ in states]

    def printed_u(s: Any) -> list[float]:
        a, e = s[2], s[3]
        return [7.76 * a[0] + e[0], 2.0 * a[1] + e[1], 4.88 * a[2] + 47.8728 + e[2]]

    def computed_u(s: Any) -> np.ndarray:
        return dynamics.operational_space(robot, s[0], s[1]).u(s[2], s[3])

    model = dynamics.operational_space(robot, np.zeros(3), np.zeros(3))
    G = dynamics.gravity(robot, np.zeros(3))
    return [
        _row("5.2/B_A", "B_A [kg]", "diag(7.76, 2.0, 4.88)", np.round(model.B_A, 10),
             _gap(np.diag([7.76, 2.0, 4.88]), model.B_A), 1e-9,
             "(J_A B^-1 J_A^T)^-1 with Pinocchio's B and J"),
        _row("5.2/g_A", "g_A [N]", "(0, 0, 47.8728)", np.round(model.g_A, 10),
             _gap([0, 0, 47.8728], model.g_A), 1e-9, "B_A J_A B^-1 g with Pinocchio's terms"),
        _row("5.2/u", "u = B_A ddx + C_A dx + g_A + u_e over random states (position rows)",
             "(7.76 ddx1 + u_e1, 2 ddx2 + u_e2, 4.88 ddx3 + 47.8728 + u_e3)",
             "dynamics.operational_space(...).u",
             _worst(zip(states, velocities, ddx, u_e), printed_u, computed_u), 1e-9,
             "general formulas of §5.1 with Pinocchio's B, C, g, J, dJ dq"),
        _row("6.1/G", "gravity torque G [N]", "(0, 47.8728, 0)", np.round(G, 10),
             _gap(G, [0, 47.8728, 0]), 1e-9, "Pinocchio computeGeneralizedGravity"),
    ]  # fmt: skip


def _formula_checks(rng: np.random.Generator) -> list[Check]:
    """Printed formulas that the PPP cannot test (its B is constant): evaluated on a UR5."""
    from ppp_pin.robot.catalog import resolve_robot

    robot = resolve_robot("ur5")
    n = robot.nv
    q = rng.uniform(-2.5, 2.5, n)
    dq = rng.uniform(-1, 1, n)
    h = 1e-6
    dB = np.stack([(dynamics.mass_matrix(robot, q + h * e) - dynamics.mass_matrix(robot, q - h * e))
                   / (2 * h) for e in np.eye(n)])  # dB[k] = dB/dq_k  # fmt: skip

    def coriolis(sign: float) -> np.ndarray:
        return np.array([[sum(0.5 * (dB[k][i, j] + dB[j][i, k] + sign * dB[i][j, k]) * dq[k]
                              for k in range(n)) for j in range(n)] for i in range(n)])  # fmt: skip

    C_true = dynamics.coriolis_matrix(robot, q, dq)
    # §5.1: C_A dx printed without the minus sign: B_A J_A B^-1 C dq + B_A dJ_A dq
    model = dynamics.operational_space(robot, q, dq, task="pose")
    B = dynamics.mass_matrix(robot, q)
    J_A = model.J_A
    dJ_dq = dynamics.task_jacobian_dot_times_dq(robot, q, dq, task="pose")
    C_dq = dynamics.coriolis_matrix(robot, q, dq) @ dq
    printed = model.B_A @ J_A @ np.linalg.inv(B) @ C_dq + model.B_A @ dJ_dq
    ddq = rng.uniform(-1, 1, n)
    ddx = J_A @ ddq + dJ_dq
    u_true = np.linalg.solve(J_A.T, B @ ddq + C_dq + dynamics.gravity(robot, q))
    # §8: the printed regressor [ddq_r, dq_r, sin q] [F, I, G] vs the plant I ddq + F dq + G sin q
    I, F, G = 0.6, 0.3, 9.0  # noqa: E741
    samples = [rng.uniform(-1, 1, 3) for _ in range(10)]
    return [
        _row("3.1/christoffel-correct", "Christoffel C with '- db_jk/dq_i' = Pinocchio's C (UR5,"
             " finite-difference dB)", "-", "-", _gap(coriolis(-1.0), C_true), 1e-5,
             "finite differences of CRBA vs pinocchio.computeCoriolisMatrix"),
        _row("3.1/christoffel", "Christoffel C as printed, '+ db_jk/dq_i' (UR5)",
             "1/2 (db_ij/dq_k + db_ik/dq_j + db_jk/dq_i)", "pinocchio.computeCoriolisMatrix",
             _gap(coriolis(+1.0), C_true), 1e-5, "the printed sign gives a C that differs from "
             "Pinocchio's (and B' - 2C is not skew-symmetric)", "E8"),
        _row("5.1/C_A-correct", "B_A ddx + (B_A J_A B^-1 C dq - B_A dJ_A dq) + g_A = J_A^-T "
             "(B ddq + C dq + g) (UR5)", "-", "-", _gap(model.u(ddx), u_true), 1e-6,
             "operational_space on a UR5 pose task against the joint-space model mapped by "
             "J_A^-T"),
        _row("5.1/C_A", "C_A dx read with '+' between its terms (the report prints no operator) "
             "(UR5)", "B_A J_A B^-1 C dq  B_A dJ_A dq", "B_A J_A B^-1 C dq - B_A dJ_A dq",
             _gap(model.B_A @ ddx + printed + model.g_A, u_true), 1e-6,
             "the same identity fails with '+'", "E11"),
        _row("8.2/regressor", "printed regressor Y theta against the plant (q, dq_r, ddq_r)",
             "[ddq_r, dq_r, sin q] [F, I, G]", "[ddq_r, dq_r, sin q] [I, F, G]",
             _worst(samples, lambda s: s[2] * F + s[1] * I + np.sin(s[0]) * G,
                    lambda s: I * s[2] + F * s[1] + G * np.sin(s[0])),
             1e-12, "the plant equation I ddq + F dq + G sin q = tau (report §8.2)", "E14"),
    ]  # fmt: skip


def model_checks(robot: Robot | None = None) -> list[Check]:
    """Checks of report sections 1-6 and the formulas of 3.1, 5.1 and 8.2 (on ``robot``,
    default the packaged PPP)."""
    robot = load_robot() if robot is None else robot
    rng = np.random.default_rng(_SEED)
    return [
        *_kinematics_checks(robot, rng),
        *_dynamics_checks(robot, rng),
        *_operational_checks(robot, rng),
        *_formula_checks(rng),
    ]
