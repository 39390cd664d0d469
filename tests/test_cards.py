"""Robot cards: parsing, the URDF they generate, and the robots of ``--robot``.

References: the hand-written urdf/ppp.urdf (for the PPP card), the card's own DH chain as an
independent numpy product of DH matrices (for every card), and the inertia of the solid shape
integrated numerically over a grid of its volume (for the closed forms).
"""

from __future__ import annotations

import math
import re
import sys

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import cards, dynamics, kinematics, robots
from ppp_pin.cards import CardError
from ppp_pin.errors import FrameNotFoundError, URDFError
from ppp_pin.robot import data_dir, load_robot

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

RNG = np.random.default_rng(14)
CARD_NAMES = ("ppp", "rrp", "rpr")

# A card that uses every option: base as xyz/rpy, ee as a DH row, a revolute joint with a
# non-zero a and alpha (pivot link), a cylinder along x, an explicit com and mass, gravity.
TEST_CARD = """
name = "test_rpr"
gravity = [0.0, -9.81, 0.0]
[base]
xyz = [0.1, -0.2, 0.3]
rpy = [0.3, "-pi/4", 1.0]
[ee]
theta = "pi/3"
alpha = 0.2
a = 0.05
d = 0.07
[[joints]]
name = "j1"
type = "revolute"
theta = 0.4
alpha = "-pi/2"
a = 0.2
d = 0.1
limits = [-2, 2]
effort = 10
[joints.link]
shape = "cylinder"
radius = 0.02
length = 0.2
axis = "x"
center = [-0.1, 0, 0]
mass = 1.5
com = [-0.08, 0.01, 0]
[[joints]]
name = "j2"
type = "prismatic"
theta = "pi/2"
alpha = 0.7
a = 0.1
d = 0.05
limits = [0, 0.3]
effort = 0
link = { shape = "box", size = [0.1, 0.04, 0.3], center = [0, 0, -0.15], density = 1000 }
[[joints]]
name = "j3"
type = "revolute"
theta = 0
alpha = 0
a = 0
d = 0.12
limits = [-3, 3]
effort = 2
[joints.link]
shape = "cylinder"
radius = 0.01
length = 0.1
axis = "y"
center = [0, 0.05, 0]
density = 7800
"""


def _card(name: str) -> cards.Card:
    return cards.load_card(data_dir() / f"{name}.toml")


@pytest.fixture(scope="module")
def test_card(tmp_path_factory) -> cards.Card:
    path = tmp_path_factory.mktemp("card") / "test_rpr.toml"
    path.write_text(TEST_CARD)
    return cards.load_card(path)


def _card_robot(card: cards.Card, tmp_path) -> object:
    path = tmp_path / f"{card.name}.urdf"
    path.write_text(cards.card_to_urdf(card))
    robot = load_robot(path)
    robot.model.gravity = pin.Motion(np.array(card.gravity), np.zeros(3))
    return robot


def _random_q(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return RNG.uniform(lower, upper)


def test_ppp_card_gives_the_hand_written_ppp(tmp_path):
    card = _card("ppp")
    from_card = _card_robot(card, tmp_path)
    reference = load_robot()
    for attribute in ("q_lower", "q_upper", "effort_limit"):
        np.testing.assert_allclose(getattr(from_card, attribute), getattr(reference, attribute))
    np.testing.assert_allclose(from_card.model.velocityLimit, reference.model.velocityLimit)
    assert from_card.joint_names == reference.joint_names
    for _ in range(20):
        q = _random_q(reference.q_lower, reference.q_upper)
        np.testing.assert_allclose(
            dynamics.mass_matrix(from_card, q), dynamics.mass_matrix(reference, q), atol=1e-12
        )
        np.testing.assert_allclose(
            dynamics.gravity(from_card, q), dynamics.gravity(reference, q), atol=1e-12
        )
        for frame in kinematics.PPP_DH_FRAMES.values():
            np.testing.assert_allclose(
                kinematics.forward(from_card, q, frame),
                kinematics.forward(reference, q, frame),
                atol=1e-12,
            )


@pytest.mark.parametrize("name", [*CARD_NAMES, "test"])
def test_card_urdf_frames_are_its_dh_frames(name, test_card, tmp_path):
    card = test_card if name == "test" else _card(name)
    robot = _card_robot(card, tmp_path)
    lower = np.array([j.lower for j in card.joints])
    upper = np.array([j.upper for j in card.joints])
    for _ in range(20):
        q = _random_q(lower, upper)
        # Independent of cards.card_dh_chain: the standard DH product written out here (the
        # one DH matrix, rotations.dh_transform, is checked against Rz Tz Tx Rx in
        # tests/test_kinematics.py).
        expected = {card.base.name: card.base.matrix}
        current = card.base.matrix
        for joint, value in zip(card.joints, q):
            theta = joint.theta + (value if joint.type == "revolute" else 0.0)
            d = joint.d + (value if joint.type == "prismatic" else 0.0)
            current = current @ kinematics.dh_transform(theta, joint.alpha, joint.a, d)
            expected[joint.link.name] = current
        expected[card.ee.name] = current @ card.ee.matrix
        chain = cards.card_dh_chain(card, q)
        for frame, T in expected.items():
            np.testing.assert_allclose(kinematics.forward(robot, q, frame), T, atol=1e-12)
            np.testing.assert_allclose(chain[frame], T, atol=1e-12)


def test_card_urdf_inertias_are_the_shapes(test_card, tmp_path):
    robot = _card_robot(test_card, tmp_path)
    for joint in test_card.joints:
        link = joint.link
        body = robot.model.inertias[robot.model.getJointId(joint.name)]
        # The body is the joint's frame; the link is the DH frame: compare in the DH frame.
        frame = robot.model.frames[robot.model.getFrameId(link.name)]
        inertia = frame.placement.inverse().act(body)
        assert inertia.mass == pytest.approx(link.mass)
        np.testing.assert_allclose(inertia.lever, link.com, atol=1e-12)
        np.testing.assert_allclose(inertia.inertia, cards.shape_inertia(link), atol=1e-12)


def _grid_inertia(inside, half: np.ndarray, mass: float, n: int = 60) -> np.ndarray:
    """∫ ρ (|r|² I − r rᵀ) dV by the midpoint rule on an n³ grid of the bounding box."""
    axes = [(np.arange(n) + 0.5) / n * 2 * h - h for h in half]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    points = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    points = points[inside(points)]
    weight = mass / len(points)
    r2 = np.sum(points**2, axis=1)
    return weight * (np.eye(3) * r2.sum() - points.T @ points)


def test_box_inertia_against_volume_integral(test_card):
    link = test_card.joints[1].link
    half = np.array(link.size) / 2
    numeric = _grid_inertia(lambda p: np.ones(len(p), bool), half, link.mass)
    np.testing.assert_allclose(cards.shape_inertia(link), numeric, rtol=1e-3, atol=1e-9)
    assert link.mass == pytest.approx(1000 * 0.1 * 0.04 * 0.3)  # density x volume


@pytest.mark.parametrize("index", [0, 2])
def test_cylinder_inertia_against_volume_integral(test_card, index):
    link = test_card.joints[index].link
    axis = "xyz".index(link.axis)
    half = np.full(3, link.radius)
    half[axis] = link.length / 2
    across = [i for i in range(3) if i != axis]

    def inside(p):
        return p[:, across[0]] ** 2 + p[:, across[1]] ** 2 <= link.radius**2

    numeric = _grid_inertia(inside, half, link.mass, n=120)
    np.testing.assert_allclose(cards.shape_inertia(link), numeric, rtol=2e-3, atol=1e-12)


def test_density_gives_mass_of_the_volume(test_card):
    link = test_card.joints[2].link
    assert link.mass == pytest.approx(7800 * math.pi * 0.01**2 * 0.1)


@pytest.mark.parametrize("name", ["rrp", "rpr"])
def test_shipped_urdf_is_the_cards(name):
    assert (data_dir() / f"{name}.urdf").read_text() == cards.card_to_urdf(_card(name))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("type = \"prismatic\"", "type = \"helical\""), "['revolute', 'prismatic']"),
        (("effort = 0\n", "effort = 0\nstiffness = 3\n"), "valid keys"),
        (("density = 1000", "mass = 2, density = 1000"), "exactly one of mass [kg] or density"),
        (("shape = \"box\"", "shape = \"torus\""), "'hollow_cylinder', 'sphere']"),
        (("axis = \"x\"", "axis = \"w\""), "['x', 'y', 'z']"),
        (("limits = [0, 0.3]", "limits = [0.3, 0]"), "lower < upper"),
        (("alpha = 0.7", "alpha = \"pi/zero\""), "multiple of pi"),
        (("name = \"j3\"", "name = \"j1\""), "unique"),
        (("[ee]", "[tool]"), "valid keys: ['name', 'description'"),
        (("effort = 2", "effort = -2"), ">= 0"),
    ],
)
def test_bad_card_names_the_key(edit, message):
    old, new = edit
    assert old in TEST_CARD
    with pytest.raises(CardError, match=re.escape(message)):
        cards.parse_card(tomllib.loads(TEST_CARD.replace(old, new, 1)), "bad.toml")


def test_angles_as_multiples_of_pi():
    data = tomllib.loads(TEST_CARD.replace('theta = "pi/2"', 'theta = "-3*pi/4"'))
    card = cards.parse_card(data)
    assert card.joints[1].theta == pytest.approx(-3 * np.pi / 4)
    assert card.base.matrix[:3, :3] == pytest.approx(cards.rpy_matrix([0.3, -np.pi / 4, 1.0]))


def test_unreadable_card_is_a_card_error(tmp_path):
    with pytest.raises(CardError, match="cannot read"):
        cards.load_card(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(CardError, match="not valid TOML"):
        cards.load_card(bad)


# --- resolve_robot ------------------------------------------------------------------------


def test_builtin_robots_resolve():
    expected = {"ppp": 3, "link1dof": 1, "rrp": 3, "rpr": 3, "ur5": 6, "panda": 7}
    assert list(robots.builtin_robots()) == list(expected)
    for name, nv in expected.items():
        robot = robots.resolve_robot(name)
        assert robot.nv == nv
        assert robot.ee_frame == robots.builtin_robots()[name].ee_frame


def test_default_is_the_ppp():
    robot = robots.resolve_robot()
    assert robot.urdf == load_robot().urdf and robot.ee_frame == "ee"


def test_card_path_resolves_with_its_gravity(test_card, tmp_path):
    robot = robots.resolve_robot(test_card.source)
    np.testing.assert_allclose(robot.model.gravity.linear, [0.0, -9.81, 0.0])
    assert robot.ee_frame == "ee"
    q = np.array([0.3, 0.1, -1.0])
    np.testing.assert_allclose(
        kinematics.forward(robot, q), cards.card_dh_chain(test_card, q)["ee"], atol=1e-12
    )
    # g = -J_com^T M g0 for the card's gravity, not Pinocchio's default (0, 0, -9.81).
    pin.centerOfMass(robot.model, robot.data, q)
    J_com = pin.jacobianCenterOfMass(robot.model, robot.data, q)
    mass = sum(j.link.mass for j in test_card.joints)
    np.testing.assert_allclose(
        dynamics.gravity(robot, q), -mass * J_com.T @ np.array([0.0, -9.81, 0.0]), atol=1e-10
    )


def test_urdf_without_ee_frame_takes_the_last_frame(tmp_path):
    text = (data_dir() / "rrp.urdf").read_text().replace('"ee"', '"tool"')
    path = tmp_path / "tool.urdf"
    path.write_text(text)
    assert robots.resolve_robot(path).ee_frame == "tool"
    assert robots.resolve_robot(path, ee="link2").ee_frame == "link2"


def test_bad_robot_specs():
    with pytest.raises(URDFError, match="built-in robots: ppp, link1dof, rrp"):
        robots.resolve_robot("scara")
    with pytest.raises(URDFError, match="not a built-in robot"):
        robots.resolve_robot("no/such/file.urdf")
    with pytest.raises(URDFError, match="NUL"):
        robots.resolve_robot("a\0b.urdf")
    with pytest.raises(URDFError):
        robots.resolve_robot("x" * 5000 + ".urdf")
    with pytest.raises(FrameNotFoundError, match="frames are"):
        robots.resolve_robot("rrp", ee="tool9")
    with pytest.raises(ValueError, match="built-in name"):
        robots.resolve_robot(5)


def test_readme_card_works(tmp_path):
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", readme, flags=re.S)
    assert blocks, "the README shows a robot card"
    path = tmp_path / "prr.toml"
    path.write_text(blocks[0])
    card = cards.load_card(path)
    robot = robots.resolve_robot(path)
    assert robot.joint_names == ["d1", "q2", "q3"]
    assert robot.effort_limit.tolist() == [100.0, 20.0, 10.0]
    q = np.array([0.1, 0.3, -0.5])
    np.testing.assert_allclose(
        kinematics.forward(robot, q), cards.card_dh_chain(card, q)["ee"], atol=1e-12
    )
    # the README's "fifteen assignments" commands: each experiment it names runs on the card
    # without touching a limit or saturating
    commands = re.findall(r"ppp-pin run ([a-z_ ]+?) --robot prr.toml", readme)
    assert commands, "the README runs experiments on its card"
    from ppp_pin import experiments

    for name in commands[0].split():
        result = experiments.run(name, robot=path)
        assert result.sim.limit_events == () and not result.sim.saturated, name


def test_ppp_card_gives_the_report_sections():
    from ppp_pin import modelinfo

    path = data_dir() / "ppp.toml"
    from_card = modelinfo.model_sections(robots.resolve_robot(path), card=robots.robot_card(path))
    reference = modelinfo.model_sections()
    assert from_card["robot"].pop("urdf") != reference["robot"].pop("urdf")
    # urdf/ppp.urdf writes the rotational inertias to 10 digits, the card's URDF to 12
    card_bodies = from_card["kinetic_energy"].pop("inertias")
    for body, written in zip(card_bodies, reference["kinetic_energy"].pop("inertias")):
        np.testing.assert_allclose(body.pop("inertia"), written.pop("inertia"), atol=1e-10)
        assert body == written
    assert from_card == reference
