"""The edges of a student's model: sympy checks skipped by the budget are shown as skipped
and the chain is derived once, merged bodies are labelled with their URDF links, a card
without masses is told its own keys (and without link tables gives its kinematics), B_A is
printed cancelled, --symbolic-budget bounds the PPP's derivation as any robot's, the card's
URDF header says where each inertia comes from, and the budget without fork() runs unbounded
with a note."""

from __future__ import annotations

import json

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ppp_pin import modelinfo, symbolic, verification
from ppp_pin.checks import crossed
from ppp_pin.robots import resolve_robot


def _no_second_derivation(*args, **kwargs):
    raise AssertionError("model_checks derived the chain a second time")


def test_verification_row_says_sympy_checks_were_skipped(monkeypatch):
    """A budget that runs out gives a visible 'skipped' row, neither a pass nor a failure,
    and the checks reuse the model sections' chain (no second derivation)."""
    robot = resolve_robot("rpr")
    chain: list = []
    modelinfo.model_sections(robot, symbolic_budget=0.01, chain_sink=chain)
    assert len(chain) == 1
    monkeypatch.setattr(symbolic, "derive_chain", _no_second_derivation)
    checks = crossed.model_checks(robot, chain[0], 0.01, derived=True)
    skipped = [c for c in checks if c.status == "skipped"]
    assert len(skipped) == 1
    assert skipped[0].evidence.startswith("skipped (symbolic budget of 0.01 s ran out: ")
    assert not any("sympy" in c.id and c.status == "pass" for c in checks)
    counts = verification.summarize(checks)
    assert counts["skipped"] == 1 and counts["fail"] == 0
    assert counts["pass"] == len(checks) - 1
    from ppp_pin.report.sections import verification_html
    from ppp_pin.report.style import summary_html

    assert '<span class="skipped">skipped</span>' in verification_html(checks, "rpr")
    assert "1 skipped" in summary_html(checks, counts, "", 0, 0.0, "rpr", 0)


def test_verification_reuses_the_sections_chain(monkeypatch):
    robot = resolve_robot("rrp")
    chain: list = []
    modelinfo.model_sections(robot, symbolic_budget=None, chain_sink=chain)
    monkeypatch.setattr(symbolic, "derive_chain", _no_second_derivation)
    checks = crossed.model_checks(robot, chain[0], None, derived=True)
    sympy_rows = {c.id: c.status for c in checks if "sympy" in c.id}
    assert {"2/B-sympy", "3.2/g-sympy", "3.1/C-sympy", "4/J_P-sympy"} <= set(sympy_rows)
    assert set(sympy_rows.values()) == {"pass"}


def test_model_labels_merged_bodies_with_their_urdf_links(capsys):
    """The Panda's last body is panda_link7 with its hand and fingers merged: the entry says
    so, and each URDF link's mass is the one the file (read here with ElementTree) gives."""
    import json
    import xml.etree.ElementTree as ET

    from ppp_pin import cli

    assert cli.main(["model", "--robot", "panda", "--json", "--symbolic-budget", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    root = ET.parse(out["robot"]["urdf"]).getroot()
    in_file = {link.get("name"): float(link.find("inertial/mass").get("value"))
               for link in root.findall("link") if link.find("inertial/mass") is not None}
    bodies = out["kinetic_energy"]["inertias"]
    for body in bodies:
        for part in body["urdf_links"]:
            assert part["mass"] == in_file[part["link"]]
        assert body["mass"] == pytest.approx(sum(p["mass"] for p in body["urdf_links"]))
    last = bodies[-1]
    assert last["joint"] == "panda_joint7"
    assert [p["link"] for p in last["urdf_links"]][:2] == ["panda_link7", "panda_hand"]
    assert last["link"] != "panda_link7"  # not labelled as the one URDF link
    assert out["kinetic_energy"]["links"][-1] == last["link"]
    single = bodies[0]
    assert single["link"] == "panda_link1" and single["mass"] == in_file["panda_link1"]
    assert cli.main(["model", "--robot", "panda", "--symbolic-budget", "1"]) == 0
    text = capsys.readouterr().out
    assert f"panda_link7 {in_file['panda_link7']:g} kg + panda_hand" in text


_JOINT = '[[joints]]\nname = "{name}"\ntype = "revolute"\na = {a}\nlimits = [-3, 3]\n{link}\n'


def _two_r(link1: str, link2: str) -> str:
    """A planar 2R card (a1 = 0.3 m, a2 = 0.2 m) with the given [joints.link] tables."""
    return ('name = "nm"\n' + _JOINT.format(name="q1", a=0.3, link=link1)
            + _JOINT.format(name="q2", a=0.2, link=link2))  # fmt: skip
_MASS = '[joints.link]\nshape = "box"\nsize = [0.3, 0.04, 0.04]\nmass = 1.5'


@pytest.mark.parametrize(("link1", "link2", "keys"), [
    ("[joints.link]", "[joints.link]", "joints[0].link, joints[1].link need mass"),
    (_MASS, "[joints.link]", "joints[1].link needs mass plus a shape or an inertia"),
])  # fmt: skip
def test_a_card_without_masses_is_told_its_own_keys(tmp_path, capsys, link1, link2, keys):
    from ppp_pin import cli

    card = tmp_path / "nm.toml"
    card.write_text(_two_r(link1, link2))
    assert cli.main(["run", "joint_pd_gravity", "--robot", str(card), "--out",
                     str(tmp_path / "out")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert keys in err
    assert ".urdf" not in err and "_pivot" not in err and "<inertial>" not in err


def test_a_week1_card_without_link_tables_gives_its_kinematics(tmp_path, capsys):
    """No [joints.link] at all: the card loads, `model` prints the kinematics (checked
    against the planar 2R's hand-written forward kinematics) and says why there is no B."""
    import json

    from ppp_pin import cli

    card = tmp_path / "week1.toml"
    card.write_text(_two_r("", ""))
    q1, q2 = 0.4, -0.7
    assert cli.main(["model", "--robot", str(card), "--json", "--symbolic-budget", "3",
                     f"--q={q1},{q2}"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    T = np.array(out["direct_kinematics"]["at_q0_pinocchio"]["B_T_E"])
    expected = [0.3 * np.cos(q1) + 0.2 * np.cos(q1 + q2),
                0.3 * np.sin(q1) + 0.2 * np.sin(q1 + q2), 0.0]  # fmt: skip
    np.testing.assert_allclose(T[:3, 3], expected, atol=1e-9)
    assert "joints[0].link, joints[1].link need mass" in out["kinetic_energy"]["B"]


def test_symbolic_b_a_is_cancelled_and_equals_the_numeric_b_a(capsys):
    """rpr's B_A[2,2] = (2.09788 cos²q3 − 2.09788 cos⁴q3)/(sin²q3 cos²q3) prints as 2.09788;
    every printed entry (6 digits) equals the general formula's B_A at random q."""
    import json

    import sympy as sp

    from ppp_pin import cli, dynamics

    assert cli.main(["model", "--robot", "rpr", "--json", "--symbolic-budget", "60"]) == 0
    sections = json.loads(capsys.readouterr().out)
    printed = sections["operational_space"]["B_A"]
    assert sp.sympify(printed[2][2]).is_Number, printed[2][2]
    robot = resolve_robot("rpr")
    names = [sp.Symbol(n) for n in robot.joint_names]
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(8):
        q = rng.uniform(np.maximum(robot.q_lower, -3), np.minimum(robot.q_upper, 3))
        if abs(np.sin(q[2])) < 0.2 or abs(np.cos(q[2])) < 0.2:
            continue  # J_A near-singular: the formula is ill-conditioned there
        values = dict(zip(names, q))
        B_A = np.array([[float(sp.sympify(e).subs(values)) if isinstance(e, str) else e
                         for e in row] for row in printed])  # fmt: skip
        expected = dynamics.operational_space(robot, q, np.zeros(3)).B_A
        np.testing.assert_allclose(B_A, expected, rtol=1e-4, atol=1e-5)
        checked += 1
    assert checked >= 3


@pytest.mark.parametrize("robot", [[], ["--robot", "ppp"]])
def test_symbolic_budget_bounds_the_ppp_as_any_robot(capsys, robot):
    """One derivation for every robot: the budget bounds the PPP's too, it is not ignored."""
    from ppp_pin import cli

    assert cli.main(["model", *robot, "--symbolic-budget", "0.001", "--json"]) == 0
    sections = json.loads(capsys.readouterr().out)
    assert "kinematics" in sections["robot"]["symbolic_skipped"]  # 1 ms: not even the FK
    assert "budget of 0.001 s" in sections["direct_kinematics"]["symbolic"]
    np.testing.assert_allclose(sections["rne"]["B"], np.diag([7.76, 4.88, 2.0]), atol=1e-12)
    assert cli.main(["model", *robot, "--symbolic-budget", "inf", "--json"]) == 0
    sections = json.loads(capsys.readouterr().out)
    assert sections["robot"]["symbolic_skipped"] == {}
    assert sections["lagrangian"]["B"] == [[7.76, 0.0, 0.0], [0.0, 4.88, 0.0], [0.0, 0.0, 2.0]]


def test_urdf_header_says_where_each_inertia_comes_from():
    from ppp_pin import cards

    text = _two_r('[joints.link]\nmass = 1.2\ninertia = [0.01, 0.02, 0.025, 0.001, 0, 0]\n'
                  'inertia_rpy = [0, 0, 0.5]', _MASS)  # fmt: skip
    urdf = cards.card_to_urdf(cards.parse_card(tomllib.loads(text)))
    header = urdf[: urdf.index("<robot")]
    assert "link1: the card's inertia tensor, in the frame rpy 0 0 0.5 rad." in header
    assert "link2: a solid box about its centre." in header
    assert "solid shapes" not in header  # the old line, untrue for link1
    week1 = cards.card_to_urdf(cards.parse_card(tomllib.loads(_two_r("", ""))))
    assert "link1: none (no mass: kinematics only)." in week1


def test_budget_without_fork_runs_unbounded_with_a_note(monkeypatch):
    """Where multiprocessing has no 'fork' (Windows), the budget cannot be applied: the
    derivation runs in-process, whole, and the model sections say so in one line."""
    import multiprocessing

    real = multiprocessing.get_context

    def no_fork(method=None):
        if method == "fork":
            raise ValueError("cannot find context for 'fork'")
        return real(method)

    monkeypatch.setattr(multiprocessing, "get_context", no_fork)
    robot = resolve_robot("rrp")
    sink: list = []  # 0.001 s: far too short for the derivation in a child
    line = modelinfo.model_sections(robot, symbolic_budget=0.001, chain_sink=sink)["robot"][
        "symbolic"]  # fmt: skip
    chain = sink[0]
    assert chain.C is not None and not chain.skipped
    assert chain.notes[0].startswith("the symbolic budget of 0.001 s is not applied")
    assert "no fork()" in line and "within" not in line and "\n" not in line
    with pytest.raises(Exception, match="seconds > 0"):
        symbolic.derive_chain(robot, {}, budget=-1.0)
