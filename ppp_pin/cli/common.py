"""What every ``ppp-pin`` command shares: the usage error (exit 2), the robot options, the
experiments named on the command line (catalogue names or ``FILE.py[:NAME]``), ``--set``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

DEFAULT_OUT = "ppp-pin-out"

NAME_HELP = "experiment name (see 'list'), or FILE.py[:NAME] of your own"


class UsageError(Exception):
    """Bad usage: exit status 2."""


def robot_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        metavar="ROBOT",
        help="a built-in robot name (see 'ppp-pin robots'), a URDF file or a robot card (.toml); "
        "default: ppp",
    )
    parser.add_argument(
        "--ee",
        metavar="FRAME",
        help="end-effector frame (default: 'ee' where the robot has one, else the last frame "
        "of its chain)",
    )


def is_file(path: str) -> bool:
    try:
        return "\0" not in path and Path(path).expanduser().is_file()
    except (OSError, ValueError):
        return False


def resolve(args: argparse.Namespace, kinematics_only: bool = False):  # -> Robot (lazy import)
    from ppp_pin import robots
    from ppp_pin.errors import FrameNotFoundError

    spec = args.robot
    if spec is not None and spec not in robots.builtin_robots() and not is_file(spec):
        raise UsageError(
            f"unknown robot {spec!r}: not a built-in robot "
            f"({', '.join(robots.builtin_robots())}) and not a URDF or robot card (.toml) file"
        )
    try:
        return robots.resolve_robot(spec, ee=args.ee, kinematics_only=kinematics_only)
    except FrameNotFoundError as exc:
        raise UsageError(str(exc)) from exc


def parse_q(text: str | None, option: str = "--q") -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(value) for value in text.split(",")]
    except ValueError as exc:
        raise UsageError(
            f"{option} takes comma-separated numbers, e.g. {option} -0.1,0,0.2; got {text!r}"
        ) from exc


def parse_overrides(items: Sequence[str]) -> dict[str, object]:
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set takes KEY=VALUE, got {item!r}")
        robot_key(key.strip())
        overrides[key.strip()] = value.strip()
    return overrides


def robot_key(key: str) -> None:
    """``--set robot=...`` and ``--set ee=...`` name the robot, which --robot and --ee give."""
    if key in ("robot", "ee"):
        raise UsageError(
            f"--set {key}=... is not a configuration field: give the robot with --robot and "
            "its end-effector frame with --ee"
        )


def experiments_of(words: Sequence[str]) -> list[object]:
    """Each word as what :func:`ppp_pin.experiments.run` takes: a catalogue name (checked), or
    the experiments of a Python file ``FILE.py`` (``FILE.py:NAME``: that one)."""
    from ppp_pin.experiments.experiment import load

    chosen: list[object] = []
    for word in words:
        path, sep, only = word.rpartition(".py:")
        path = f"{path}.py" if sep else word
        if not path.endswith(".py"):
            check_names([word])
            chosen.append(word)
            continue
        found = load(path)
        if sep:
            found = [e for e in found if e.name == only]
            if not found:
                raise UsageError(f"{path} defines no experiment {only!r}; it defines "
                                 f"{', '.join(e.name for e in load(path))}")
        chosen.extend(found)
    return chosen


def one(word: str) -> object:
    """The one experiment ``word`` names (:func:`experiments_of`)."""
    chosen = experiments_of([word])
    if len(chosen) > 1:
        names = [getattr(e, "name", e) for e in chosen]
        raise UsageError(f"{word} defines {len(chosen)} experiments ({', '.join(names)}): "
                         f"name one, e.g. {word}:{names[0]}")
    return chosen[0]


def check_names(names: Sequence[str]) -> None:
    from ppp_pin import experiments

    unknown = [name for name in names if name not in experiments.names()]
    if unknown:
        raise UsageError(
            f"unknown experiment(s) {', '.join(unknown)}; valid names: "
            f"{', '.join(experiments.names())}"
        )


def robot_choice(args: argparse.Namespace) -> dict[str, object]:
    """``robot=``, ``ee=`` for :func:`ppp_pin.experiments.run` (checked; empty for the PPP)."""
    if args.robot is None and args.ee is None:
        return {}
    robot = resolve(args)  # an unknown robot or frame is bad usage (exit 2)
    return {"robot": robot if args.robot is None else args.robot, "ee": args.ee}


def robot_options_of(args: argparse.Namespace) -> dict[str, object]:
    """``robot=``, ``ee=`` as given on the command line (names or paths, checked)."""
    if args.robot is None and args.ee is None:
        return {}
    resolve(args)  # an unknown robot or frame is bad usage (exit 2)
    return {"robot": args.robot, "ee": args.ee}


def set_option(parser: argparse.ArgumentParser, example: str) -> None:
    """``--set KEY=VALUE`` (repeatable): a configuration field of the run."""
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help=f"override a configuration field, e.g. --set {example} (repeatable)",
    )
