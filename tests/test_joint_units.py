"""On every robot, `show`, `list`, the scopes and the page speak the robot's own joints (issue 26):
a revolute joint's set point in rad and its gain in N m/rad, a prismatic one's in m and N/m,
under the robot's joint names; `list --robot R` lists what runs on R.

The joint types and the units of each type are written out here; the types are checked against
the URDF read by yourdfpy (not Pinocchio, which the package reads them with).
"""

from __future__ import annotations

import html
import re

import matplotlib
import pytest

from ppp_pin import experiments, modelinfo, robots
from ppp_pin.cli import main
from ppp_pin.report import model_page

matplotlib.use("Agg")

yourdfpy = pytest.importorskip("yourdfpy")

P, R = "prismatic", "revolute"
#: The moving joints of each robot as the package loads it (the Panda's fingers are locked).
JOINTS: dict[str, dict[str, str]] = {
    "ppp": {"d1": P, "d2": P, "d3": P},
    "rrp": {"q1": R, "q2": R, "d3": P},
    "rpr": {"q1": R, "d2": P, "q3": R},
    "ur5": {
        "shoulder_pan_joint": R, "shoulder_lift_joint": R, "elbow_joint": R,
        "wrist_1_joint": R, "wrist_2_joint": R, "wrist_3_joint": R,
    },
    "panda": {f"panda_joint{i}": R for i in range(1, 8)},
}  # fmt: skip
UNITS = {
    P: {"position": "m", "effort": "N", "stiffness": "N/m", "damping": "N s/m"},
    R: {"position": "rad", "effort": "N m", "stiffness": "N m/rad", "damping": "N m s/rad"},
}
ROBOTS = list(JOINTS)
ARM_EXPERIMENTS = ("ur5_", "panda_")


def _unit(robot: str, quantity: str) -> str:
    """The unit column `show` should print: one unit, or one per joint where they differ."""
    units = [UNITS[kind][quantity] for kind in JOINTS[robot].values()]
    return units[0] if len(set(units)) == 1 else ", ".join(units)


def _urdf(robot: str):
    path = robots.resolve_robot(robot).urdf
    return yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)


def _on(robot: str) -> list[str]:
    return [] if robot == "ppp" else ["--robot", robot]


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_joint_types_written_here_are_the_urdfs(robot):
    types = {joint.name: joint.type for joint in _urdf(robot).robot.joints}
    assert {name: types[name] for name in JOINTS[robot]} == JOINTS[robot]
    assert robots.resolve_robot(robot).joint_names == list(JOINTS[robot])


def _show(capsys, *argv: str) -> dict[str, list[str]]:
    """`ppp-pin show` as {key: [default, unit, meaning]}."""
    assert main(["show", *argv]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines()[4:]:
        key, default, unit, meaning = re.split(r"\s{2,}", line, maxsplit=3)
        rows[key] = [default, unit, meaning]
    return rows


@pytest.mark.parametrize("robot", ROBOTS)
def test_show_gives_joint_quantities_in_the_robots_units_and_names(capsys, robot):
    names = ", ".join(JOINTS[robot])
    rows = _show(capsys, "joint_pd_gravity", *_on(robot))
    expected = {"q_d": "position", "Kp": "stiffness", "Kd": "damping", "torque_limit": "effort"}
    for key, quantity in expected.items():
        assert rows[key][1] == _unit(robot, quantity), (key, rows[key])
    assert rows["q_d"][2].endswith(f"({names})")
    if robot != "ppp":  # a derived set-up: its start, and the sine's amplitude and offset
        assert rows["q_start"][1] == _unit(robot, "position") and names in rows["q_start"][2]
        sine = _show(capsys, "joint_pd_sine", "--robot", robot)
        assert sine["amplitude"][1] == sine["offset"][1] == _unit(robot, "position")
        adaptive = _show(capsys, "adaptive_ppp", "--robot", robot)
        assert adaptive["KD"][1] == _unit(robot, "damping")
    if robot in ("ur5", "panda"):  # the arms' own experiments
        rows = _show(capsys, f"{robot}_operational_inverse_dynamics")
        assert rows["q0"][1] == "rad" and rows["q0"][2].endswith(f"({names})")


def _listed(capsys, *argv: str) -> tuple[dict[str, str], list[str]]:
    assert main(["list", *argv]) == 0
    rows, notes = {}, []
    for line in capsys.readouterr().out.splitlines():
        if line.startswith("("):
            notes.append(line)
        else:
            name, _section, _fig, rest = line.split(None, 3)
            rows[name] = re.split(r"\s{2,}", rest.strip(), maxsplit=1)[-1]
    return rows, notes


@pytest.mark.parametrize("robot", ROBOTS)
def test_list_lists_what_runs_on_the_robot_and_says_where_the_rest_runs(capsys, robot):
    every = experiments.names()
    rows, notes = _listed(capsys, *_on(robot))
    if robot == "ppp":  # the whole catalogue, as the report writes its titles
        assert list(rows) == list(every) and not notes
        assert rows["compliance_contact"] == "Compliance control in contact (rest 0.4 m)"
        return
    own = [n for n in every if not n.startswith(ARM_EXPERIMENTS) or n.startswith(f"{robot}_")]
    assert list(rows) == own
    elsewhere = [n for n in every if n not in own]
    assert elsewhere and all(any(n in note for note in notes) for n in elsewhere)
    for home in {n.split("_")[0] for n in elsewhere}:
        assert any(f"the {home} only" in note for note in notes)
    for name, title in rows.items():
        if not name.startswith(ARM_EXPERIMENTS):  # a set-up derived for the robot
            assert "PPP" not in title and "rest" not in title and "1-DoF" not in title, title
            assert title.endswith(f"on {robot}") or f"of {robot}" in title, title
    # the adaptive experiments keep their names; on another robot both run the one set-up
    # derived for it, and their titles say so
    adaptive = f"Slotine-Li adaptive control of {robot}"
    assert rows["adaptive_1dof"] == rows["adaptive_ppp"] == adaptive


@pytest.mark.parametrize("robot", ROBOTS)
def test_scopes_label_each_joint_with_its_name_and_unit(robot):
    result = experiments.run("joint_pd_gravity", robot=None if robot == "ppp" else robot,
                             duration=0.02)  # fmt: skip
    labels = [axis.get_ylabel() for axis in result.plot().axes if axis.get_ylabel()]
    kinds = list(JOINTS[robot].values())
    positions = [f"{name} [{UNITS[kind]['position']}]" for name, kind in JOINTS[robot].items()]
    torques = [f"τ{i} [{UNITS[kind]['effort']}]" for i, kind in enumerate(kinds, start=1)]
    assert labels == positions + torques
    title = "Joint-space PD with gravity compensation"
    assert result.title == (title if robot == "ppp" else f"{title} on {robot}")
    columns = list(result.to_pandas().columns)
    for name, kind in JOINTS[robot].items():
        assert f"q[{name}] [{UNITS[kind]['position']}]" in columns
        assert f"tau[{name}] [{UNITS[kind]['effort']}]" in columns


@pytest.mark.parametrize("robot", ["rrp", "ur5", "panda"])  # ppp, rpr: tests of whole pages
def test_page_gives_joint_limits_in_the_joints_units(robot):
    urdf = {joint.name: joint for joint in _urdf(robot).robot.joints}
    kinds = set(JOINTS[robot].values())
    parts = []
    for name, kind in JOINTS[robot].items():
        limit = urdf[name].limit
        unit = "" if len(kinds) == 1 else f" {UNITS[kind]['position']}"
        parts.append(f"{name} in [{limit.lower:g}, {limit.upper:g}]{unit}")
    uniform = {UNITS[kind]["position"] for kind in kinds}
    head = f"joint limits [{uniform.pop()}]" if len(kinds) == 1 else "joint limits"
    loaded = robots.resolve_robot(robot)
    sections = modelinfo.model_sections(loaded, card=robots.robot_card(robot))
    page = html.unescape(model_page.model_html(sections)).lower()
    assert f"{head}: {', '.join(parts)}".lower() in page
    assert "[m]:" not in page or kinds == {P}


def test_list_names_the_families_a_robot_does_not_fit_with_the_reason(capsys):
    """The 1-DoF link has no 3-D position task: its list holds the joint-space families and
    says why the operational-space ones are not there."""
    rows, notes = _listed(capsys, "--robot", "link1dof")
    operational = [n for n in experiments.names() if n.startswith(
        ("operational", "compliance", "impedance", "admittance", "force", "parallel"))]
    assert not set(operational) & set(rows) and "joint_pd_gravity" in rows
    (why,) = [note for note in notes if operational[0] in note]
    assert all(name in why for name in operational) and "nv = 1" in why
