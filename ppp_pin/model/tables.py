"""The tables of report sections 1.2 and 2.1 of any serial robot, as plain JSON data.

Section 1.2 is the robot card's DH table (:func:`card_rows`), or the URDF's joint table for a
robot without a card (:func:`urdf_rows`); :func:`frame_keys` names the frames of section 1.3
after them (B_T_0 ... B_T_E). Section 2.1's bodies (:func:`inertias`) are read back from the
Pinocchio model: mass, centre of mass and inertia in each body's link frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppp_pin.errors import URDFError
from ppp_pin.robot import Robot
from ppp_pin.robot.cards import Card

__all__ = ["angle_text", "card_rows", "dynamics_reason", "frame_keys", "inertias", "limits",
           "number", "numeric", "urdf_rows"]  # fmt: skip


def number(value: float) -> float:
    """A float for JSON with round-off (1e-17, -0.0) removed."""
    return round(float(value), 12) + 0.0


def numeric(array: Any) -> Any:
    """A numpy array as nested lists of clean floats."""
    array = np.asarray(array, dtype=float)
    if array.ndim == 0:
        return number(array)
    return [numeric(row) for row in array]


def angle_text(value: float) -> str:
    """An angle [rad] as the report writes it: ``pi/2``, ``-pi``, else 6 digits."""
    ratio = value / (np.pi / 2)
    if abs(ratio - round(ratio)) < 1e-12:
        k = round(ratio)
        return {0: "0", 1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi"}.get(k, f"{k}*pi/2")
    return f"{value:.6g}"


def _ee_is_last(card: Card) -> bool:
    """The end effector is the last joint's frame (no ``[ee]`` offset): that frame is E."""
    return card.ee.dh is None and np.array_equal(card.ee.matrix, np.eye(4))


def card_rows(card: Card) -> list[dict[str, Any]]:
    """The card's DH table: rows B-0 (a DH ``[base]``), one per joint, n-E (a DH ``[ee]``),
    each with ``frames``, θ, α, a [m], d [m] and their texts; without an ``[ee]`` offset the
    last joint's frame is E (the report's Table 1: B-0, 0-1, 1-2, 2-E)."""

    def row(frames: str, theta: float, alpha: float, a: float, d: float, joint: str | None,
            kind: str | None) -> dict[str, Any]:  # fmt: skip
        theta_text, d_text = angle_text(theta), f"{d:g}"
        if kind == "revolute":
            theta_text = joint if theta == 0 else f"{joint} + {angle_text(theta)}"
        elif kind == "prismatic":
            d_text = joint if d == 0 else f"{joint} {'+' if d >= 0 else '-'} {abs(d):g}"
        return {
            "frames": frames,
            "theta": float(theta),
            "theta_text": theta_text,
            "alpha": float(alpha),
            "alpha_text": angle_text(alpha),
            "a": number(a),
            "d": number(d),
            "d_text": d_text,
            "joint": joint,
            "type": kind or "fixed",
        }

    rows = []
    if card.base.dh is not None:
        rows.append(row("B-0", *card.base.dh, None, None))
    n = len(card.joints)
    last = "E" if _ee_is_last(card) else str(n)
    for index, joint in enumerate(card.joints):
        after = last if index == n - 1 else str(index + 1)
        rows.append(row(f"{index}-{after}", joint.theta, joint.alpha, joint.a, joint.d,
                        joint.name, joint.type))  # fmt: skip
    if card.ee.dh is not None:
        rows.append(row(f"{n}-E", *card.ee.dh, None, None))
    return rows


def urdf_rows(robot: Robot) -> list[dict[str, Any]]:
    """The URDF's joint table: each joint's type, parent and child, origin and axis."""
    import xml.etree.ElementTree as ET

    rows = []
    for joint in ET.parse(robot.urdf).getroot().findall("joint"):
        origin = joint.find("origin")
        axis = joint.find("axis")
        rows.append(
            {
                "joint": joint.get("name"),
                "type": "locked" if joint.get("name") in robot.locked_joints else joint.get("type"),
                "parent": joint.find("parent").get("link"),  # type: ignore[union-attr]
                "child": joint.find("child").get("link"),  # type: ignore[union-attr]
                "xyz": origin.get("xyz", "0 0 0") if origin is not None else "0 0 0",
                "rpy": origin.get("rpy", "0 0 0") if origin is not None else "0 0 0",
                "axis": axis.get("xyz", "1 0 0") if axis is not None else "",
            }
        )
    return rows


def frame_keys(robot: Robot, card: Card | None) -> dict[str, str]:
    """Output key to frame: B_T_0 ... B_T_n for a card's DH frames, the last joint's B_T_E
    when the end effector is its frame (as :func:`card_rows` names them), B_T_E; for a URDF
    the body frame of each moving joint (B_T_<link>) and the end effector (B_T_E)."""
    model = robot.model
    if card is not None and all(model.existFrame(j.link.name) for j in card.joints):
        joints = card.joints[:-1] if _ee_is_last(card) else card.joints
        keys = {"B_T_0": card.base.name}
        keys.update({f"B_T_{i + 1}": j.link.name for i, j in enumerate(joints)})
        keys["B_T_E"] = robot.ee_frame
        return {key: frame for key, frame in keys.items() if model.existFrame(frame)}
    keys = {}
    for j in range(1, model.njoints):
        body = _body_frame(robot, j)
        if body is not None:
            keys[f"B_T_{body}"] = body
    keys["B_T_E"] = robot.ee_frame
    return keys


def _urdf_masses(robot: Robot) -> dict[str, float]:
    """Each URDF link's ``<inertial><mass>`` [kg] as the file gives it (links with mass)."""
    import xml.etree.ElementTree as ET

    massive = {}
    for link in ET.parse(robot.urdf).getroot().findall("link"):
        mass = link.find("inertial/mass")
        if mass is not None and float(mass.get("value", "0")) > 0.0:
            massive[link.get("name")] = float(mass.get("value"))
    return massive


def _body_links(robot: Robot, joint_id: int) -> list[str]:
    """The URDF links (BODY frames) of joint ``joint_id``'s body: its moving link and those
    fixed to it, which Pinocchio merges into one body."""
    import pinocchio as pin

    return [
        frame.name
        for frame in robot.model.frames
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY
    ]


def _body_frame(robot: Robot, joint_id: int) -> str | None:
    """The URDF link (BODY frame) carried by joint ``joint_id``: the first with mass in the
    URDF (a card's DH frame rather than its massless pivot), else the first; None if none."""
    bodies = _body_links(robot, joint_id)
    massive = _urdf_masses(robot)
    return next((name for name in bodies if name in massive), bodies[0] if bodies else None)


def dynamics_reason(robot: Robot, card: Card | None = None) -> str | None:
    """Why the dynamics of ``robot`` (loaded with ``kinematics_only=True``) are undefined, as
    :func:`ppp_pin.robot.load_robot` says it (a moving joint that moves no mass), or None;
    for a robot from ``card``, named by the card's keys (:func:`ppp_pin.cards.missing_masses`).
    """
    from ppp_pin.robot import check_dynamics
    from ppp_pin.robot.cards import missing_masses

    reason = None if card is None else missing_masses(card)
    if reason is not None:
        return f"not given: {reason}"

    try:
        check_dynamics(robot)
    except URDFError as exc:
        return f"not given: {exc}"
    return None


def inertias(robot: Robot) -> list[dict[str, Any]]:
    """The body of each moving joint: mass [kg], centre of mass [m] and inertia about it
    [kg m²], in its link frame (a card's DH frame Σ_i), read back from the model.

    A body is the joint's URDF link with every link fixed to it merged in (Pinocchio's
    fixed-joint merge: the Panda's hand and locked fingers belong to ``panda_link7``'s body).
    ``urdf_links`` lists the URDF links with mass in the body and the mass the file gives
    each; ``link`` is the one link's name, or the merged links' names joined by ``+``.
    """
    import pinocchio as pin

    masses = _urdf_masses(robot)
    bodies = []
    for j in range(1, robot.model.njoints):
        body = robot.model.inertias[j]
        if body.mass <= 0.0:
            continue
        name = _body_frame(robot, j)
        placement = pin.SE3.Identity() if name is None else robot.model.frames[
            robot.model.getFrameId(name)].placement  # fmt: skip
        R, p = placement.rotation, placement.translation
        merged = [link for link in _body_links(robot, j) if link in masses]
        bodies.append({
            "link": "+".join(merged) if len(merged) > 1 else name or robot.model.names[j],
            "joint": robot.model.names[j],
            "urdf_links": [{"link": link, "mass": number(masses[link])} for link in merged],
            "mass": number(body.mass),
            "com": numeric(R.T @ (body.lever - p)),
            "inertia": numeric(R.T @ body.inertia @ R),
            "frame": f"link frame {name}" if name else f"joint frame {robot.model.names[j]}",
        })  # fmt: skip
    return bodies


def limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits per velocity coordinate (continuous joints: -inf, inf)."""
    lower, upper = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for joint in robot.model.joints[1:]:
        if joint.nq == joint.nv:
            v = slice(joint.idx_v, joint.idx_v + joint.nv)
            q = slice(joint.idx_q, joint.idx_q + joint.nq)
            lower[v], upper[v] = robot.q_lower[q], robot.q_upper[q]
    return lower, upper
