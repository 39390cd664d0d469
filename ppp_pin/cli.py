"""The ``ppp-pin`` command (also ``python -m ppp_pin``).

Exit status: 0 on success, 2 on bad usage (an unknown experiment lists the valid ones),
1 on a failure reported in one readable line (a traceback only with ``--debug``).
"""

from __future__ import annotations

import argparse
import contextlib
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
    commands.add_parser("list", help="names, report section and figure of every experiment")
    model = commands.add_parser(
        "model", help="report sections 1-5: kinematics, energies, B, C, g, tau, B_A, g_A"
    )
    model.add_argument("--json", action="store_true", help="print the same as JSON data")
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
    run.add_argument(
        "--no-plot", action="store_true", help="skip the PNG scopes (an old NAME.png is removed)"
    )
    run.add_argument(
        "--max-memory",
        default=None,
        metavar="SIZE",
        help="refuse a run estimated above SIZE, e.g. 512M or 8G (default 2G; see "
        "ppp_pin.resources)",
    )
    report = commands.add_parser(
        "report", help="everything: all experiments, figures, verification table, one HTML page"
    )
    report.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    report.add_argument("--no-progress", action="store_true", help="no progress bar")
    view = commands.add_parser("view", help="play an experiment in the meshcat viewer")
    view.add_argument("name", metavar="NAME", help="experiment name (see 'list')")
    view.add_argument("--html", metavar="FILE", help="write a standalone animated page instead")
    view.add_argument("--fps", type=float, default=30.0, help="frame rate [1/s] (default 30)")
    view.add_argument("--port", type=int, default=7000, help="first port to try (default 7000)")
    view.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    return parser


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


def _cmd_list() -> int:
    from ppp_pin import experiments

    for spec in experiments.specs():
        figures = ", ".join(str(f) for f in spec.figures) or "-"
        print(f"{spec.name:34s} §{spec.section:<3d} fig. {figures:8s} {spec.title}")
    return 0


def _cmd_model(as_json: bool) -> int:
    from ppp_pin import modelinfo

    sections = modelinfo.model_sections()
    print(json.dumps(sections, indent=2) if as_json else modelinfo.render_text(sections))
    return 0


def _cmd_run(
    names: Sequence[str],
    out: str,
    overrides: dict[str, object],
    plot: bool,
    max_memory: str | None = None,
) -> int:
    from ppp_pin import experiments, resources

    _check_names(names)
    limit = None if max_memory is None else resources.parse_size(max_memory)
    steps = {}
    for name in names:  # every override and every run's size checked before running any
        settings = experiments.config(name, **overrides)
        steps[name] = resources.check_run(name, settings, limit).rows - 1
    for name in names:
        with resources.progress(name, steps[name]):
            result = experiments.run(name, max_memory=limit, **overrides)
        paths = result.save(out, plot=plot)
        print(f"{name}: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _cmd_report(out: str, progress: bool) -> int:
    from ppp_pin import report

    outcome = report.build_report(Path(out), progress=progress)
    print(f"report: {outcome.index}")
    if not outcome.ok:
        print(f"ppp-pin: {outcome.failures} verification(s) failed", file=sys.stderr)
        return 1
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, resources, viewer

    _check_names([args.name])
    resources.check_fps(args.fps, experiments.config(args.name).dt)
    if not args.html:
        resources.check_port(args.port)
    if args.html:
        path = viewer.export_experiment_html(args.name, Path(args.html), fps=args.fps)
        print(f"wrote {path}")
        return 0
    viewer.play_experiment(args.name, fps=args.fps, port=args.port, loop=args.loop)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ppp-pin`` command; returns the exit status.

    SIGINT, SIGTERM and SIGHUP stop it cleanly (no temporary file, no worker left) with exit
    status 130, 143 and 129 (:mod:`ppp_pin._signals`).
    """
    from ppp_pin import _signals

    with _signals.handled():
        try:
            return _dispatch(argv)
        except KeyboardInterrupt:
            _say("ppp-pin: interrupted")
            return 130
        except _signals.Terminated as stop:
            _say(f"ppp-pin: stopped by {stop}")
            return _signals.exit_status(stop.signum)


def _say(message: str) -> None:
    """A last line on stderr, if anyone still reads it."""
    with contextlib.suppress(OSError, ValueError):
        print(message, file=sys.stderr)


def _dispatch(argv: Sequence[str] | None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "list":
            return _cmd_list()
        if args.command == "model":
            return _cmd_model(args.json)
        if args.command == "run":
            return _cmd_run(
                args.names,
                args.out,
                _parse_overrides(args.set),
                not args.no_plot,
                args.max_memory,
            )
        if args.command == "report":
            return _cmd_report(args.out, not args.no_progress)
        if args.command == "view":
            return _cmd_view(args)
    except UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"ppp-pin: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `ppp-pin model | head`: the reader left, nothing to report
        sys.stderr.close()
        return 0
    except (PppPinError, OSError, ValueError) as exc:
        if args.debug:
            traceback.print_exc()
        print(f"ppp-pin: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ExperimentError) else 1
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
