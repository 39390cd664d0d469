"""The ``ppp-pin`` command (also ``python -m ppp_pin``).

Exit status: 0 on success, 2 on bad usage or bad input (an unknown experiment lists the valid
ones; a robot card that cannot be read; an output that is not a regular file), 1 on a failure
reported in one readable line (a traceback only with ``--debug``).

Your own experiments: ``run``, ``view``, ``analyze``, ``sweep`` and ``report`` take a Python
file ``FILE.py`` (``FILE.py:NAME`` for one of several) that defines :class:`ppp_pin.Experiment`
values where they take a name; ``--robot`` and ``--set`` then apply to them. A file that
defines none gets a one-line error naming it (exit 2), one that raises the file and the line
(exit 1).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from ppp_pin.errors import (
    ExperimentError,
    ExperimentFileError,
    InvalidArgumentError,
    OutputTargetError,
    PppPinError,
)

DEFAULT_OUT = "ppp-pin-out"
_DEFAULT_BUDGET = 8.0  # [s], ppp_pin.modelinfo.DEFAULT_SYMBOLIC_BUDGET (not imported: sympy)
#: Options whose value is a list of numbers that may start with '-' (--q -0.5,0.1).
_VECTOR_OPTIONS = ("--q", "--dq")


_NAME_HELP = "experiment name (see 'list'), or FILE.py[:NAME] of your own"


class UsageError(Exception):
    """Bad usage: exit status 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ppp-pin",
        description="Kinematics, dynamics and control of the report's PPP robot on Pinocchio.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on failure")
    parser.add_argument("--version", action="version", version=f"ppp-pin {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    listing = commands.add_parser(
        "list", help="names, report section and figure of every experiment"
    )
    _robot_options(listing)
    show = commands.add_parser(
        "show", help="every settable key of an experiment, its default, unit and meaning"
    )
    show.add_argument("name", metavar="NAME", help="experiment name (see 'list')")
    _robot_options(show)
    model = commands.add_parser(
        "model", help="report sections 1-5: kinematics, energies, B, C, g, tau, B_A, g_A"
    )
    model.add_argument("--json", action="store_true", help="print the same as JSON data")
    _robot_options(model)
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
    model.add_argument(
        "--symbolic-budget",
        metavar="SECONDS",
        default=None,
        help="time limit of the symbolic derivation (default "
        f"{_DEFAULT_BUDGET:g} s; 'inf': none); the numeric sections are always given, the "
        "symbolic parts not derived in time are named with the reason",
    )
    commands.add_parser("robots", help="the built-in robots (names for --robot)")
    urdf = commands.add_parser(
        "urdf", help="write a robot card (TOML) as a URDF whose link frames are the DH frames"
    )
    urdf.add_argument("card", metavar="CARD", help="robot card (.toml)")
    urdf.add_argument("-o", "--output", metavar="FILE", help="URDF file to write (default: stdout)")
    run = commands.add_parser("run", help="run experiments and write their result files")
    run.add_argument(
        "names", nargs="+", metavar="NAME",
        help="experiment names (see 'list'), or FILE.py defining experiments of your own",
    )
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
    _robot_options(run)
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
    _robot_options(report)
    view = commands.add_parser("view", help="play an experiment in the meshcat viewer")
    view.add_argument("name", metavar="NAME", help=_NAME_HELP)
    view.add_argument("--html", metavar="FILE", help="write a standalone animated page instead")
    view.add_argument("--fps", type=float, default=30.0, help="frame rate [1/s] (default 30)")
    view.add_argument("--port", type=int, default=7000, help="first port to try (default 7000)")
    view.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    _robot_options(view)
    _analyze_parser(commands)
    _add_sweep_parsers(commands)
    for command in commands.choices.values():  # --debug before or after the command
        command.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS,
            help="show tracebacks on failure",
        )  # fmt: skip
    return parser


def _join_vectors(argv: Sequence[str]) -> list[str]:
    """``--q -0.5,0.1`` as ``--q=-0.5,0.1``: argparse takes a value that starts with '-' and
    is not one number for an option, and would say "expected one argument"."""
    out: list[str] = []
    tokens = list(argv)
    index = 0
    while index < len(tokens):
        token = tokens[index]
        following = tokens[index + 1] if index + 1 < len(tokens) else None
        if (token in _VECTOR_OPTIONS and following is not None and following.startswith("-")
                and following[1:2] in tuple("0123456789.")):  # fmt: skip
            out.append(f"{token}={following}")
            index += 2
            continue
        out.append(token)
        index += 1
    return out


def _analyze_parser(commands: argparse._SubParsersAction) -> None:
    analyze = commands.add_parser(
        "analyze",
        help="equilibrium, linearised closed loop, eigenvalues, modes, max stable dt",
    )
    analyze.add_argument("name", metavar="NAME", help=_NAME_HELP)
    _robot_options(analyze)
    analyze.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration field, e.g. --set torque_limit=1e9 (repeatable)",
    )
    analyze.add_argument("--json", action="store_true", help="print the analysis as JSON data")
    analyze.add_argument(
        "--compare", action="store_true", help="also run the experiment: predicted vs measured"
    )


def _cmd_analyze(args: argparse.Namespace) -> int:
    from ppp_pin import analysis, experiments

    chosen = _one(args.name)
    if isinstance(chosen, str) and not analysis.covers(experiments.get(chosen).config()):
        raise UsageError(
            f"no analysis for {args.name!r} yet; analysable: {', '.join(analysis.analysable())}"
        )
    overrides = _parse_overrides(args.set)
    choice = _robot_choice(args)  # the same robot and set-up as `ppp-pin run NAME --robot R`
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


def _resolve(args: argparse.Namespace, kinematics_only: bool = False):  # -> Robot (lazy import)
    from ppp_pin import robots
    from ppp_pin.errors import FrameNotFoundError

    spec = args.robot
    if spec is not None and spec not in robots.builtin_robots() and not _is_file(spec):
        raise UsageError(
            f"unknown robot {spec!r}: not a built-in robot "
            f"({', '.join(robots.builtin_robots())}) and not a URDF or robot card (.toml) file"
        )
    try:
        return robots.resolve_robot(spec, ee=args.ee, kinematics_only=kinematics_only)
    except FrameNotFoundError as exc:
        raise UsageError(str(exc)) from exc


def _parse_q(text: str | None, option: str = "--q") -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(value) for value in text.split(",")]
    except ValueError as exc:
        raise UsageError(
            f"{option} takes comma-separated numbers, e.g. {option} -0.1,0,0.2; got {text!r}"
        ) from exc


def _parse_budget(text: str | None) -> float | None:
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


def _version() -> str:
    """The installed distribution's version (the source tree's when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ppp-pin")
    except PackageNotFoundError:
        from ppp_pin import __version__

        return f"{__version__} (not installed)"




def _add_sweep_parsers(commands: argparse._SubParsersAction) -> None:
    sweep = commands.add_parser(
        "sweep",
        help="run one experiment over a grid of overrides: DIR/sweep.csv, sweep.json, figures",
        description="Values: --set Kp=100,200 gives two scalars; list values are separated "
        "by ';': --set 'Kp=[500,400,300];[250,200,150]' gives two vector gains. The grid is "
        "the product of every --set; --random draws --samples uniform values per grid point.",
    )
    sweep.add_argument("name", metavar="NAME", help=_NAME_HELP)
    _robot_options(sweep)
    sweep.add_argument(
        "--set", action="append", default=[], metavar="KEY=V1,V2,...",
        help="a swept key and its values (repeatable; the grid is the product)",
    )
    sweep.add_argument(
        "--random", action="append", default=[], metavar="KEY=LOW:HIGH",
        help="a key drawn uniformly in [LOW, HIGH) (repeatable; needs --samples)",
    )
    sweep.add_argument("--samples", type=int, metavar="N", help="random draws per grid point")
    sweep.add_argument(
        "--seed", type=int, default=0, metavar="S", help="seed of the draws (default 0)"
    )
    sweep.add_argument(
        "--workers", type=int, metavar="N",
        help="local worker processes (default: all cores; never more than the variants, the "
        "cores, or what --max-memory holds)",
    )
    sweep.add_argument(
        "--oversubscribe", action="store_true",
        help="allow --workers above the cores (variants that wait rather than compute)",
    )
    sweep.add_argument(
        "--max-memory", default=None, metavar="SIZE",
        help="the memory the sweep may take, e.g. 8G (default 2G): the workers at once x the "
        "largest run's estimate; fewer workers run when more do not fit",
    )
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="run on a Dask cluster, e.g. tcp://HOST:8786 (pip install 'ppp-pin[cluster]'); "
        "the scheduler must answer Dask's handshake within 10 s",
    )
    sweep.add_argument(
        "--save-runs", action="store_true", help="also write each variant's files to DIR/runs/"
    )
    sweep.add_argument(
        "--max-variants", type=int, metavar="N",
        help="refuse larger sweeps (default ppp_pin.sweep.MAX_VARIANTS, 10000)",
    )
    sweep.add_argument(
        "--out", metavar="DIR", help=f"output folder (default {DEFAULT_OUT}/sweep-NAME)"
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    compare = commands.add_parser(
        "compare", help="overlay saved runs of one experiment family, with metric differences"
    )
    compare.add_argument(
        "results", nargs="+", metavar="RESULT", help="NAME.npz files or folders holding them"
    )
    compare.add_argument(
        "-o", "--output", default="compare.png", metavar="FILE",
        help="figure file (default compare.png)",
    )


def _parse_overrides(items: Sequence[str]) -> dict[str, object]:
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set takes KEY=VALUE, got {item!r}")
        _robot_key(key.strip())
        overrides[key.strip()] = value.strip()
    return overrides


def _robot_key(key: str) -> None:
    """``--set robot=...`` and ``--set ee=...`` name the robot, which --robot and --ee give."""
    if key in ("robot", "ee"):
        raise UsageError(
            f"--set {key}=... is not a configuration field: give the robot with --robot and "
            "its end-effector frame with --ee"
        )


def _experiments(words: Sequence[str]) -> list[object]:
    """Each word as what :func:`ppp_pin.experiments.run` takes: a catalogue name (checked), or
    the experiments of a Python file ``FILE.py`` (``FILE.py:NAME``: that one)."""
    from ppp_pin.experiments.experiment import load

    chosen: list[object] = []
    for word in words:
        path, sep, only = word.rpartition(".py:")
        path = f"{path}.py" if sep else word
        if not path.endswith(".py"):
            _check_names([word])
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


def _one(word: str) -> object:
    """The one experiment ``word`` names (:func:`_experiments`)."""
    chosen = _experiments([word])
    if len(chosen) > 1:
        names = [getattr(e, "name", e) for e in chosen]
        raise UsageError(f"{word} defines {len(chosen)} experiments ({', '.join(names)}): "
                         f"name one, e.g. {word}:{names[0]}")
    return chosen[0]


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
    from ppp_pin.plotting import LAST_REPORT_SECTION

    if args.robot is not None or args.ee is not None:
        _resolve(args)  # an unknown robot or frame is bad usage (exit 2)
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


def _cmd_show(args: argparse.Namespace) -> int:
    from ppp_pin import experiments_help

    _check_names([args.name])
    print(experiments_help.render(args.name, **_robot_options_of(args)))
    return 0


def _cmd_model(args: argparse.Namespace) -> int:
    from ppp_pin import modelinfo, robots
    from ppp_pin.errors import DimensionError, NonFiniteError
    from ppp_pin.jsonable import jsonable

    q, dq = _parse_q(args.q), _parse_q(args.dq, "--dq")
    budget = _parse_budget(args.symbolic_budget)
    robot = _resolve(args, kinematics_only=True)  # a URDF without masses: its kinematics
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


def _cmd_robots() -> int:
    from ppp_pin import robots

    for robot in robots.builtin_robots().values():
        source = f"card urdf/{robot.card}" if robot.card else Path(robot.urdf).name
        print(f"{robot.name:9s} ee {robot.ee_frame:15s} {source:22s} {robot.description}")
    return 0


def _cmd_urdf(card_path: str, output: str | None) -> int:
    from ppp_pin import cards
    from ppp_pin._files import check_target, write_text

    if not _is_file(card_path):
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
    max_memory: str | None = None,
    choice: dict[str, object] | None = None,
) -> int:
    from ppp_pin import experiments, resources, theory

    choice = choice or {}
    limit = None if max_memory is None else resources.parse_size(max_memory)
    runs = []
    for chosen in _experiments(names):  # every override and run's size checked before any run
        config = experiments.config(chosen, **choice, **overrides)  # the one configuration
        needed = resources.check_run(chosen, config, limit, experiments.logged_columns)
        runs.append((chosen, config, needed.rows - 1))
    for chosen, config, steps in runs:
        name = experiments.get(chosen).name
        with resources.progress(name, steps):
            result = experiments.run(chosen, config=config, max_memory=limit, **choice)
        paths = result.save(out, plot=plot)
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


def _cmd_report(
    out: str, progress: bool, choice: dict[str, object] | None = None,
    q: list[float] | None = None, files: Sequence[str] = (),
) -> int:
    from ppp_pin import report
    from ppp_pin.errors import DimensionError, NonFiniteError

    if q is not None:  # checked before any experiment runs
        from ppp_pin import _validate, robots

        given = choice or {}
        robot = robots.resolve_robot(given.get("robot"), ee=given.get("ee"))  # type: ignore[arg-type]
        try:
            _validate.vector("q", q, robot.nv)
        except (DimensionError, NonFiniteError) as exc:
            raise UsageError(f"--q: {exc}") from exc
    for file in files:
        if not file.endswith(".py") and ".py:" not in file:
            raise UsageError(f"report takes Python files of your own experiments, got {file!r}")
    names = _experiments(files) if files else None
    outcome = report.build_report(Path(out), progress=progress, q=q, names=names,  # type: ignore[arg-type]
                                  **(choice or {}))  # type: ignore[arg-type]
    print(f"report: {outcome.index}")
    if not outcome.ok:
        print(f"ppp-pin: {outcome.failures} verification(s) failed", file=sys.stderr)
        return 1
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, resources, viewer
    from ppp_pin._files import check_target

    chosen = _one(args.name)
    if args.html:
        check_target(args.html)  # before the run: only a regular file is replaced
    choice = _robot_choice(args)
    resources.check_fps(args.fps, experiments.config(chosen, **choice).dt)
    if not args.html:
        resources.check_port(args.port)
    if args.html:
        path = viewer.export_experiment_html(chosen, Path(args.html), fps=args.fps, **choice)  # type: ignore[arg-type]
        print(f"wrote {path}")
        return 0
    viewer.play_experiment(chosen, fps=args.fps, port=args.port, loop=args.loop, **choice)  # type: ignore[arg-type]
    return 0


def _sweep_keys(items: Sequence[str], option: str) -> dict[str, str]:
    keys: dict[str, str] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise UsageError(f"{option} takes KEY=VALUES, got {item!r}")
        if key in keys:
            raise UsageError(f"{option} {key} is given twice; put every value in one {option}")
        keys[key] = text
    return keys


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, sweep

    chosen = _one(args.name)
    name = experiments.get(chosen).name
    grid = {key: sweep.parse_values(text) for key, text in _sweep_keys(args.set, "--set").items()}
    random = {
        key: sweep.parse_range(text, key)
        for key, text in _sweep_keys(args.random, "--random").items()
    }
    for key, value in _robot_options_of(args).items():  # the robot: a key of every variant
        if value is not None:
            if key in grid:
                raise UsageError(f"--{key} and --set {key}=... both give the {key}")
            grid[key] = [value]
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise UsageError("--scheduler needs an address, e.g. tcp://HOST:8786 (omit it to run "
                         "locally)")
    if args.scheduler is not None and (args.workers is not None or args.oversubscribe):
        raise UsageError("--workers and --oversubscribe set the local workers; with "
                         "--scheduler the cluster's workers run the sweep")
    out = args.out or str(Path(DEFAULT_OUT) / f"sweep-{name}")
    limit = sweep.MAX_VARIANTS if args.max_variants is None else args.max_variants
    sweep.variants(chosen, grid, random, args.samples, args.seed, limit)  # before connecting
    client = None
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise UsageError(
                "--scheduler needs Dask distributed: pip install 'ppp-pin[cluster]'"
            ) from exc
        try:
            sweep.check_scheduler(args.scheduler)  # before any work is sent
            client = Client(args.scheduler, timeout=sweep.SCHEDULER_TIMEOUT)
        except InvalidArgumentError as exc:  # names the address and what the peer did
            raise UsageError(str(exc)) from exc
        except (OSError, TimeoutError, ValueError) as exc:
            raise UsageError(f"cannot use the Dask scheduler {args.scheduler}: {exc}") from exc
    try:
        table = sweep.sweep(
            chosen, grid=grid, random=random, samples=args.samples, seed=args.seed,
            workers=args.workers, client=client, out=out, save_runs=args.save_runs,
            max_variants=limit, progress=False if args.no_progress else None,
            max_memory=args.max_memory, oversubscribe=args.oversubscribe,
        )
    finally:
        if client is not None:
            client.close()
    parallel = table.parallel
    if "max_memory" in parallel.get("limited_by", ()) or (
        parallel.get("asked") is not None and parallel["workers"] < parallel["asked"]
    ):
        print(f"ppp-pin: note: {table.parallel['workers']} worker(s) at once, limited by "
              f"{table.parallel['reason']}", file=sys.stderr)
    failed = f", {table.failed} failed (see their status)" if table.failed else ""
    print(f"{name}: {len(table.rows)} variants{failed}: " + ", ".join(
        str(Path(out) / file) for file in sweep.FILES))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from ppp_pin import compare
    from ppp_pin._files import check_target, write_with

    target = check_target(args.output)  # before the work: only a regular file is replaced
    if target.parent != Path() and not target.parent.is_dir():
        raise UsageError(f"-o {target}: the folder {target.parent} does not exist")
    runs = compare.load(args.results)
    rows = compare.metric_table(runs)
    print(compare.render_table(rows, [run.label for run in runs]))
    figure = compare.figure(runs, rows)
    write_with(target, lambda path: figure.savefig(path, format="png", dpi=100))
    print(f"wrote {target}")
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
    args = parser.parse_args(_join_vectors(sys.argv[1:] if argv is None else argv))
    try:
        if args.command == "list":
            return _cmd_list(args)
        if args.command == "show":
            return _cmd_show(args)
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
                args.max_memory,
                _robot_choice(args),
            )
        if args.command == "report":
            return _cmd_report(
                args.out, not args.no_progress, _robot_options_of(args), _parse_q(args.q),
                args.files,
            )
        if args.command == "view":
            return _cmd_view(args)
        if args.command == "analyze":
            return _cmd_analyze(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        if args.command == "compare":
            return _cmd_compare(args)
    except ExperimentFileError as exc:  # one line: the file and the line
        print(f"ppp-pin: error: {exc}", file=sys.stderr)
        return exc.exit_status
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
        from ppp_pin.robot.cards import CardError  # a robot card that cannot be read: bad input

        return 2 if isinstance(exc, (ExperimentError, OutputTargetError, CardError)) else 1
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
