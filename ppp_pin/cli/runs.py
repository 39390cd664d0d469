"""``ppp-pin run``, ``report``, ``view`` and ``analyze``: experiments run, gathered on the
report's page, played in the viewer and analysed."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ppp_pin.cli.common import (
    DEFAULT_OUT,
    NAME_HELP,
    UsageError,
    experiments_of,
    one,
    parse_overrides,
    parse_q,
    robot_choice,
    robot_options,
    robot_options_of,
    set_option,
)
from ppp_pin.cli.robots import budget_option, parse_budget


def add_parsers(commands: argparse._SubParsersAction) -> None:
    """The commands of this module, each with its handler (``args.handler``)."""
    run = commands.add_parser("run", help="run experiments and write their result files")
    run.add_argument(
        "names", nargs="+", metavar="NAME",
        help="experiment names (see 'list'), or FILE.py defining experiments of your own",
    )
    run.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    set_option(run, "duration=2.0")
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
    robot_options(run)
    run.set_defaults(handler=_run)
    report = commands.add_parser(
        "report", help="everything: all experiments, figures, verification table, one HTML page"
    )
    report.add_argument(
        "files", nargs="*", metavar="FILE.py",
        help="only your own experiments of these files (with sections 1-5 of the robot)",
    )
    report.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    report.add_argument("--no-progress", action="store_true", help="no progress bar")
    report.add_argument(
        "--q", metavar="V1,V2,...",
        help="joint values [m or rad] of the numbers of sections 1-5 (default as 'model')",
    )  # fmt: skip
    robot_options(report)
    budget_option(report)
    report.set_defaults(handler=_report)
    view = commands.add_parser("view", help="play an experiment in the meshcat viewer")
    view.add_argument("name", metavar="NAME", help=NAME_HELP)
    view.add_argument("--html", metavar="FILE", help="write a standalone animated page instead")
    view.add_argument("--fps", type=float, default=30.0, help="frame rate [1/s] (default 30)")
    view.add_argument("--port", type=int, default=7000, help="first port to try (default 7000)")
    view.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    robot_options(view)
    view.set_defaults(handler=_view)
    analyze = commands.add_parser(
        "analyze",
        help="equilibrium, linearised closed loop, eigenvalues, modes, max stable dt",
    )
    analyze.add_argument("name", metavar="NAME", help=NAME_HELP)
    robot_options(analyze)
    set_option(analyze, "torque_limit=1e9")
    analyze.add_argument("--json", action="store_true", help="print the analysis as JSON data")
    analyze.add_argument(
        "--compare", action="store_true", help="also run the experiment: predicted vs measured"
    )
    analyze.set_defaults(handler=_analyze)


def _run(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, resources, theory

    overrides, choice = parse_overrides(args.set), robot_choice(args)
    limit = None if args.max_memory is None else resources.parse_size(args.max_memory)
    runs = []
    for chosen in experiments_of(args.names):  # every override and size checked before a run
        config = experiments.config(chosen, **choice, **overrides)  # the one configuration
        needed = resources.check_run(chosen, config, limit, experiments.logged_columns)
        runs.append((chosen, config, needed.rows - 1))
    for chosen, config, steps in runs:
        name = experiments.get(chosen).name
        with resources.progress(name, steps):
            result = experiments.run(chosen, config=config, max_memory=limit, **choice)
        paths = result.save(args.out, plot=not args.no_plot)
        print(f"{name}: " + ", ".join(str(p) for p in paths.values()))
        _print_summary(result)
        print(f"  {theory.of_run(result).line()}")
    return 0


def _print_summary(result: object) -> None:
    """The run's summary line on stdout, its warnings on stderr."""
    from ppp_pin import run_summary

    summary = run_summary.summarize(result)  # type: ignore[arg-type]
    for line in summary.lines():
        print(f"  {line}")
    for warning in summary.warnings():
        print(f"ppp-pin: warning: {warning}", file=sys.stderr)


def _report(args: argparse.Namespace) -> int:
    from ppp_pin import report
    from ppp_pin.errors import DimensionError, NonFiniteError

    choice, q, files = robot_options_of(args), parse_q(args.q), args.files
    for file in files:
        if not file.endswith(".py") and ".py:" not in file:
            raise UsageError(f"report takes Python files of your own experiments, got {file!r}")
    names = experiments_of(files) if files else None
    if names and not choice:  # the page is for the robot the experiments of the files are on
        homes = sorted({str(e.home) for e in names})  # type: ignore[attr-defined]
        if len(homes) > 1:
            raise UsageError(f"report: the experiments are on different robots ({', '.join(homes)})"
                             "; one page is for one robot: give --robot ROBOT")
        choice = {"robot": homes[0], "ee": None}
    if q is not None:  # checked before any experiment runs
        from ppp_pin import _validate, robots

        given = choice or {}
        robot = robots.resolve_robot(given.get("robot"), ee=given.get("ee"))  # type: ignore[arg-type]
        try:
            _validate.vector("q", q, robot.nv)
        except (DimensionError, NonFiniteError) as exc:
            raise UsageError(f"--q: {exc}") from exc
    outcome = report.build_report(Path(args.out), progress=not args.no_progress, q=q, names=names,  # type: ignore[arg-type]
                                  symbolic_budget=parse_budget(args.symbolic_budget),
                                  **(choice or {}))  # type: ignore[arg-type]
    print(f"report: {outcome.index}")
    if not outcome.ok:
        print(f"ppp-pin: {outcome.failures} verification(s) failed", file=sys.stderr)
        return 1
    return 0


def _view(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, resources, viewer
    from ppp_pin._files import check_target

    chosen = one(args.name)
    if args.html:
        check_target(args.html)  # before the run: only a regular file is replaced
    choice = robot_choice(args)
    resources.check_fps(args.fps, experiments.config(chosen, **choice).dt)
    if not args.html:
        resources.check_port(args.port)
    if not args.html:
        print(f"running {getattr(chosen, 'name', chosen)}...", file=sys.stderr, flush=True)
    result = experiments.run(chosen, **choice)  # type: ignore[arg-type]
    if args.html:
        print(f"wrote {viewer.export_experiment_html(result, Path(args.html), fps=args.fps)}")
        return 0
    viewer.play_experiment(result, fps=args.fps, port=args.port, loop=args.loop)
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from ppp_pin import analysis, experiments

    chosen = one(args.name)
    if isinstance(chosen, str) and not analysis.covers(experiments.get(chosen).config()):
        raise UsageError(
            f"no analysis for {args.name!r} yet; analysable: {', '.join(analysis.analysable())}"
        )
    overrides = parse_overrides(args.set)
    choice = robot_choice(args)  # the same robot and set-up as `ppp-pin run NAME --robot R`
    result = analysis.analyze(chosen, **choice, **overrides)  # type: ignore[arg-type]
    comparison = None
    if args.compare:
        run = experiments.run(chosen, **choice, **overrides)  # type: ignore[arg-type]
        comparison = analysis.compare(result, run)
    if args.json:
        data = result.to_dict()
        if comparison is not None:
            data["comparison"] = comparison.to_dict()
        print(json.dumps(data, indent=2, allow_nan=False))
    else:
        print(result.summary())
        if comparison is not None:
            print(f"  vs run: {comparison.summary()}")
    return 0
