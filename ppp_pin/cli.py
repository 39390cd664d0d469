"""The ``ppp-pin`` command (also ``python -m ppp_pin``).

Exit status: 0 on success, 2 on bad usage (an unknown experiment lists the valid ones),
1 on a failure reported in one readable line (a traceback only with ``--debug``).
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from ppp_pin.errors import ExperimentError, PppPinError

DEFAULT_OUT = "ppp-pin-out"


class UsageError(Exception):
    """Bad usage: exit status 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ppp-pin",
        description="Kinematics, dynamics and control of the report's PPP robot on Pinocchio.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on failure")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    listing = commands.add_parser(
        "list", help="names, report section and figure of every experiment"
    )
    _robot_options(listing)
    model = commands.add_parser(
        "model", help="report sections 1-5: kinematics, energies, B, C, g, tau, B_A, g_A"
    )
    model.add_argument("--json", action="store_true", help="print the same as JSON data")
    _robot_options(model)
    model.add_argument(
        "--q",
        metavar="V1,V2,...",
        help="joint values [m or rad] of the numeric quantities (default: 0 where it is inside "
        "each joint's range, else the middle of the range)",
    )
    commands.add_parser("robots", help="the built-in robots (names for --robot)")
    urdf = commands.add_parser(
        "urdf", help="write a robot card (TOML) as a URDF whose link frames are the DH frames"
    )
    urdf.add_argument("card", metavar="CARD", help="robot card (.toml)")
    urdf.add_argument("-o", "--output", metavar="FILE", help="URDF file to write (default: stdout)")
    run = commands.add_parser("run", help="run experiments and write their result files")
    run.add_argument("names", nargs="+", metavar="NAME", help="experiment names (see 'list')")
    run.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration field, e.g. --set duration=2.0 (repeatable)",
    )
    run.add_argument("--no-plot", action="store_true", help="skip the PNG scopes")
    _robot_options(run)
    report = commands.add_parser(
        "report", help="everything: all experiments, figures, verification table, one HTML page"
    )
    report.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    report.add_argument("--no-progress", action="store_true", help="no progress bar")
    _robot_options(report)
    view = commands.add_parser("view", help="play an experiment in the meshcat viewer")
    view.add_argument("name", metavar="NAME", help="experiment name (see 'list')")
    view.add_argument("--html", metavar="FILE", help="write a standalone animated page instead")
    view.add_argument("--fps", type=float, default=30.0, help="frame rate [1/s] (default 30)")
    view.add_argument("--port", type=int, default=7000, help="first port to try (default 7000)")
    view.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    _robot_options(view)
    return parser


def _robot_options(parser: argparse.ArgumentParser) -> None:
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


def _is_file(path: str) -> bool:
    try:
        return "\0" not in path and Path(path).expanduser().is_file()
    except (OSError, ValueError):
        return False


def _resolve(args: argparse.Namespace):  # -> Robot (imported lazily: nothing heavy at start)
    from ppp_pin import robots
    from ppp_pin.errors import FrameNotFoundError

    spec = args.robot
    if spec is not None and spec not in robots.builtin_robots() and not _is_file(spec):
        raise UsageError(
            f"unknown robot {spec!r}: not a built-in robot "
            f"({', '.join(robots.builtin_robots())}) and not a URDF or robot card (.toml) file"
        )
    try:
        return robots.resolve_robot(spec, ee=args.ee)
    except FrameNotFoundError as exc:
        raise UsageError(str(exc)) from exc


def _parse_q(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(value) for value in text.split(",")]
    except ValueError as exc:
        raise UsageError(
            f"--q takes comma-separated numbers, e.g. --q 0.1,0,0.2; got {text!r}"
        ) from exc


def _parse_overrides(items: Sequence[str]) -> dict[str, object]:
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set takes KEY=VALUE, got {item!r}")
        overrides[key.strip()] = value.strip()
    return overrides


def _check_names(names: Sequence[str]) -> None:
    from ppp_pin import experiments

    unknown = [name for name in names if name not in experiments.names()]
    if unknown:
        raise UsageError(
            f"unknown experiment(s) {', '.join(unknown)}; valid names: "
            f"{', '.join(experiments.names())}"
        )


def _cmd_list(args: argparse.Namespace) -> int:
    from ppp_pin import experiments

    if args.robot is not None or args.ee is not None:
        _resolve(args)  # the experiments are the same for every robot: only check it

    for spec in experiments.specs():
        figures = ", ".join(str(f) for f in spec.figures) or "-"
        print(f"{spec.name:34s} §{spec.section:<3d} fig. {figures:8s} {spec.title}")
    return 0


def _cmd_model(args: argparse.Namespace) -> int:
    from ppp_pin import modelinfo, robots
    from ppp_pin.errors import DimensionError, NonFiniteError

    q = _parse_q(args.q)
    if args.robot is None and args.ee is None and q is None:
        sections = modelinfo.model_sections()
    else:
        robot = _resolve(args)
        card = robots.robot_card(args.robot)
        try:
            sections = modelinfo.model_sections(robot, q=q, card=card)
        except (DimensionError, NonFiniteError) as exc:
            raise UsageError(f"--q: {exc}") from exc
    print(json.dumps(sections, indent=2) if args.json else modelinfo.render_text(sections))
    return 0


def _cmd_robots() -> int:
    from ppp_pin import robots

    for robot in robots.builtin_robots().values():
        source = f"card urdf/{robot.card}" if robot.card else Path(robot.urdf).name
        print(f"{robot.name:9s} ee {robot.ee_frame:15s} {source:22s} {robot.description}")
    return 0


def _cmd_urdf(card_path: str, output: str | None) -> int:
    from ppp_pin import cards
    from ppp_pin._files import write_text

    if not _is_file(card_path):
        raise UsageError(f"no robot card {card_path!r} (a .toml file)")
    text = cards.card_to_urdf(cards.load_card(card_path))
    if output is None:
        sys.stdout.write(text)
        return 0
    write_text(Path(output), text)
    print(f"wrote {output}")
    return 0


def _robot_choice(args: argparse.Namespace) -> dict[str, object]:
    """``robot=``, ``ee=`` for :func:`ppp_pin.experiments.run` (checked; empty for the PPP)."""
    if args.robot is None and args.ee is None:
        return {}
    robot = _resolve(args)  # an unknown robot or frame is bad usage (exit 2)
    return {"robot": robot if args.robot is None else args.robot, "ee": args.ee}


def _robot_options_of(args: argparse.Namespace) -> dict[str, object]:
    """``robot=``, ``ee=`` as given on the command line (names or paths, checked)."""
    if args.robot is None and args.ee is None:
        return {}
    _resolve(args)  # an unknown robot or frame is bad usage (exit 2)
    return {"robot": args.robot, "ee": args.ee}


def _cmd_run(
    names: Sequence[str],
    out: str,
    overrides: dict[str, object],
    plot: bool,
    choice: dict[str, object] | None = None,
) -> int:
    from ppp_pin import experiments

    _check_names(names)
    choice = choice or {}
    for name in names:
        experiments.config(name, **choice, **overrides)  # validate everything before running
    for name in names:
        result = experiments.run(name, **choice, **overrides)
        paths = result.save(out, plot=plot)
        print(f"{name}: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _cmd_report(out: str, progress: bool, choice: dict[str, object] | None = None) -> int:
    from ppp_pin import report

    outcome = report.build_report(Path(out), progress=progress, **(choice or {}))  # type: ignore[arg-type]
    print(f"report: {outcome.index}")
    if not outcome.ok:
        print(f"ppp-pin: {outcome.failures} verification(s) failed", file=sys.stderr)
        return 1
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from ppp_pin import viewer

    _check_names([args.name])
    choice = _robot_choice(args)
    if args.html:
        path = viewer.export_experiment_html(args.name, Path(args.html), fps=args.fps, **choice)
        print(f"wrote {path}")
        return 0
    viewer.play_experiment(args.name, fps=args.fps, port=args.port, loop=args.loop, **choice)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ppp-pin`` command; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "list":
            return _cmd_list(args)
        if args.command == "model":
            return _cmd_model(args)
        if args.command == "robots":
            return _cmd_robots()
        if args.command == "urdf":
            return _cmd_urdf(args.card, args.output)
        if args.command == "run":
            return _cmd_run(
                args.names,
                args.out,
                _parse_overrides(args.set),
                not args.no_plot,
                _robot_choice(args),
            )
        if args.command == "report":
            return _cmd_report(args.out, not args.no_progress, _robot_options_of(args))
        if args.command == "view":
            return _cmd_view(args)
    except UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"ppp-pin: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `ppp-pin model | head`: the reader left, nothing to report
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("ppp-pin: interrupted", file=sys.stderr)
        return 130
    except (PppPinError, OSError, ValueError) as exc:
        if args.debug:
            traceback.print_exc()
        print(f"ppp-pin: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ExperimentError) else 1
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
