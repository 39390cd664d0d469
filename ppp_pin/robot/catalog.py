"""The built-in robots (the one catalogue), and choosing a robot: a URDF path, a robot card
(``.toml``) or a built-in name.

:func:`resolve_robot` is what ``--robot ROBOT --ee FRAME`` of the command line calls:

- a built-in name (:func:`builtin_robots`): ``ppp`` (the report's robot, the default),
  ``link1dof`` (section 8), ``rrp`` and ``rpr`` (3-DoF robots shipped as cards with their
  generated URDFs), ``ur5`` and ``panda`` (example-robot-data arms, the Panda's fingers locked);
- a robot card, a ``.toml`` file (:mod:`ppp_pin.robot.cards`): its URDF is generated into a cache
  folder (one file per card text) and loaded with the card's gravity;
- a URDF file.

The end-effector frame is ``ee`` when the model has a frame named so (or the built-in's own
tool frame), otherwise the last frame of the serial chain (:func:`default_ee_frame`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin._files import write_text
from ppp_pin.errors import InvalidArgumentError, URDFError
from ppp_pin.robot.card_urdf import card_to_urdf
from ppp_pin.robot.cards import Card, CardError, load_card, missing_masses
from ppp_pin.robot.model import Robot, data_dir, example_robot_data_dir, load_robot

__all__ = [
    "BuiltinRobot",
    "builtin_robots",
    "card_urdf_path",
    "default_ee_frame",
    "rebuild_robot",
    "resolve_robot",
    "robot_card",
]

_ERD = "example-robot-data/robots"


@dataclass(frozen=True)
class BuiltinRobot:
    """A robot that ships with ppp-pin (or with example-robot-data).

    Attributes:
        name: the ``--robot`` name.
        description: one line for ``ppp-pin robots``.
        urdf: file name under ``urdf/`` (packaged) or path under example-robot-data's
            ``share`` folder (``example_robot_data`` True).
        ee_frame: the end-effector frame.
        nv: its degrees of freedom (after locking): what sizes a configuration's vectors and
            gains before the robot is loaded.
        card: file name of its robot card under ``urdf/``, or "" when it has none.
        locked_joints: joints fixed at 0 (the Panda's fingers).
        example_robot_data: whether ``urdf`` is under example-robot-data's ``share`` folder.
    """

    name: str
    description: str
    urdf: str
    ee_frame: str
    nv: int
    card: str = ""
    locked_joints: tuple[str, ...] = ()
    example_robot_data: bool = False

    def urdf_path(self) -> Path:
        """Where its URDF is on this machine."""
        if self.example_robot_data:
            return example_robot_data_dir() / self.urdf
        return data_dir() / self.urdf

    def card_path(self) -> Path | None:
        """Where its robot card is, or None."""
        return data_dir() / self.card if self.card else None

    def load_arguments(self, ee_frame: str | None = None) -> dict[str, Any]:
        """Keyword arguments of :func:`~ppp_pin.robot.load_robot` that load it, with its own
        end-effector frame unless ``ee_frame`` is given (without its card's gravity:
        :func:`resolve_robot` adds that)."""
        return {
            "urdf": str(self.urdf_path()),
            "ee_frame": ee_frame or self.ee_frame,
            "locked_joints": list(self.locked_joints),
        }


_BUILTINS = (
    BuiltinRobot("ppp", "the report's PPP manipulator (3 prismatic joints)", "ppp.urdf", "ee",
                 3, "ppp.toml"),
    BuiltinRobot("link1dof", "one revolute link of report section 8 (adaptive control)",
                 "link1dof.urdf", "ee", 1),
    BuiltinRobot("rrp", "RRP SCARA-type arm: shoulder and elbow about vertical axes, quill",
                 "rrp.urdf", "ee", 3, "rrp.toml"),
    BuiltinRobot("rpr", "RPR: turning column, vertical lift, arm about a horizontal axis",
                 "rpr.urdf", "ee", 3, "rpr.toml"),
    BuiltinRobot("ur5", "Universal Robots UR5, 6-DoF (example-robot-data)",
                 f"{_ERD}/ur_description/urdf/ur5_robot.urdf", "tool0", 6,
                 example_robot_data=True),
    BuiltinRobot("panda", "Franka Emika Panda, 7-DoF, fingers locked (example-robot-data)",
                 f"{_ERD}/panda_description/urdf/panda.urdf", "panda_hand_tcp", 7,
                 locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
                 example_robot_data=True),
)  # fmt: skip


def builtin_robots() -> dict[str, BuiltinRobot]:
    """The built-in robots by name, in the order ``ppp-pin robots`` lists them."""
    return {robot.name: robot for robot in _BUILTINS}


def rebuild_robot(name: str, load: Mapping[str, Any] | None = None) -> Robot:
    """The robot a saved run was on: ``load_robot(**load)`` where the run recorded how it
    loaded its robot (``robot_load``), else the built-in robot ``name``.

    Raises:
        URDFError: ``name`` is not a built-in robot (the message lists them).
    """
    if load is not None:
        return load_robot(**load)
    if name not in builtin_robots():
        raise URDFError(f"no built-in robot {name!r}; built-in robots: {sorted(builtin_robots())}")
    return resolve_robot(name)


def default_ee_frame(model: pin.Model) -> str:
    """``ee`` if the model has a frame named so, else the last frame of the serial chain: the
    last body frame in ``model.frames`` carried by the deepest joint."""
    if model.existFrame("ee"):
        return "ee"
    deepest = max(range(model.njoints), key=lambda j: (len(model.supports[j]), j))
    carried = [f for f in model.frames if f.parentJoint == deepest]
    bodies = [f for f in carried if f.type == pin.FrameType.BODY]
    return (bodies or carried or list(model.frames))[-1].name


_CACHE_NAME = 64  # characters of a card's name in its cached URDF's file name


def card_urdf_path(card: Card) -> Path:
    """The URDF file of ``card``, written (once per card text) into a cache folder.

    The folder is ``~/.cache/ppp-pin/cards`` (or the system's temporary folder when the home
    folder is not writable); the file name carries a hash of the URDF text, so an edited card
    gets a new file and a file is never half-written (written beside, then renamed).
    """
    text = card_to_urdf(card)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    # the name is cut (the hash tells cards apart): a file name has at most 255 bytes
    name = f"{card.name[:_CACHE_NAME]}-{digest}.urdf"
    for folder in (Path.home() / ".cache" / "ppp-pin" / "cards",
                   Path(tempfile.gettempdir()) / f"ppp-pin-cards-{os.getuid()}"):  # fmt: skip
        path = folder / name
        created = not folder.exists()
        try:
            if path.is_file() and path.read_text(encoding="utf-8") == text:
                return path
            folder.mkdir(parents=True, exist_ok=True, mode=0o700)
            write_text(path, text)  # beside, then renamed: never a half-written file
            return path
        except OSError:
            if created:  # leave no empty cache folder behind
                with contextlib.suppress(OSError):
                    folder.rmdir()
            continue
    raise URDFError(
        f"cannot write the URDF of robot card {card.name[:_CACHE_NAME]!r} to a cache folder"
    )


def _is_name(spec: str) -> bool:
    return os.sep not in spec and "/" not in spec and "." not in spec


def _checked_path(spec: str | os.PathLike[str]) -> Path:
    text = os.fspath(spec)
    if "\0" in text:
        raise URDFError(f"robot path {text!r} contains a NUL byte")
    try:
        path = Path(text).expanduser()
        exists = path.is_file()
    except (OSError, ValueError) as exc:
        raise URDFError(f"robot path {text[:80]!r}... is not a usable path: {exc}") from exc
    if not exists:
        raise URDFError(
            f"no robot {text!r}: not a built-in robot ({', '.join(builtin_robots())}) "
            "and not a URDF or robot card (.toml) file"
        )
    return path


def robot_card(spec: str | os.PathLike[str] | Robot | None) -> Card | None:
    """The robot card ``spec`` comes from (a ``.toml`` path or a built-in with a card), or None.

    Raises:
        CardError: the card cannot be read or is invalid.
    """
    if spec is None:
        spec = "ppp"
    if isinstance(spec, Robot):
        return None
    text = os.fspath(spec)
    builtins = builtin_robots()
    if text in builtins:
        path = builtins[text].card_path()
        return load_card(path) if path is not None else None
    if text.lower().endswith(".toml"):
        return load_card(_checked_path(text))
    return None


def _with_gravity(robot: Robot, card: Card) -> Robot:
    """The robot (its own model copy) with the card's gravity g0 [m/s²], base frame."""
    robot.model.gravity = pin.Motion(np.array(card.gravity, dtype=float), np.zeros(3))
    return robot


def _with_ee(robot: Robot, ee: str | None) -> Robot:
    frame = default_ee_frame(robot.model) if ee is None else ee
    if frame == robot.ee_frame:
        return robot
    return dataclasses.replace(robot, ee_frame=frame, ee_frame_id=robot.frame_id(frame))


def resolve_robot(
    spec: str | os.PathLike[str] | Robot | None = None,
    ee: str | None = None,
    *,
    kinematics_only: bool = False,
) -> Robot:
    """The robot ``spec`` names: a built-in name, a robot card (``.toml``) or a URDF path.

    Args:
        spec: ``None`` or ``"ppp"`` for the report's robot; a name of :func:`builtin_robots`;
            a path to a ``.toml`` robot card or to a URDF file; or a loaded :class:`Robot`.
        ee: the end-effector frame; ``None`` takes the built-in's tool frame, else ``ee`` if
            the model has a frame named so, else the last frame of the serial chain.
        kinematics_only: accept a URDF or card without masses (:func:`~ppp_pin.robot.load_robot`).

    Raises:
        URDFError: not a built-in name and not a readable URDF or card file (the message lists
            the built-ins); the URDF or card is invalid (:class:`~ppp_pin.cards.CardError`).
        FrameNotFoundError: ``ee`` is not a frame of the robot (the message lists them).
        InvalidArgumentError: ``spec`` or ``ee`` is not a string or path.
    """
    if ee is not None and not isinstance(ee, str):
        raise InvalidArgumentError(f"ee must be a frame name (a string) or None, got {ee!r}")
    if spec is None:
        spec = "ppp"
    if isinstance(spec, Robot):
        return spec if ee is None else _with_ee(spec, ee)
    if not isinstance(spec, (str, os.PathLike)):
        raise InvalidArgumentError(
            f"robot must be a built-in name ({', '.join(builtin_robots())}), a URDF or robot "
            f"card path, or a Robot; got {spec!r}"
        )
    text = os.fspath(spec)
    builtins = builtin_robots()
    if text in builtins:
        robot = load_robot(**builtins[text].load_arguments(ee))
        card = robot_card(text)
        return robot if card is None else _with_gravity(robot, card)
    if _is_name(text) and not Path(text).exists():
        raise URDFError(
            f"unknown robot {text!r}; built-in robots: {', '.join(builtins)} "
            "(or give a URDF path or a robot card .toml)"
        )
    path = _checked_path(text)
    if path.suffix.lower() == ".toml":
        card = load_card(path)
        reason = None if kinematics_only else missing_masses(card)
        if reason is not None:  # named by the card's keys, not the URDF written from it
            raise CardError(reason)
        robot = load_robot(card_urdf_path(card), ee_frame="universe",
                           kinematics_only=kinematics_only)  # fmt: skip
        return _with_gravity(_with_ee(robot, ee), card)
    return _with_ee(load_robot(path, ee_frame="universe", kinematics_only=kinematics_only), ee)
