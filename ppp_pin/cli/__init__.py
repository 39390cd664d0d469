"""The ``ppp-pin`` command (also ``python -m ppp_pin``): :func:`main` here, one module per
group of commands (:mod:`.robots`, :mod:`.runs`, :mod:`.studies`), what they share in
:mod:`.common`.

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
import sys
import traceback
from collections.abc import Sequence

from ppp_pin.cli import robots, runs, studies
from ppp_pin.cli.common import DEFAULT_OUT, UsageError
from ppp_pin.errors import ExperimentError, ExperimentFileError, OutputTargetError, PppPinError

__all__ = ["DEFAULT_OUT", "UsageError", "main"]

#: Options whose value is a list of numbers that may start with '-' (--q -0.5,0.1).
_VECTOR_OPTIONS = ("--q", "--dq")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ppp-pin",
        description="Kinematics, dynamics and control of the report's PPP robot on Pinocchio.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on failure")
    parser.add_argument("--version", action="version", version=f"ppp-pin {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in (robots, runs, studies):
        group.add_parsers(commands)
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


def _version() -> str:
    """The installed distribution's version (the source tree's when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ppp-pin")
    except PackageNotFoundError:
        from ppp_pin import __version__

        return f"{__version__} (not installed)"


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
        return args.handler(args)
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
