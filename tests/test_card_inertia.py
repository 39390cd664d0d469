"""Robot cards with a student's inertias (issue 21): explicit tensors with products of
inertia, hollow cylinders and spheres, their validation, the URDF written exactly, and
``ppp-pin model --json`` at (q, q̇) against a hand derivation written here (numpy DH chain,
Lagrangian B from the link Jacobians, recursive Newton-Euler for C q̇ and g)."""

from __future__ import annotations

import json
import math
import re
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from ppp_pin import cards, cli, robots
from ppp_pin.cards import CardError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

RNG = np.random.default_rng(2121)

# An RRP-like arm: revolute about z0 (alpha = pi/2, d = 0.3), revolute with a = 0.35 (pivot),
# prismatic; explicit tensors with products of inertia, one in a turned frame.
CARD = """
name = "student3"
gravity = [0, 0, -9.81]

[[joints]]
name = "q1"
type = "revolute"
alpha = "pi/2"
d = 0.3
limits = [-3, 3]
[joints.link]
mass = 2.5
com = [0.01, -0.12, 0.02]
inertia = [0.021, 0.034, 0.027, 0.0021, -0.0013, 0.0032]

[[joints]]
name = "q2"
type = "revolute"
a = 0.35
theta = 0.2
limits = [-3, 3]
[joints.link]
mass = 1.7
com = [-0.15, 0.01, 0.005]
inertia = { Ixx = 0.004, Iyy = 0.019, Izz = 0.018, Ixy = -0.0011, Ixz = 0.0007, Iyz = 0.0004 }
inertia_rpy = [0.3, -0.2, 0.5]

[[joints]]
name = "d3"
type = "prismatic"
alpha = "-pi/2"
limits = [0, 0.25]
[joints.link]
mass = 0.8
com = [0.003, 0.002, -0.1]
inertia = [0.0031, 0.0029, 0.0006, 0.0001, 0.0002, -0.0003]

[ee]
d = 0.05
"""


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rpy(r, p, y):
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _dh(theta, alpha, a, d):
    """A = Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d], [0, 0, 0, 1.0]])  # fmt: skip


def _tensor(v):
    ixx, iyy, izz, ixy, ixz, iyz = v
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


# The card's rows, written out again by hand: (type, theta, alpha, a, d), mass, com, I, rpy.
ROWS = [
    ("R", 0.0, math.pi / 2, 0.0, 0.3),
    ("R", 0.2, 0.0, 0.35, 0.0),
    ("P", 0.0, -math.pi / 2, 0.0, 0.0),
]
MASSES = [2.5, 1.7, 0.8]
COMS = [np.array([0.01, -0.12, 0.02]), np.array([-0.15, 0.01, 0.005]),
        np.array([0.003, 0.002, -0.1])]  # fmt: skip
TENSORS = [
    _tensor([0.021, 0.034, 0.027, 0.0021, -0.0013, 0.0032]),
    _rpy(0.3, -0.2, 0.5) @ _tensor([0.004, 0.019, 0.018, -0.0011, 0.0007, 0.0004])
    @ _rpy(0.3, -0.2, 0.5).T,
    _tensor([0.0031, 0.0029, 0.0006, 0.0001, 0.0002, -0.0003]),
]  # in each link's DH frame
G0 = np.array([0.0, 0.0, -9.81])
EE = _dh(0.0, 0.0, 0.0, 0.05)


def _chain(q):
    """Frames Σ_0 ... Σ_3 (4x4) and Σ_E of the hand-written DH table."""
    frames = [np.eye(4)]
    for (kind, theta, alpha, a, d), qi in zip(ROWS, q):
        A = _dh(theta + qi, alpha, a, d) if kind == "R" else _dh(theta, alpha, a, d + qi)
        frames.append(frames[-1] @ A)
    return frames, frames[-1] @ EE


def _jacobian(q, point, upto):
    """Geometric Jacobian (6, 3) of a point carried by link ``upto`` (1-based)."""
    frames, _ = _chain(q)
    J = np.zeros((6, 3))
    for j in range(upto):
        z, o = frames[j][:3, 2], frames[j][:3, 3]
        if ROWS[j][0] == "R":
            J[:3, j], J[3:, j] = np.cross(z, point - o), z
        else:
            J[:3, j] = z
    return J


def _mass_matrix(q):
    """B = Σ m J_P^T J_P + J_O^T R I R^T J_O (Siciliano eq. 7.16)."""
    frames, _ = _chain(q)
    B = np.zeros((3, 3))
    for i in range(3):
        R, o = frames[i + 1][:3, :3], frames[i + 1][:3, 3]
        J = _jacobian(q, o + R @ COMS[i], i + 1)
        B += MASSES[i] * J[:3].T @ J[:3] + J[3:].T @ R @ TENSORS[i] @ R.T @ J[3:]
    return B


def _newton_euler(q, dq, ddq, g0):
    """τ by the recursive Newton-Euler equations in the base frame (Siciliano § 7.5)."""
    frames, _ = _chain(q)
    w, dw, a = np.zeros(3), np.zeros(3), -g0
    kinematic = []
    for i in range(3):
        z, o_prev, o = frames[i][:3, 2], frames[i][:3, 3], frames[i + 1][:3, 3]
        r = o - o_prev
        if ROWS[i][0] == "R":
            w_new = w + dq[i] * z
            dw = dw + ddq[i] * z + dq[i] * np.cross(w, z)
            w = w_new
            a = a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
        else:
            a = a + np.cross(dw, r) + np.cross(w, np.cross(w, r)) + ddq[i] * z \
                + 2 * dq[i] * np.cross(w, z)  # fmt: skip
        R = frames[i + 1][:3, :3]
        r_c = R @ COMS[i]
        a_c = a + np.cross(dw, r_c) + np.cross(w, np.cross(w, r_c))
        kinematic.append((w.copy(), dw.copy(), a_c, R @ TENSORS[i] @ R.T, o + r_c))
    tau = np.zeros(3)
    f_next, mu_next = np.zeros(3), np.zeros(3)
    for i in reversed(range(3)):
        w, dw, a_c, inertia, p_c = kinematic[i]
        z, o_prev, o = frames[i][:3, 2], frames[i][:3, 3], frames[i + 1][:3, 3]
        f = f_next + MASSES[i] * a_c
        mu = mu_next + np.cross(o - o_prev, f_next) + np.cross(p_c - o_prev, MASSES[i] * a_c) \
            + inertia @ dw + np.cross(w, inertia @ w)  # fmt: skip
        tau[i] = mu @ z if ROWS[i][0] == "R" else f @ z
        f_next, mu_next = f, mu
    return tau


def _zyz_analytical(J, R):
    """J_A = diag(I, T(φ)^-1) J with ZYZ angles (θ in (0, π)) of R."""
    theta = math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
    phi = math.atan2(R[1, 2], R[0, 2])
    T = np.array([[0, -math.sin(phi), math.cos(phi) * math.sin(theta)],
                  [0, math.cos(phi), math.sin(phi) * math.sin(theta)],
                  [1, 0, math.cos(theta)]])  # fmt: skip
    out = J.copy()
    out[3:] = np.linalg.solve(T, J[3:])
    return out


@pytest.fixture(scope="module")
def card_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("card") / "student3.toml"
    path.write_text(CARD)
    return path


def test_model_json_equals_a_hand_derivation_at_random_states(card_path, capsys):
    for _ in range(3):
        q = np.array([RNG.uniform(-2.5, 2.5), RNG.uniform(0.3, 2.5), RNG.uniform(0.02, 0.23)])
        dq = RNG.normal(size=3)
        status = cli.main(["model", "--robot", str(card_path), "--json", "--symbolic-budget",
                           "2", "--q=" + ",".join(repr(float(v)) for v in q),
                           "--dq=" + ",".join(repr(float(v)) for v in dq)])  # fmt: skip
        out = capsys.readouterr()
        assert status == 0, out.err
        sections = json.loads(out.out)
        np.testing.assert_allclose(sections["q"], q, atol=1e-12)
        zero = np.zeros(3)
        B = _mass_matrix(q)
        g = _newton_euler(q, zero, zero, G0)
        C_dq = _newton_euler(q, dq, zero, np.zeros(3))
        np.testing.assert_allclose(sections["rne"]["B"], B, atol=1e-9)
        np.testing.assert_allclose(sections["rne"]["g"], g, atol=1e-9)
        np.testing.assert_allclose(sections["rne"]["C_dq"], C_dq, atol=1e-9)
        # the two hand derivations agree with each other too: B from Newton-Euler columns
        B_ne = np.column_stack([_newton_euler(q, zero, e, np.zeros(3)) for e in np.eye(3)])
        np.testing.assert_allclose(B_ne, B, atol=1e-12)
        _, T_E = _chain(q)
        J = _jacobian(q, T_E[:3, 3], 3)
        got_J = sections["differential_kinematics"]["geometric_jacobian_at_q0"]
        np.testing.assert_allclose(got_J, J, atol=1e-9)
        got_JA = sections["differential_kinematics"]["analytical_jacobian_at_q0"]
        np.testing.assert_allclose(got_JA, _zyz_analytical(J, T_E[:3, :3]), atol=1e-9)
        assert np.abs(C_dq).max() > 1e-3  # the velocity is really used


def test_urdf_writes_the_card_inertias_exactly(card_path):
    card = cards.load_card(card_path)
    root = ET.fromstring(cards.card_to_urdf(card))
    for joint, mass, com, tensor in zip(card.joints, MASSES, COMS, (
            [0.021, 0.034, 0.027, 0.0021, -0.0013, 0.0032],
            [0.004, 0.019, 0.018, -0.0011, 0.0007, 0.0004],
            [0.0031, 0.0029, 0.0006, 0.0001, 0.0002, -0.0003])):  # fmt: skip
        inertial = root.find(f"link[@name='{joint.link.name}']/inertial")
        assert float(inertial.find("mass").get("value")) == mass
        origin = inertial.find("origin")
        assert [float(v) for v in origin.get("xyz").split()] == list(com)
        element = inertial.find("inertia")
        written = [float(element.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
        assert written == tensor  # the decimals the student wrote, not a round-off of them
    rpy = root.find("link[@name='link2']/inertial/origin").get("rpy")
    assert [float(v) for v in rpy.split()] == [0.3, -0.2, 0.5]


def test_model_prints_the_inertias_back(card_path, capsys):
    assert cli.main(["model", "--robot", str(card_path), "--json", "--symbolic-budget", "1"]) == 0
    bodies = json.loads(capsys.readouterr().out)["kinetic_energy"]["inertias"]
    assert [body["link"] for body in bodies] == ["link1", "link2", "link3"]
    for body, mass, com, tensor in zip(bodies, MASSES, COMS, TENSORS):
        assert body["mass"] == mass
        np.testing.assert_allclose(body["com"], com, atol=1e-12)
        np.testing.assert_allclose(body["inertia"], tensor, atol=1e-12)  # in the DH frame
    assert cli.main(["model", "--robot", str(card_path), "--symbolic-budget", "1"]) == 0
    text = capsys.readouterr().out
    assert "link1: m = 2.5 kg, centre of mass (0.01, -0.12, 0.02) m" in text
    assert "0.0021" in text and "-0.0013" in text


def test_solid_shapes_hollow_cylinder_and_sphere():
    data = tomllib.loads(CARD)
    data["joints"][0]["link"] = {"shape": "hollow_cylinder", "radius": 0.05,
                                 "inner_radius": 0.03, "length": 0.4, "axis": "y",
                                 "density": 2700}  # fmt: skip
    data["joints"][2]["link"] = {"shape": "sphere", "radius": 0.04, "mass": 0.9}
    card = cards.parse_card(data)
    tube, ball = card.joints[0].link, card.joints[2].link
    assert tube.mass == pytest.approx(2700 * math.pi * (0.05**2 - 0.03**2) * 0.4)
    m, r2 = tube.mass, 0.05**2 + 0.03**2
    across = m * (3 * r2 + 0.4**2) / 12
    np.testing.assert_allclose(cards.shape_inertia(tube), np.diag([across, m * r2 / 2, across]))
    np.testing.assert_allclose(cards.shape_inertia(ball), np.eye(3) * 0.4 * 0.9 * 0.04**2)
    root = ET.fromstring(cards.card_to_urdf(card))
    assert root.find("link[@name='link3']/visual/geometry/sphere").get("radius") == "0.04"


@pytest.mark.parametrize(
    ("inertia", "message"),
    [
        ([0.01, 0.01, 0.03, 0, 0, 0], "triangle inequality Ixx + Iyy >= Izz: 0.01 + 0.01 < 0.03"),
        ([0.01, 0.01, 0.01, 0.02, 0, 0], "not positive definite"),
        ([-0.01, 0.02, 0.02, 0, 0, 0], "not positive definite"),
        ([0.01, 0.01], "must be [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]"),
    ],
)
def test_non_physical_inertia_names_the_link_and_the_inequality(inertia, message):
    data = tomllib.loads(CARD)
    data["joints"][1]["link"]["inertia"] = inertia
    with pytest.raises(CardError, match=re.escape(message)) as error:
        cards.parse_card(data, "bad.toml")
    assert "joints[1].link" in str(error.value)
    if "inequality" in message or "definite" in message:
        assert "link 'link2'" in str(error.value)


def test_principal_triangle_inequality_with_products():
    # diagonal entries satisfy Ixx + Iyy >= Izz, but the principal moments do not
    values = [1.0, 1.0, 1.0, 0.0, 0.0, 0.9]  # principal moments 0.1, 1, 1.9: 0.1 + 1 < 1.9
    problem = cards.inertia_problem(values)
    assert problem is not None and "l1 + l2 >= l3" in problem
    assert cards.inertia_problem([0.02, 0.03, 0.025, 0.002, -0.001, 0.003]) is None


def test_card_without_masses_gives_its_kinematics(tmp_path, capsys):
    text = CARD
    for block in re.findall(r"\[joints\.link\]\n(?:[a-z_]+ = .*\n)+", CARD):
        text = text.replace(block, "[joints.link]\n")
    path = tmp_path / "kinematic.toml"
    path.write_text(text)
    card = cards.load_card(path)
    assert all(joint.link.mass == 0.0 for joint in card.joints)
    assert "<inertial>" not in cards.card_to_urdf(card)
    assert cli.main(["model", "--robot", str(path), "--json"]) == 0
    sections = json.loads(capsys.readouterr().out)
    assert sections["kinetic_energy"]["B"].startswith("not given")
    _, T_E = _chain(sections["q"])
    np.testing.assert_allclose(sections["inverse_kinematics"]["target"], T_E[:3, 3], atol=1e-9)
    with pytest.raises(cards.CardError, match=r"joints\[0\]\.link, .* need mass plus a shape"):
        robots.resolve_robot(path)  # named by the card's keys, not the URDF written from it
