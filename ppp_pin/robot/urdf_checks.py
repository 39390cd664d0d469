"""The refusals of URDFs ppp-pin cannot build or simulate, each naming the fault and the mend.

:func:`check_urdf_file` checks what urdfdom needs of the file (well-formed XML, links, joints
of known types, finite numbers, non-zero axes, lower <= upper, one tree without loops);
:func:`check_mechanics` what the dynamics need (a fixed base, one serial chain of moving
joints, mass on every moving subtree, physical inertias: principal moments >= 0 within the
triangle inequality); :func:`with_default_limits` fills the ``<limit>`` attributes urdfdom
requires. :func:`ppp_pin.robot.load_robot` runs them on every file it builds.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin.errors import URDFError

__all__ = ["check_mechanics", "check_urdf_file", "few", "with_default_limits"]

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


_MOVING = ("revolute", "continuous", "prismatic")


def _numbers(text: str | None, count: int, what: str, path: Path) -> None:
    """Raise URDFError unless ``text`` holds ``count`` finite numbers."""
    try:
        values = [float(token) for token in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise URDFError(f"URDF file {path}: {what} must be {count} finite number(s), got {text!r}")


def check_urdf_file(path: Path) -> None:
    """Check the structure urdfdom needs, so that a bad file gets a message naming the fault."""
    if not path.is_file():
        raise URDFError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(f"URDF file {path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise URDFError(f"URDF file {path} has root <{root.tag}>, expected <robot>")
    if root.find("link") is None:
        raise URDFError(f"URDF file {path} has no <link>")
    links = {link.get("name") for link in root.findall("link")}
    for link in root.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        mass_text = None if mass is None else mass.get("value")
        _numbers(mass_text, 1, f"link {name!r} mass", path)
        if float(str(mass_text)) < 0.0:
            raise URDFError(
                f"URDF file {path}: link {name!r} mass must be >= 0 [kg], got {mass_text}"
            )
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                _numbers(inertia.get(key, "0"), 1, f"link {name!r} inertia {key}", path)
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind not in _JOINT_TYPES:
            raise URDFError(
                f"URDF file {path}: joint {name!r} has type {kind!r}; valid: {list(_JOINT_TYPES)}"
            )
        for tag in ("parent", "child"):
            element = joint.find(tag)
            link = None if element is None else element.get("link")
            if link not in links:
                raise URDFError(
                    f"URDF file {path}: joint {name!r} {tag} link {link!r} is not a <link> "
                    f"of the file; links are {sorted(links)}"
                )
        if kind in ("revolute", "prismatic") and joint.find("limit") is None:
            raise URDFError(f"URDF file {path}: {kind} joint {name!r} has no <limit>")
        origin = joint.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                _numbers(origin.get(key, "0 0 0"), 3, f"joint {name!r} origin {key}", path)
        _check_joint_axis_and_limits(joint, path)
    _check_tree(root, links, path)


def _check_joint_axis_and_limits(joint: ET.Element, path: Path) -> None:
    """A moving joint needs a non-zero axis and limits with lower <= upper."""
    name, kind = joint.get("name"), joint.get("type")
    if kind not in ("revolute", "continuous", "prismatic"):
        return
    axis = joint.find("axis")
    if axis is not None:
        text = axis.get("xyz", "1 0 0")
        _numbers(text, 3, f"joint {name!r} axis xyz", path)
        if not any(float(token) for token in text.split()):
            raise URDFError(f"URDF file {path}: joint {name!r} has a zero axis {text!r}")
    limit = joint.find("limit")
    if limit is None:
        return
    bounds = {}
    for key in ("lower", "upper", "effort", "velocity"):
        if limit.get(key) is not None:
            _numbers(limit.get(key), 1, f"joint {name!r} limit {key}", path)
            bounds[key] = float(limit.get(key))
    if kind != "continuous" and bounds.get("lower", 0.0) > bounds.get("upper", 0.0):
        raise URDFError(
            f"URDF file {path}: joint {name!r} has limit lower={bounds.get('lower', 0.0):g} "
            f"> upper={bounds.get('upper', 0.0):g}"
        )
    for key in ("effort", "velocity"):
        if bounds.get(key, 0.0) < 0.0:
            raise URDFError(
                f"URDF file {path}: joint {name!r} limit {key} must be >= 0, got {bounds[key]:g}"
            )


def _check_tree(root: ET.Element, links: set[str | None], path: Path) -> None:
    """The links must form one tree: one root, each other link the child of exactly one joint."""
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        child = str(joint.find("child").get("link"))  # type: ignore[union-attr]  # checked above
        parent = str(joint.find("parent").get("link"))  # type: ignore[union-attr]
        if child in parent_of:
            raise URDFError(
                f"URDF file {path}: link {child!r} is the child of two joints; "
                "a URDF must be a tree (closed kinematic loops are not supported)"
            )
        parent_of[child] = parent
    roots = sorted(str(link) for link in links if link not in parent_of)
    if len(roots) != 1:
        raise URDFError(
            f"URDF file {path}: the links must form one tree with one root link, "
            f"found root links {roots}"
        )
    checked: set[str] = set()  # links whose way up ends at the root: each is walked once
    for link in parent_of:
        chain, seen = [link], {link}
        while chain[-1] in parent_of and chain[-1] not in checked:
            chain.append(parent_of[chain[-1]])
            if chain[-1] in seen:
                loop = chain[chain.index(chain[-1]):]
                raise URDFError(
                    f"URDF file {path}: the joints form a loop through {few(loop)}"
                )
            seen.add(chain[-1])
        checked.update(chain)


def few(names: Sequence[Any], shown: int = 12) -> str:
    """A list of names as text, the first ``shown`` of a long one and how many more."""
    names = list(names)
    if len(names) <= shown:
        return str(names)
    return f"{names[:shown]} ... and {len(names) - shown} more ({len(names)} in all)"


def _inertia_matrix(inertia: ET.Element | None) -> np.ndarray:
    if inertia is None:
        return np.zeros((3, 3))
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    value = {key: float(inertia.get(key, "0")) for key in keys}
    return np.array(
        [
            [value["ixx"], value["ixy"], value["ixz"]],
            [value["ixy"], value["iyy"], value["iyz"]],
            [value["ixz"], value["iyz"], value["izz"]],
        ]
    )


def _link_mass(link: ET.Element) -> float:
    mass = link.find("inertial/mass")
    return 0.0 if mass is None else float(mass.get("value", "0"))


def _check_inertia(link: ET.Element, path: Path) -> None:
    """The rotational inertia must be physical: principal moments λ ≥ 0 and, for a rigid body,
    each at most the sum of the other two (λ1 ≤ λ2 + λ3, the triangle inequality)."""
    name = link.get("name")
    moments = np.linalg.eigvalsh(_inertia_matrix(link.find("inertial/inertia")))
    tol = 1e-6 * max(float(np.abs(moments).max()), 1e-12)
    problem = None
    if moments.min() < -tol:
        problem = "has a negative principal moment"
    elif moments[2] > moments[0] + moments[1] + tol:
        problem = "violates the triangle inequality (largest > sum of the other two)"
    if problem:
        raise URDFError(
            f"URDF file {path}: link {name!r} has a non-physical inertia: its principal moments "
            f"{[float(f'{m:.6g}') for m in moments]} kg m^2 {problem}; give the <inertia> "
            "(ixx ... izz) of a rigid body about its centre of mass, e.g. a box's "
            "m/12 (b^2 + c^2), ..."
        )


def with_default_limits(path: Path) -> str | None:
    """The URDF text with ``effort="0"`` / ``velocity="0"`` added where a joint's ``<limit>``
    lacks them (urdfdom refuses such a file; hand-written ones often are so), or None when
    nothing is missing. Effort 0 then means "no limit given" (:attr:`Robot.effort_limit`)."""
    tree = ET.parse(path)
    changed = False
    for limit in tree.getroot().iter("limit"):
        for key in ("effort", "velocity"):
            if limit.get(key) is None:
                limit.set(key, "0")
                changed = True
    return ET.tostring(tree.getroot(), encoding="unicode") if changed else None


def check_mechanics(path: Path, locked: Sequence[str], masses: bool = True) -> None:
    """What the dynamics need beyond a well-formed file: a fixed base, one serial chain of
    moving joints (fixed branches such as sensor frames are fine), at least one moving joint,
    mass on everything a joint moves (unless ``masses`` is False: kinematics only) and
    physical inertias. ``locked`` joints count as fixed."""
    root = ET.parse(path).getroot()
    links = {str(link.get("name")): link for link in root.findall("link")}
    children: dict[str, list[ET.Element]] = {}
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in ("floating", "planar"):
            raise URDFError(
                f"URDF file {path}: joint {name!r} is {kind!r}: a {kind} base is not supported "
                "(ppp-pin simulates fixed-base robots); make it a 'fixed' joint or remove it"
            )
        children.setdefault(str(joint.find("parent").get("link")), []).append(joint)  # type: ignore[union-attr]
        mimic = joint.find("mimic")
        if mimic is not None and kind in _MOVING and name not in locked:
            raise URDFError(
                f"URDF file {path}: joint {name!r} mimics joint {mimic.get('joint')!r} "
                "(<mimic>): ppp-pin does not model coupled joints, and would otherwise move "
                "and control it on its own; remove its <mimic> to make it an independent "
                f"joint, or lock it (locked_joints=[{name!r}])"
            )

    def moving(joint: ET.Element) -> bool:
        return joint.get("type") in _MOVING and joint.get("name") not in locked

    def child(joint: ET.Element) -> str:
        return str(joint.find("child").get("link"))  # type: ignore[union-attr]

    def subtree(link: str) -> list[str]:
        found, stack = [], [link]
        while stack:
            found.append(stack.pop())
            stack.extend(child(j) for j in children.get(found[-1], []))
        return found

    # below[link]: (a moving joint below it, the mass of it and its subtree), each link once
    below: dict[str, tuple[bool, float]] = {}
    children_links = {child(j) for joints in children.values() for j in joints}
    roots = [link for link in links if link not in children_links]  # one: _check_tree
    for link in reversed([name for root in roots for name in subtree(root)]):
        joints = children.get(link, [])
        below[link] = (
            any(moving(j) or below[child(j)][0] for j in joints),
            _link_mass(links[link]) + sum(below[child(j)][1] for j in joints),
        )

    def has_moving(link: str) -> bool:
        return below[link][0]

    moving_joints = [j for js in children.values() for j in js if moving(j)]
    if not moving_joints:
        raise URDFError(
            f"URDF file {path} has no moving joint (revolute, continuous or prismatic"
            + (f", after locking {list(locked)}" if locked else "")
            + "): there is nothing to move or control"
        )
    for parent, joints in children.items():
        branches = [j for j in joints if moving(j) or has_moving(child(j))]
        if len(branches) > 1:
            raise URDFError(
                f"URDF file {path}: link {parent!r} branches into {len(branches)} chains of moving "
                f"joints (through joints {[j.get('name') for j in branches]}), so the robot has "
                "several end effectors; ppp-pin needs one serial chain: lock the joints of the "
                "other branches (locked_joints=[...]) or remove them (branches of fixed joints, "
                "such as sensor frames, are fine)"
            )
    for link in links.values():
        if link.find("inertial") is not None:
            _check_inertia(link, path)
    for joint in moving_joints if masses else []:
        if below[child(joint)][1] <= 0.0:
            moved = few(subtree(child(joint)))
            raise URDFError(
                f"URDF file {path}: joint {joint.get('name')!r} moves links {moved} and none has "
                f"mass, so its dynamics are undefined (B(q) is singular); add an <inertial> with "
                f"<mass value='...'/> > 0 and an <inertia> to link {child(joint)!r}"
            )
