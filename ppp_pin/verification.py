"""Every number the report prints, beside the value ppp-pin computes, with a verdict.

Each :class:`Check` compares a printed value (transcribed from the report) with the value
computed here, over seeded random states where the printed value depends on the state. Its
status is:

- ``"pass"``: the report is right (within the tolerance);
- ``"erratum"``: the report is wrong, as expected and documented in ``docs/errata.md``; the
  computed value is itself confirmed by an independent reference (named in ``evidence``);
- ``"fail"``: something is not as expected — a printed value that should agree does not, a
  known erratum that suddenly agrees, or two of our own independent computations that
  disagree. ``ppp-pin report`` exits 1 on any failure;
- ``"skipped"``: not compared (another robot's sympy checks when the symbolic derivation ran
  out of its time budget, :func:`ppp_pin.robot_verification.model_checks`): counted neither
  as a pass nor as a failure.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import dynamics, kinematics, settling
from ppp_pin.jsonable import jsonable
from ppp_pin.robot import Robot, load_robot
from ppp_pin.sim.environment import spring_balance

__all__ = ["Check", "model_checks", "summarize"]

_SEED = 20240601
_STATES = 25
STATUSES = ("pass", "erratum", "fail", "skipped")


@dataclass(frozen=True)
class Check:
    """One verified number.

    Attributes:
        id: a stable identifier, e.g. ``"1.3/B_T_0"``.
        section: the report section.
        quantity: what is compared, in words.
        printed: the value as the report prints it (a string or numbers).
        computed: ppp-pin's value (numbers or a string).
        deviation: largest absolute difference between the two over the states tried.
        tolerance: the largest deviation that counts as agreement.
        status: ``"pass"``, ``"erratum"`` or ``"fail"``.
        evidence: how the computed value was obtained and what confirms it.
        erratum: the erratum's number in docs/errata.md (``"E2"``), when one is expected.
    """

    id: str
    section: str
    quantity: str
    printed: Any
    computed: Any
    deviation: float
    tolerance: float
    status: str
    evidence: str
    erratum: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "section": self.section,
            "quantity": self.quantity,
            "printed": _plain(self.printed),
            "computed": _plain(self.computed),
            "deviation": float(self.deviation),
            "tolerance": float(self.tolerance),
            "status": self.status,
            "evidence": self.evidence,
            "erratum": self.erratum,
        }


def _plain(value: Any) -> Any:
    """``value``, its arrays rounded to 10 decimals, in JSON's types (:mod:`ppp_pin.jsonable`)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return jsonable(np.round(value, 10) if isinstance(value, np.ndarray) else value)


def make_check(
    id: str,
    section: str,
    quantity: str,
    printed: Any,
    computed: Any,
    deviation: float,
    tolerance: float,
    evidence: str,
    erratum: str | None = None,
) -> Check:
    """A :class:`Check` with its status decided from the deviation and the expected erratum."""
    agrees = bool(np.isfinite(deviation) and deviation <= tolerance)
    # agreement is a pass, unless the report was expected to be wrong there
    status = {(True, None): "pass", (False, None): "fail"}.get(
        (agrees, erratum), "fail" if agrees else "erratum"
    )
    return Check(
        id,
        section,
        quantity,
        printed,
        computed,
        float(deviation),
        tolerance,
        status,
        evidence,
        erratum,
    )


def _worst(
    states: Iterable[Any], printed: Callable[[Any], Any], computed: Callable[[Any], Any]
) -> float:
    return max(
        float(np.max(np.abs(np.asarray(printed(s), float) - np.asarray(computed(s), float))))
        for s in states
    )


def _random_q(robot: Robot, rng: np.random.Generator, count: int = _STATES) -> list[np.ndarray]:
    return [rng.uniform(robot.q_lower, robot.q_upper) for _ in range(count)]


# --- the report's printed values, as functions of the state --------------------------------


def _printed_B_T_0(q: np.ndarray) -> np.ndarray:  # §1.3, printed identical to B_T_1
    d1 = q[0]
    return np.array([[0, 1, 0, d1 + 0.2], [-1, 0, 0, 0], [0, 0, 1, 0.4], [0, 0, 0, 1]])


def _printed_B_T_1(q: np.ndarray) -> np.ndarray:
    d1 = q[0]
    return np.array([[0, 1, 0, d1 + 0.2], [-1, 0, 0, 0], [0, 0, 1, 0.4], [0, 0, 0, 1]])


def _printed_B_T_2(q: np.ndarray) -> np.ndarray:
    d1, d2 = q[0], q[1]
    return np.array([[-1, 0, 0, d1 + 0.2], [0, 0, 1, 0], [0, 1, 0, d2 + 0.2502], [0, 0, 0, 1]])


def _printed_B_T_E(q: np.ndarray) -> np.ndarray:
    d1, d2, d3 = q
    return np.array(
        [[-1, 0, 0, d1 + 0.2], [0, 0, 1, d3 + 0.2], [0, 1, 0, d2 + 0.2502], [0, 0, 0, 1]]
    )


_PRINTED_TRANSFORMS = {
    "B_T_0": ("[[0,1,0,d1+0.2],[-1,0,0,0],[0,0,1,0.4]]", _printed_B_T_0, "E2"),
    "B_T_1": ("[[0,1,0,d1+0.2],[-1,0,0,0],[0,0,1,0.4]]", _printed_B_T_1, None),
    "B_T_2": ("[[-1,0,0,d1+0.2],[0,0,1,0],[0,1,0,d2+0.2502]]", _printed_B_T_2, None),
    "B_T_E": ("[[-1,0,0,d1+0.2],[0,0,1,d3+0.2],[0,1,0,d2+0.2502]]", _printed_B_T_E, None),
}


def _kinematics_checks(robot: Robot, rng: np.random.Generator) -> list[Check]:
    checks = []
    states = _random_q(robot, rng)
    pinocchio_frames = [kinematics.frame_transforms(robot, q) for q in states]
    dh_frames = [kinematics.dh_chain(q) for q in states]
    consistency = max(
        float(np.max(np.abs(p[key] - d[key])))
        for p, d in zip(pinocchio_frames, dh_frames)
        for key in p
    )
    checks.append(
        make_check(
            "1.3/pinocchio-vs-dh",
            "1.3",
            "Pinocchio frames = DH chain of Table 1 (all four)",
            "Table 1",
            "URDF frames",
            consistency,
            1e-12,
            "kinematics.frame_transforms (Pinocchio) vs kinematics.dh_chain (numpy, from Table 1)",
        )
    )
    for key, (text, printed, erratum) in _PRINTED_TRANSFORMS.items():
        deviation = max(
            float(np.max(np.abs(printed(q) - frames[key]))) for q, frames in zip(states, dh_frames)
        )
        computed = np.round(kinematics.dh_chain(np.zeros(3))[key][:3], 6)
        checks.append(
            make_check(
                f"1.3/{key}",
                "1.3",
                f"{key} over {len(states)} random q",
                text,
                f"at q = 0: {computed.tolist()}",
                deviation,
                1e-12,
                "DH chain of Table 1 (equal to Pinocchio's frames, check 1.3/pinocchio-vs-dh)",
                erratum,
            )
        )
    # §1.4: the printed inverse kinematics (d1, d2, d3) = (x - 0.2, y - 0.2, z - 0.2502)
    targets = [kinematics.forward(robot, q)[:3, 3] for q in states]
    checks.append(
        make_check(
            "1.4/ik",
            "1.4",
            "inverse kinematics (d1, d2, d3) of a position (x, y, z)",
            "(x - 0.2, y - 0.2, z - 0.2502)",
            "(x - 0.2, z - 0.2502, y - 0.2)",
            _worst(
                targets,
                lambda p: [p[0] - 0.2, p[1] - 0.2, p[2] - 0.2502],
                lambda p: kinematics.inverse(robot, p),
            ),
            1e-12,
            "kinematics.inverse, confirmed by forward(inverse(x)) = x",
            "E3",
        )
    )
    roundtrip = _worst(
        targets,
        lambda p: p,
        lambda p: kinematics.forward(robot, kinematics.inverse(robot, p))[:3, 3],
    )
    checks.append(
        make_check(
            "1.4/ik-roundtrip",
            "1.4",
            "forward(inverse(x)) = x",
            "-",
            "-",
            roundtrip,
            1e-12,
            "closed-form inverse kinematics against Pinocchio's forward kinematics",
        )
    )
    start = kinematics.forward(robot, np.zeros(3))[:3, 3]
    checks.append(
        make_check(
            "9.1/start",
            "9.1",
            "end-effector start position at d = 0 [m] (printed in §9-15)",
            "[0.2; 0.2; 0.2502]",
            start,
            float(np.max(np.abs(start - [0.2, 0.2, 0.2502]))),
            1e-12,
            "kinematics.forward (Pinocchio) at q = 0",
        )
    )
    R_E = kinematics.forward(robot, np.zeros(3))[:3, :3]
    printed_angles = np.array([-np.pi / 2] * 3)
    angles = kinematics.euler_zyz(R_E, branch=-1)
    checks.append(
        make_check(
            "1.4/zyz",
            "1.4",
            "end-effector ZYZ angles (theta < 0 branch)",
            "(-pi/2, -pi/2, -pi/2)",
            angles,
            float(np.max(np.abs(printed_angles - angles))),
            1e-12,
            "kinematics.euler_zyz(R_E, branch=-1); the default branch gives (pi/2, pi/2, pi/2); "
            "both rebuild R_E (check 1.4/zyz-rebuild)",
        )
    )
    rebuild = max(
        float(np.max(np.abs(kinematics.rotation_zyz(kinematics.euler_zyz(R_E, b)) - R_E)))
        for b in (1, -1)
    )
    checks.append(
        make_check(
            "1.4/zyz-rebuild",
            "1.4",
            "both ZYZ branches rebuild R_E",
            "R_E",
            "R_E",
            rebuild,
            1e-12,
            "rotation_zyz(euler_zyz(R_E, branch)) for branch = +1 and -1",
        )
    )
    return checks


def _dynamics_checks(robot: Robot, rng: np.random.Generator) -> list[Check]:
    from ppp_pin import symbolic

    checks = []
    model = symbolic.derive(robot.urdf)
    rho, volumes = 8000.0, np.array([0.36e-3, 0.36e-3, 0.25e-3])
    masses = np.array([robot.model.inertias[i].mass for i in range(1, robot.model.njoints)])
    checks.append(
        make_check(
            "2.1/masses",
            "2.1",
            "link masses m_i = rho V_i [kg]",
            "2.88, 2.88, 2",
            masses,
            float(np.max(np.abs(rho * volumes - masses))),
            1e-12,
            "URDF masses against rho = 8000 kg/m^3 times the report's volumes",
        )
    )
    checks.append(
        make_check(
            "2.1/masses-printed",
            "2.1",
            "printed masses [kg]",
            "2.88, 2.88, 2",
            masses,
            float(np.max(np.abs(np.array([2.88, 2.88, 2.0]) - masses))),
            1e-12,
            "URDF masses",
        )
    )
    printed_J = {
        "J_1": np.array([[1, 0, 0], [0, 0, 0], [0, 0, 0]]),  # printed under the label J_1
        "J_2": np.array([[1, 0, 0], [0, 0, 1], [0, 1, 0]]),  # printed under the label J_2
        "J_3": np.array([[1, 0, 0], [0, 0, 0], [0, 1, 0]]),  # printed under the label J_3
    }
    for index, label, erratum in ((0, "J_1", None), (1, "J_2", "E6"), (2, "J_3", "E6")):
        true_J = np.array(model.J_P[index].tolist(), dtype=float)
        checks.append(
            make_check(
                f"2.1/{label}",
                "2.1",
                f"partial Jacobian {label} of link {index + 1}'s centre",
                printed_J[label].tolist(),
                true_J,
                float(np.max(np.abs(printed_J[label] - true_J))),
                1e-12,
                "symbolic.derive: d p_li / dq with p_li the report's own centres of mass",
                erratum,
            )
        )
    printed_B = np.diag([7.76, 4.88, 2.0])
    states = _random_q(robot, rng)
    velocities = [rng.uniform(-1, 1, 3) for _ in states]
    for section in ("2.1", "3.2", "4.2"):
        computed_B = (
            (lambda q: dynamics.rne_model(robot, q, np.zeros(3)).B)
            if section == "4.2"
            else (lambda q: dynamics.mass_matrix(robot, q))
        )
        checks.append(
            make_check(
                f"{section}/B",
                section,
                "B(q) [kg] over random q",
                "diag(7.76, 4.88, 2.0)",
                np.round(computed_B(np.zeros(3)), 10),
                _worst(states, lambda q: printed_B, computed_B),
                1e-9,
                "RNEA columns tau(q, 0, e_i) - g" if section == "4.2" else "Pinocchio CRBA",
            )
        )
    symbolic_B = np.array(model.B.tolist(), dtype=float)
    checks.append(
        make_check(
            "3.2/B-symbolic",
            "3.2",
            "sympy Lagrangian B = Pinocchio CRBA",
            "-",
            symbolic_B,
            _worst(states, lambda q: symbolic_B, lambda q: dynamics.mass_matrix(robot, q)),
            1e-9,
            "symbolic.derive (from the DH table and the URDF inertials) vs CRBA",
        )
    )
    checks.append(
        make_check(
            "2.1/T",
            "2.1",
            "kinetic energy T [J] over random (q, dq)",
            "3.88 dd1^2 + 2.44 dd2^2 + dd3^2",
            "pinocchio.computeKineticEnergy",
            _worst(
                zip(states, velocities),
                lambda s: 3.88 * s[1][0] ** 2 + 2.44 * s[1][1] ** 2 + s[1][2] ** 2,
                lambda s: dynamics.kinetic_energy(robot, s[0], s[1]),
            ),
            1e-9,
            "Pinocchio's kinetic energy of the URDF's links",
        )
    )
    checks.append(
        make_check(
            "2.2/U",
            "2.2",
            "potential energy U [J] over random q (report rounds to 3-4 decimals)",
            "47.873 d2 + 27.5113",
            "47.8728 d2 + 27.511164",
            _worst(
                states,
                lambda q: 47.873 * q[1] + 27.5113,
                lambda q: dynamics.potential_energy(robot, q),
            ),
            5e-4,
            "Pinocchio's potential energy, -sum m_i g0^T p_li",
        )
    )
    homogeneous = _worst(
        states,
        lambda q: 47.873 * q[1] + 27.5113,
        lambda q: dynamics.potential_energy(robot, q) - masses.sum() * 1.0,
    )
    checks.append(
        make_check(
            "2.2/g0",
            "2.2",
            "U with g0 = (0, 0, -9.81, 1) as printed (homogeneous 1)",
            "47.873 d2 + 27.5113",
            "47.8728 d2 + 27.511164 - 7.76",
            homogeneous,
            5e-4,
            "-sum m_i g0^T p_li with the printed 4-vector g0 adds -sum m_i = -7.76 J; the printed "
            "constant matches only with a direction (last entry 0)",
            "E7",
        )
    )
    zero = np.zeros(3)
    printed_g = np.array([0.0, 47.8728, 0.0])
    for section, computed_g in (
        ("3.2", lambda q: dynamics.gravity(robot, q)),
        ("4.2", lambda q: dynamics.inverse_dynamics(robot, q, zero, zero)),
    ):
        checks.append(
            make_check(
                f"{section}/g",
                section,
                "g(q) [N] over random q",
                "(0, 47.8728, 0)",
                np.round(computed_g(zero), 10),
                _worst(states, lambda q: printed_g, computed_g),
                1e-9,
                "RNEA tau(q, 0, 0)" if section == "4.2" else "Pinocchio computeGeneralizedGravity",
            )
        )
    accelerations = [rng.uniform(-2, 2, 3) for _ in states]
    printed_tau = lambda s: [7.76 * s[2][0], 4.88 * s[2][1] + 47.8728, 2.0 * s[2][2]]  # noqa: E731
    for section in ("3.2", "4.2"):
        checks.append(
            make_check(
                f"{section}/tau",
                section,
                "tau over random (q, dq, ddq) [N]",
                "(7.76 ddd1, 4.88 ddd2 + 47.8728, 2 ddd3)",
                "pinocchio.rnea",
                _worst(
                    zip(states, velocities, accelerations),
                    printed_tau,
                    lambda s: dynamics.inverse_dynamics(robot, *s),
                ),
                1e-9,
                "Pinocchio RNEA",
            )
        )
    checks.append(
        make_check(
            "3.2/C",
            "3.2",
            "C(q, dq) over random states",
            "0 (3x3)",
            "pinocchio.computeCoriolisMatrix",
            _worst(
                zip(states, velocities),
                lambda s: np.zeros((3, 3)),
                lambda s: dynamics.coriolis_matrix(robot, *s),
            ),
            1e-12,
            "Pinocchio's Coriolis matrix",
        )
    )
    checks.append(
        make_check(
            "4.2/C_dq",
            "4.2",
            "C dq over random states (RNE)",
            "0",
            "rnea(q, dq, 0) - g",
            _worst(
                zip(states, velocities),
                lambda s: np.zeros(3),
                lambda s: dynamics.rne_model(robot, *s).C_dq,
            ),
            1e-12,
            "Pinocchio RNEA",
        )
    )
    return checks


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
    return [
        make_check(
            "5.2/B_A",
            "5.2",
            "B_A [kg]",
            "diag(7.76, 2.0, 4.88)",
            np.round(model.B_A, 10),
            float(np.max(np.abs(np.diag([7.76, 2.0, 4.88]) - model.B_A))),
            1e-9,
            "(J_A B^-1 J_A^T)^-1 with Pinocchio's B and J",
        ),
        make_check(
            "5.2/g_A",
            "5.2",
            "g_A [N]",
            "(0, 0, 47.8728)",
            np.round(model.g_A, 10),
            float(np.max(np.abs(np.array([0, 0, 47.8728]) - model.g_A))),
            1e-9,
            "B_A J_A B^-1 g with Pinocchio's terms",
        ),
        make_check(
            "5.2/u",
            "5.2",
            "u = B_A ddx + C_A dx + g_A + u_e over random states (position rows)",
            "(7.76 ddx1 + u_e1, 2 ddx2 + u_e2, 4.88 ddx3 + 47.8728 + u_e3)",
            "dynamics.operational_space(...).u",
            _worst(zip(states, velocities, ddx, u_e), printed_u, computed_u),
            1e-9,
            "general formulas of §5.1 with Pinocchio's B, C, g, J, dJ dq",
        ),
        make_check(
            "6.1/G",
            "6.1",
            "gravity torque G [N]",
            "(0, 47.8728, 0)",
            np.round(dynamics.gravity(robot, np.zeros(3)), 10),
            float(np.max(np.abs(dynamics.gravity(robot, np.zeros(3)) - [0, 47.8728, 0]))),
            1e-9,
            "Pinocchio computeGeneralizedGravity",
        ),
    ]


def _ur5() -> Robot:
    from ppp_pin.robot import example_robot_data_dir

    urdf = (
        example_robot_data_dir()
        / "example-robot-data"
        / "robots"
        / "ur_description"
        / "urdf"
        / "ur5_robot.urdf"
    )
    return load_robot(urdf, ee_frame="tool0")


def _formula_checks(rng: np.random.Generator) -> list[Check]:
    """Printed formulas that the PPP cannot test (its B is constant): evaluated on a UR5."""
    robot = _ur5()
    q = rng.uniform(-2.5, 2.5, robot.nv)
    dq = rng.uniform(-1, 1, robot.nv)
    h = 1e-6
    dB = np.stack(
        [
            (dynamics.mass_matrix(robot, q + h * e) - dynamics.mass_matrix(robot, q - h * e))
            / (2 * h)
            for e in np.eye(robot.nv)
        ]
    )  # dB[k] = dB/dq_k
    n = robot.nv

    def coriolis(sign: float) -> np.ndarray:
        C = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                C[i, j] = sum(
                    0.5 * (dB[k][i, j] + dB[j][i, k] + sign * dB[i][j, k]) * dq[k] for k in range(n)
                )
        return C

    C_true = dynamics.coriolis_matrix(robot, q, dq)
    checks = [
        make_check(
            "3.1/christoffel-correct",
            "3.1",
            "Christoffel C with '- db_jk/dq_i' = Pinocchio's C (UR5, finite-difference dB)",
            "-",
            "-",
            float(np.max(np.abs(coriolis(-1.0) - C_true))),
            1e-5,
            "finite differences of CRBA vs pinocchio.computeCoriolisMatrix",
        ),
        make_check(
            "3.1/christoffel",
            "3.1",
            "Christoffel C as printed, '+ db_jk/dq_i' (UR5)",
            "1/2 (db_ij/dq_k + db_ik/dq_j + db_jk/dq_i)",
            "pinocchio.computeCoriolisMatrix",
            float(np.max(np.abs(coriolis(+1.0) - C_true))),
            1e-5,
            "the printed sign gives a C that differs from Pinocchio's (and B' - 2C is not "
            "skew-symmetric)",
            "E8",
        ),
    ]
    # §5.1: C_A dx printed without the minus sign: B_A J_A B^-1 C dq + B_A dJ_A dq
    model = dynamics.operational_space(robot, q, dq, task="pose")
    B = dynamics.mass_matrix(robot, q)
    J_A = model.J_A
    dJ_dq = dynamics.task_jacobian_dot_times_dq(robot, q, dq, task="pose")
    C_dq = dynamics.coriolis_matrix(robot, q, dq) @ dq
    projector = model.B_A @ J_A @ np.linalg.inv(B)
    printed = projector @ C_dq + model.B_A @ dJ_dq
    ddq = rng.uniform(-1, 1, n)
    ddx = J_A @ ddq + dJ_dq
    u_true = np.linalg.solve(J_A.T, B @ ddq + C_dq + dynamics.gravity(robot, q))
    checks.append(
        make_check(
            "5.1/C_A-correct",
            "5.1",
            "B_A ddx + (B_A J_A B^-1 C dq - B_A dJ_A dq) + g_A = J_A^-T (B ddq + C dq + g) (UR5)",
            "-",
            "-",
            float(np.max(np.abs(model.u(ddx) - u_true))),
            1e-6,
            "operational_space on a UR5 pose task against the joint-space model mapped by J_A^-T",
        )
    )
    checks.append(
        make_check(
            "5.1/C_A",
            "5.1",
            "C_A dx read with '+' between its terms (the report prints no operator) (UR5)",
            "B_A J_A B^-1 C dq  B_A dJ_A dq",
            "B_A J_A B^-1 C dq - B_A dJ_A dq",
            float(np.max(np.abs(model.B_A @ ddx + printed + model.g_A - u_true))),
            1e-6,
            "the same identity fails with '+'",
            "E11",
        )
    )
    # §8: the printed regressor [ddq_r, dq_r, sin q] [F, I, G] vs the plant I ddq + F dq + G sin q
    I, F, G = 0.6, 0.3, 9.0  # noqa: E741
    samples = [rng.uniform(-1, 1, 3) for _ in range(10)]
    checks.append(
        make_check(
            "8.2/regressor",
            "8.2",
            "printed regressor Y theta against the plant (q, dq_r, ddq_r)",
            "[ddq_r, dq_r, sin q] [F, I, G]",
            "[ddq_r, dq_r, sin q] [I, F, G]",
            _worst(
                samples,
                lambda s: s[2] * F + s[1] * I + np.sin(s[0]) * G,
                lambda s: I * s[2] + F * s[1] + G * np.sin(s[0]),
            ),
            1e-12,
            "the plant equation I ddq + F dq + G sin q = tau (report §8.2)",
            "E14",
        )
    )
    return checks


def model_checks(robot: Robot | None = None) -> list[Check]:
    """Checks of report sections 1-6 and the formulas of 3.1, 5.1 and 8.2."""
    robot = load_robot() if robot is None else robot
    rng = np.random.default_rng(_SEED)
    return [
        *_kinematics_checks(robot, rng),
        *_dynamics_checks(robot, rng),
        *_operational_checks(robot, rng),
        *_formula_checks(rng),
    ]


def summarize(checks: Iterable[Check]) -> Mapping[str, int]:
    """Count of checks per status."""
    counts = dict.fromkeys(STATUSES, 0)
    for check in checks:
        counts[check.status] += 1
    return counts


def experiment_checks(results: Mapping[str, Any]) -> list[Check]:
    """Closed-form steady states and the report's identities, from the experiments' results."""
    checks: list[Check] = []
    for name, result in results.items():
        checks.extend(_EXPERIMENT_CHECKS.get(name, _no_checks)(result))
    return checks


def _no_checks(result: Any) -> list[Check]:
    return []


def _gain(result: Any, key: str) -> np.ndarray:
    return np.asarray(result.controller[key], dtype=float)


def _joint_pd(result: Any) -> list[Check]:
    config = result.config
    q_d = np.asarray(config.q_d, dtype=float)
    final = result.sim.q[-1]
    if config.gravity_compensation:
        return [
            make_check(
                f"6.1/{result.name}",
                "6.1",
                "joint PD + gravity compensation: final q [m]",
                "the desired pose is reached",
                final,
                float(np.max(np.abs(q_d - final))),
                1e-6,
                "steady state of tau = g + Kp (q_d - q) - Kd dq: q = q_d",
            )
        ]
    robot = load_robot()
    expected = q_d - np.linalg.solve(_gain(result, "Kp"), dynamics.gravity(robot, q_d))
    return [
        make_check(
            f"6.1/{result.name}",
            "6.1",
            "joint PD without compensation: final q [m]",
            "the end effector 'falls' (joint 2 only)",
            final,
            float(np.max(np.abs(expected - final))),
            1e-6,
            "steady state Kp (q_d - q) = g: q = q_d - Kp^-1 g, with the recorded Kp",
        )
    ]


def _tracking(section: str, claim: str, tolerance: float) -> Callable[[Any], list[Check]]:
    def checks(result: Any) -> list[Check]:
        signals = result.sim.signals
        actual, desired = (
            (result.sim.x, signals["x_d"]) if "x_d" in signals else (result.sim.q, signals["q_d"])
        )
        error = float(np.max(np.abs(desired - actual)))
        return [
            make_check(
                f"{section}/{result.name}",
                section,
                "largest tracking error over the run [m]",
                claim,
                error,
                error,
                tolerance,
                "the logged trajectory against its reference; with the true model only the "
                "sampling of the 1 ms zero-order hold remains",
            )
        ]

    return checks


def _adaptive(result: Any) -> list[Check]:
    window = settling.tracking_tail(result.sim.t)
    error = float(np.max(np.abs(result.sim.signals["q_d"][window] - result.sim.q[window])))
    return [
        make_check(
            f"8.2/{result.name}",
            "8.2",
            "largest tracking error over the last 2 s [rad or m]",
            "the link follows the sinusoid",
            error,
            error,
            2e-3,
            "Slotine-Li: sigma -> 0 makes the tracking error vanish (Barbalat)",
        )
    ]


def _mismatch(result: Any) -> list[Check]:
    """At rest B_hat Kp e = g - g_hat: e = (B_hat Kp)^-1 (g - g_hat) (report figure 10)."""
    scale = float(result.model_mismatch["mass_scale"])
    robot = load_robot()
    q_final = np.asarray(result.sim.signals["q_d"][-1])
    B_hat = scale * dynamics.mass_matrix(robot, q_final)
    g = dynamics.gravity(robot, q_final)
    expected = np.linalg.solve(B_hat @ _gain(result, "Kp"), g - scale * g)
    error = q_final - result.sim.q[-1]
    return [
        make_check(
            "7.1/mismatch",
            "7.1",
            "final error q_d - q with the mismatched model [m]",
            "joint 2 does not follow perfectly (the others do)",
            error,
            float(np.max(np.abs(expected - error))),
            1e-5,
            "e = (B_hat Kp)^-1 (g - g_hat) with B_hat, g_hat the law's scaled masses",
        )
    ]


def _operational_pd(result: Any) -> list[Check]:
    x_d = np.asarray(result.config.x_d, dtype=float)
    final = result.sim.x[-1]
    if result.config.gravity_compensation:
        expected, claim = x_d, "the desired pose is reached"
    else:
        robot = load_robot()
        q = kinematics.inverse(robot, x_d, tol=1.0)
        g_A = dynamics.operational_space(robot, q, np.zeros(3)).g_A
        expected, claim = x_d - np.linalg.solve(_gain(result, "Kp"), g_A), "z falls"
    return [
        make_check(
            f"9.1/{result.name}",
            "9.1",
            "final end-effector position [m]",
            claim,
            final,
            float(np.max(np.abs(expected - final))),
            1e-6,
            "steady state J_A^T Kp (x_d - x_e) = g - g_hat: x_e = x_d - Kp^-1 g_A without "
            "compensation",
        )
    ]


def _balance(section: str, stiffness_key: str) -> Callable[[Any], list[Check]]:
    """The spring balance (:func:`~ppp_pin.environment.spring_balance`) of the recorded gain:
    Kp (x_d - x_e) = K n n^T (x_e - x_r) in contact, x_e = x_d in free motion."""

    def checks(result: Any) -> list[Check]:
        env = result.sim.environment
        n = env.n
        x_d = np.asarray(result.sim.signals["x_d"][-1])
        free = env.penetration(x_d) <= 0
        expected = spring_balance(_gain(result, stiffness_key)[:3, :3], x_d, env)
        final = result.sim.x[-1]
        f_expected = float(n @ env.force(expected))
        f_final = float(result.sim.h_e[-1] @ n)
        out = [
            make_check(
                f"{section}/{result.name}",
                section,
                "final end-effector position [m]",
                "x_d" if free else f"between x_r and x_d (balance with {stiffness_key})",
                final,
                float(np.max(np.abs(expected - final))),
                1e-6,
                f"x_e = ({stiffness_key} x_d + K x_r) / ({stiffness_key} + K) along n "
                "(recorded gains and environment), x_d elsewhere",
            ),
            make_check(
                f"{section}/{result.name}/force",
                section,
                "final contact force [N]",
                "0" if free else "K (x_e - x_r)",
                f_final,
                abs(f_final - f_expected),
                1e-4,
                "the balance's force, K (x_e - x_r)",
            ),
        ]
        if "x_t" in result.sim.signals:
            gap = float(np.max(np.abs(result.sim.signals["x_t"][-1] - final)))
            out.append(
                make_check(
                    f"{section}/{result.name}/x_t",
                    section,
                    "compliant frame at rest |x_t - x_e| [m]",
                    "x_t = x_e",
                    gap,
                    gap,
                    1e-6,
                    "the inner motion loop at steady state",
                )
            )
        return out

    return checks


def _force(section: str, identity: str) -> Callable[[Any], list[Check]]:
    def checks(result: Any) -> list[Check]:
        env = result.sim.environment
        n, K = env.n, env.stiffness
        K_matrix = K * np.outer(n, n)
        x_e, x_r = result.sim.x[-1], np.asarray(env.rest_position)
        f_d = np.asarray(result.sim.signals["f_d"][-1])
        if section == "14.1":
            residual = K_matrix @ x_e - (K_matrix @ x_r + f_d)
            printed = "K x_e = K x_r + f_d (figure 31)"
        else:
            x_d = np.asarray(result.sim.signals["x_d"][-1])
            residual = x_e - (x_d + result.sim.signals["x_F"][-1])
            printed = "x_e = x_d + C_F(K(x_r - x_e) + f_d) (figure 35)"
            free_axes = np.abs(n) < 0.5
            out_axes = float(np.max(np.abs((x_e - x_d)[free_axes])))
        f_e = float(result.sim.h_e[-1] @ n)
        out = [
            make_check(
                f"{section}/{result.name}/identity",
                section,
                "steady-state identity, component by component",
                printed,
                residual,
                float(np.max(np.abs(residual))),
                1e-6 * max(1.0, K),
                identity,
            ),
            make_check(
                f"{section}/{result.name}/force",
                section,
                "steady contact force f_e [N]",
                f"f_e = f_d = {float(f_d @ n):g}",
                f_e,
                abs(f_e - float(f_d @ n)),
                1e-6,
                "PI force loop: the integral makes the force error vanish",
            ),
        ]
        if section == "15.1":
            out.append(
                make_check(
                    f"{section}/{result.name}/position",
                    section,
                    "|x_e - x_d| along the free directions x, z [m]",
                    "x_d reached along x and z",
                    out_axes,
                    out_axes,
                    1e-6,
                    "outside Image(K) the position loop alone acts",
                )
            )
        return out

    return checks


_EXPERIMENT_CHECKS: dict[str, Callable[[Any], list[Check]]] = {
    "joint_pd_gravity": _joint_pd,
    "joint_pd_no_gravity": _joint_pd,
    "joint_inverse_dynamics": _tracking("7.1", "a perfect match", 1e-4),
    "joint_inverse_dynamics_mismatch": _mismatch,
    "adaptive_1dof": _adaptive,
    "operational_pd_gravity": _operational_pd,
    "operational_pd_no_gravity": _operational_pd,
    "operational_inverse_dynamics": _tracking("10.1", "the trajectory is followed", 1e-4),
    "compliance_free": _balance("11.1", "Kp"),
    "compliance_contact": _balance("11.1", "Kp"),
    "impedance_free": _balance("12.1", "Kp"),
    "impedance_contact": _balance("12.1", "Kp"),
    "admittance_free": _balance("13.1", "Kpt"),
    "admittance_contact": _balance("13.1", "Kpt"),
    "force_control": _force("14.1", "K x_e at rest against K x_r + f_d with the recorded K"),
    "parallel_force_position": _force(
        "15.1", "x_e against x_d + x_F, x_F the logged output of C_F"
    ),
}
