"""``ppp-pin list``, ``show``, ``model``, ``robots`` and ``urdf``: the robots, their model
(report sections 1-5) and the experiments' catalogue."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ppp_pin.cli.common import (
    UsageError,
    check_names,
    is_file,
    parse_q,
    resolve,
    robot_options,
    robot_options_of,
)
from ppp_pin.errors import ExperimentError

_DEFAULT_BUDGET = 8.0  # [s], ppp_pin.modelinfo.DEFAULT_SYMBOLIC_BUDGET (not imported: sympy)


def add_parsers(commands: argparse._SubParsersAction) -> None:
    """The commands of this module, each with its handler (``args.handler``)."""
    listing = commands.add_parser(
        "list", help="names, report section and figure of every experiment"
    )
    robot_options(listing)
    listing.set_defaults(handler=_list)
    show = commands.add_parser(
        "show", help="every settable key of an experiment, its default, unit and meaning"
    )
    show.add_argument("name", metavar="NAME", help="experiment name (see 'list')")
    robot_options(show)
    show.set_defaults(handler=_show)
    model = commands.add_parser(
        "model", help="report sections 1-5: kinematics, energies, B, C, g, tau, B_A, g_A"
    )
    model.add_argument("--json", action="store_true", help="print the same as JSON data")
    robot_options(model)
    model.add_argument(
        "--q",
        metavar="V1,V2,...",
        help="joint values [m or rad] of the numeric quantities, e.g. --q -0.5,0.1,0.2 "
        "(default: 0 where it is inside each joint's range, else the middle of the range, "
        "moved off a singularity of the position Jacobian; the output says which)",
    )
    model.add_argument(
        "--dq",
        metavar="V1,V2,...",
        help="joint rates [m/s or rad/s] of C dq, tau and C_A xdot (default 0)",
    )
    budget_option(model)
    model.set_defaults(handler=_model)
    commands.add_parser("robots", help="the built-in robots (names for --robot)").set_defaults(
        handler=_robots)
    urdf = commands.add_parser(
        "urdf", help="write a robot card (TOML) as a URDF whose link frames are the DH frames"
    )
    urdf.add_argument("card", metavar="CARD", help="robot card (.toml)")
    urdf.add_argument("-o", "--output", metavar="FILE", help="URDF file to write (default: stdout)")
    urdf.set_defaults(handler=_urdf)


def budget_option(parser: argparse.ArgumentParser) -> None:
    """``--symbolic-budget SECONDS`` of ``model`` and ``report``."""
    parser.add_argument(
        "--symbolic-budget",
        metavar="SECONDS",
        default=None,
        help="time limit of the symbolic derivation (default "
        f"{_DEFAULT_BUDGET:g} s; 'inf': none); the numeric sections are always given, the "
        "symbolic parts not derived in time are named with the reason",
    )


def parse_budget(text: str | None) -> float | None:
    """``--symbolic-budget``: seconds > 0, or 'inf' for no limit."""
    if text is None:
        return _DEFAULT_BUDGET
    try:
        seconds = float(text)
    except ValueError:
        seconds = float("nan")
    if seconds == float("inf"):
        return None
    if not seconds > 0 or seconds != seconds:
        raise UsageError(f"--symbolic-budget takes seconds > 0 or 'inf', got {text!r}")
    return seconds


def _list(args: argparse.Namespace) -> int:
    from ppp_pin import experiments
    from ppp_pin.plotting import LAST_REPORT_SECTION

    if args.robot is not None or args.ee is not None:
        resolve(args)  # an unknown robot or frame is bad usage (exit 2)
    robot = "ppp" if args.robot is None and args.ee is not None else args.robot
    elsewhere: dict[str, list[str]] = {}
    unfit: dict[str, list[str]] = {}  # why -> the families the robot does not fit
    for spec in experiments.specs():
        if not experiments.runs_on(spec.name, robot):
            elsewhere.setdefault(experiments.home_robot(spec.name), []).append(spec.name)
            continue
        try:  # the set-up derived for the robot: a family the robot does not fit says why
            experiments.config(spec.name, robot=robot, ee=args.ee)
        except ExperimentError as exc:
            unfit.setdefault(str(exc), []).append(spec.name)
            continue
        figures = ", ".join(str(f) for f in spec.figures) or "-"
        section = f"§{spec.section}" if spec.section <= LAST_REPORT_SECTION else "extra"
        title = experiments.title(spec.name, robot=robot, ee=args.ee)
        print(f"{spec.name:34s} {section:5s} fig. {figures:8s} {title}")
    for home, names in elsewhere.items():
        print(f"(not on {robot}: {', '.join(names)} run on the {home} only: "
              f"ppp-pin list --robot {home})")
    for why, names in unfit.items():
        print(f"(not on {robot}: {', '.join(names)}: {why})")
    return 0


def _show(args: argparse.Namespace) -> int:
    from ppp_pin import experiments_help

    check_names([args.name])
    print(experiments_help.render(args.name, **robot_options_of(args)))
    return 0


def _model(args: argparse.Namespace) -> int:
    from ppp_pin import modelinfo, robots
    from ppp_pin.errors import DimensionError, NonFiniteError
    from ppp_pin.jsonable import jsonable

    q, dq = parse_q(args.q), parse_q(args.dq, "--dq")
    budget = parse_budget(args.symbolic_budget)
    robot = resolve(args, kinematics_only=True)  # a URDF without masses: its kinematics
    card = robots.robot_card(args.robot)
    try:
        sections = modelinfo.model_sections(
            robot, q=q, dq=dq, card=card, symbolic_budget=budget
        )
    except (DimensionError, NonFiniteError) as exc:
        raise UsageError(f"--q/--dq: {exc}") from exc
    text = json.dumps(jsonable(sections), indent=2, allow_nan=False) if args.json else None
    print(text or modelinfo.render_text(sections))
    return 0


def _robots(args: argparse.Namespace) -> int:
    from ppp_pin import robots

    for robot in robots.builtin_robots().values():
        source = f"card urdf/{robot.card}" if robot.card else Path(robot.urdf).name
        print(f"{robot.name:9s} ee {robot.ee_frame:15s} {source:22s} {robot.description}")
    return 0


def _urdf(args: argparse.Namespace) -> int:
    from ppp_pin import cards
    from ppp_pin._files import check_target, write_text

    card_path, output = args.card, args.output
    if not is_file(card_path):
        raise UsageError(f"no robot card {card_path!r} (a .toml file)")
    if output is not None:
        check_target(output)  # before reading the card: only a regular file is replaced
    text = cards.card_to_urdf(cards.load_card(card_path))
    if output is None:
        sys.stdout.write(text)
        return 0
    write_text(Path(output), text)
    print(f"wrote {output}")
    return 0
