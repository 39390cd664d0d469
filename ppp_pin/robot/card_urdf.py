"""A robot card's kinematics, inertias and URDF: link frames that are the DH frames.

:func:`card_dh_chain` is the card's DH product written with numpy alone (the reference its
URDF is tested against); :func:`shape_inertia` the solids' inertias; :func:`card_to_urdf`
the URDF (:mod:`ppp_pin.robot.cards` says how the frames are laid out).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from ppp_pin.robot.cards import (
    AXES,
    Card,
    CardError,
    CardJoint,
    CardLink,
    inertia_matrix,
    matrix_rpy,
    urdf_number,
    urdf_numbers,
)
from ppp_pin.rotations import dh_transform

__all__ = ["card_dh_chain", "card_to_urdf", "joint_dh", "shape_inertia"]


# --- kinematics and inertia ---------------------------------------------------------------


def joint_dh(joint: CardJoint, q: float) -> np.ndarray:
    """A_i(q): the joint variable added to θ (revolute) or to d (prismatic)."""
    if joint.type == "revolute":
        return dh_transform(joint.theta + q, joint.alpha, joint.a, joint.d)
    return dh_transform(joint.theta, joint.alpha, joint.a, joint.d + q)


def card_dh_chain(card: Card, q: Sequence[float]) -> dict[str, np.ndarray]:
    """B_T_i of every DH frame (by link name) at q: the product of the card's DH matrices.

    Written with numpy only (no URDF, no Pinocchio): the reference a card's URDF is tested
    against.
    """
    if len(q) != len(card.joints):
        raise CardError(f"q must have {len(card.joints)} entries (one per joint), got {len(q)}")
    current = card.base.matrix.copy()
    frames = {card.base.name: current}
    for joint, value in zip(card.joints, q):
        current = current @ joint_dh(joint, float(value))
        frames[joint.link.name] = current
    frames[card.ee.name] = current @ card.ee.matrix
    return frames


def shape_inertia(link: CardLink) -> np.ndarray:
    """Rotational inertia of the link about its centre of mass [kg m²], (3, 3): the explicit
    ``inertia`` (in its frame, ``inertia_rpy`` from Σ_i), else the solid's in the axes of Σ_i.

    Box of edges (a, b, c): diag(b² + c², a² + c², a² + b²) m / 12. Cylinder of radius r,
    length h along ``axis``: m r² / 2 about the axis, m (3 r² + h²) / 12 across it; hollow, of
    bore r_i: m (r² + r_i²) / 2 and m (3 (r² + r_i²) + h²) / 12. Sphere: 2 m r² / 5.
    A link without mass: zero.
    """
    m = link.mass
    if link.inertia is not None:
        return inertia_matrix(link.inertia)
    if link.shape == "box":
        a, b, c = link.size
        return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12.0
    if link.shape == "sphere":
        return np.eye(3) * 2.0 * m * link.radius**2 / 5.0
    if not link.shape:
        return np.zeros((3, 3))
    squares = link.radius**2 + link.inner_radius**2
    across = m * (3.0 * squares + link.length**2) / 12.0
    moments = [across, across, across]
    moments[AXES.index(link.axis)] = m * squares / 2.0
    return np.diag(moments)


# --- URDF ---------------------------------------------------------------------------------


_NOT_XML = re.compile("[^\t\n\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _comment(text: str) -> str:
    """``text`` as it can stand in an XML comment: no ``--`` (a run of dashes becomes one),
    no trailing dash, no character XML 1.0 does not allow (a control character becomes ?)."""
    return re.sub("-{2,}", "-", _NOT_XML.sub("?", text)).rstrip("-")


def _origin(matrix: np.ndarray) -> str:
    xyz, rpy = urdf_numbers(matrix[:3, 3]), urdf_numbers(matrix_rpy(matrix[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _geometry(link: CardLink) -> tuple[str, str]:
    """(URDF geometry, rpy of the visual) of the link's shape (a hollow cylinder is drawn
    as its outer cylinder)."""
    if link.shape == "box":
        return f'<box size="{urdf_numbers(link.size)}"/>', "0 0 0"
    if link.shape == "sphere":
        return f'<sphere radius="{urdf_number(link.radius)}"/>', "0 0 0"
    quarter = urdf_number(math.pi / 2)
    rpy = {"x": f"0 {quarter} 0", "y": f"{quarter} 0 0", "z": "0 0 0"}[link.axis]
    radius, length = urdf_number(link.radius), urdf_number(link.length)
    return f'<cylinder radius="{radius}" length="{length}"/>', rpy


#: The URDF ``<inertia>`` attributes and the entries of the tensor they hold, in URDF order.
_INERTIA_ENTRIES = (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)),
                    ("iyz", (1, 2)), ("izz", (2, 2)))  # fmt: skip


def _inertial_xml(link: CardLink) -> list[str]:
    """The ``<inertial>`` of the link, its numbers exactly as the card gives them (none for a
    link without mass)."""
    if link.mass <= 0.0:
        return []
    I = shape_inertia(link)  # noqa: E741 - the report's notation
    return [
        "    <inertial>",
        f'      <origin xyz="{urdf_numbers(link.com)}" rpy="{urdf_numbers(link.inertia_rpy)}"/>',
        f'      <mass value="{urdf_number(link.mass)}"/>',
        "      <inertia "
        + " ".join(f'{key}="{urdf_number(I[i, j])}"' for key, (i, j) in _INERTIA_ENTRIES)
        + "/>",
        "    </inertial>",
    ]


def _link_xml(link: CardLink) -> list[str]:
    if not link.shape:
        return [f"  <link name={quoteattr(link.name)}>", *_inertial_xml(link), "  </link>"]
    geometry, rpy = _geometry(link)
    center = urdf_numbers(link.center)
    return [
        f"  <link name={quoteattr(link.name)}>",
        *_inertial_xml(link),
        "    <visual>",
        f'      <origin xyz="{center}" rpy="{rpy}"/>',
        f"      <geometry>{geometry}</geometry>",
        f'      <material name="{link.name}_color"><color rgba="{link.color}"/></material>',
        "    </visual>",
        "    <collision>",
        f'      <origin xyz="{center}" rpy="{rpy}"/>',
        f"      <geometry>{geometry}</geometry>",
        "    </collision>",
        "  </link>",
    ]


def _fixed(name: str, parent: str, child: str, matrix: np.ndarray) -> list[str]:
    return [
        f'  <joint name={quoteattr(name)} type="fixed">',
        f"    <parent link={quoteattr(parent)}/>",
        f"    <child link={quoteattr(child)}/>",
        f"    {_origin(matrix)}",
        "  </joint>",
    ]


def _dh_text(joint: CardJoint) -> str:
    variable = "theta" if joint.type == "revolute" else "d"
    return (
        f"theta = {urdf_number(joint.theta)}, alpha = {urdf_number(joint.alpha)}, "
        f"a = {urdf_number(joint.a)}, d = {urdf_number(joint.d)}; {joint.name} adds to {variable}"
    )


def _inertia_notes(card: Card) -> list[str]:
    """The header's lines saying where each link's inertia comes from."""
    lines = ["  Inertias, about each link's centre of mass:"]
    for joint in card.joints:
        link = joint.link
        if link.mass <= 0.0:
            source = "none (no mass: kinematics only)"
        elif link.inertia is not None:
            frame = ("its DH frame" if link.inertia_rpy == (0.0, 0.0, 0.0)
                     else f"the frame rpy {urdf_numbers(link.inertia_rpy)} rad")  # fmt: skip
            source = f"the card's inertia tensor, in {frame}"
        else:
            source = f"a solid {link.shape.replace('_', ' ')} about its centre"
        lines.append(f"    {link.name}: {source}.")
    return lines


def card_to_urdf(card: Card) -> str:
    """The URDF of ``card``: link frames are the DH frames, inertias from the shapes or the
    card's explicit tensors (the header says which, per link).

    Frames: ``base_link`` = Σ_B, ``card.base.name`` (``link0``) = Σ_0, each joint's link = Σ_i,
    ``card.ee.name`` (``ee``) = Σ_E. A joint's ``effort`` 0 is written as 0 (no limit given:
    ppp-pin does not saturate it).
    """
    source = card.source.name if card.source is not None else "a robot card"
    lines = [
        '<?xml version="1.0"?>',
        "<!--",
        f"  Generated by ppp-pin from {_comment(source)} (ppp-pin urdf); edit the card, not "
        "this file.",
        "  Every link frame is a DH frame (standard DH, A = Rz(theta) Tz(d) Tx(a) Rx(alpha)):",
        f"  base_link = Sigma_B, {card.base.name} = Sigma_0, "
        + ", ".join(f"{j.link.name} = Sigma_{i + 1}" for i, j in enumerate(card.joints))
        + f", {card.ee.name} = Sigma_E.",
        *_inertia_notes(card),
        *([f"  {_comment(card.description)}"] if card.description else []),
        f"  Gravity of the card: {list(card.gravity)} m/s^2.",
        "-->",
        f"<robot name={quoteattr(card.name)}>",
        '  <link name="base_link"/>',
        f"  <link name={quoteattr(card.base.name)}/>",
        *_fixed(f"base_to_{card.base.name}", "base_link", card.base.name, card.base.matrix),
    ]
    parent = card.base.name
    for joint in card.joints:
        link = joint.link
        A0 = joint_dh(joint, 0.0)
        lines.append(f"  <!-- joint {joint.name} ({joint.type}): {_dh_text(joint)} -->")
        pivot = joint.type == "revolute" and joint.a != 0.0
        if pivot:
            origin = dh_transform(joint.theta, 0.0, 0.0, joint.d)
            axis = (0.0, 0.0, 1.0)
            child = f"{link.name}_pivot"
        else:
            origin = A0
            axis = (0.0, math.sin(joint.alpha), math.cos(joint.alpha))
            child = link.name
        lines += [
            f"  <joint name={quoteattr(joint.name)} type={quoteattr(joint.type)}>",
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(child)}/>",
            f"    {_origin(origin)}",
            f'    <axis xyz="{urdf_numbers(axis)}"/>',
            f'    <limit lower="{urdf_number(joint.lower)}" upper="{urdf_number(joint.upper)}" '
            f'effort="{urdf_number(joint.effort)}" velocity="{urdf_number(joint.velocity)}"/>',
            f'    <dynamics damping="{urdf_number(joint.damping)}" '
            f'friction="{urdf_number(joint.friction)}"/>',
            "  </joint>",
        ]
        if pivot:
            lines.append(f"  <link name={quoteattr(child)}/>")
            offset = dh_transform(0.0, joint.alpha, joint.a, 0.0)  # Tx(a) Rx(α)
            lines += _fixed(f"{child}_to_{link.name}", child, link.name, offset)
        lines += _link_xml(link)
        parent = link.name
    lines += [
        f"  <link name={quoteattr(card.ee.name)}/>",
        *_fixed(f"{parent}_to_{card.ee.name}", parent, card.ee.name, card.ee.matrix),
        "</robot>",
        "",
    ]
    return "\n".join(lines)
