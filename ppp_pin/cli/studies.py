"""``ppp-pin sweep`` and ``compare``: one experiment over a grid of overrides, and saved runs
side by side (:mod:`ppp_pin.studies`)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ppp_pin.cli.common import (
    DEFAULT_OUT,
    NAME_HELP,
    UsageError,
    one,
    robot_options,
    robot_options_of,
)
from ppp_pin.errors import InvalidArgumentError

_SWEEP_OPTIONS: tuple[tuple[str, dict[str, object]], ...] = (
    ("--set", dict(action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a swept key and its values (repeatable; the grid is the product)")),
    ("--random", dict(action="append", default=[], metavar="KEY=LOW:HIGH",
                      help="a key drawn uniformly in [LOW, HIGH) (repeatable; needs --samples)")),
    ("--samples", dict(type=int, metavar="N", help="random draws per grid point")),
    ("--seed", dict(type=int, default=0, metavar="S", help="seed of the draws (default 0)")),
    ("--workers", dict(type=int, metavar="N", help="local worker processes (default: all "
                       "cores; never more than the variants, the cores, or what --max-memory "
                       "holds)")),
    ("--oversubscribe", dict(action="store_true", help="allow --workers above the cores "
                             "(variants that wait rather than compute)")),
    ("--max-memory", dict(default=None, metavar="SIZE", help="the memory the sweep may take, "
                          "e.g. 8G (default 2G): the workers at once x the largest run's "
                          "estimate; fewer workers run when more do not fit")),
    ("--scheduler", dict(metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://HOST:8786 "
                         "(pip install 'ppp-pin[cluster]'); the scheduler must answer Dask's "
                         "handshake within 10 s")),
    ("--save-runs", dict(action="store_true",
                         help="also write each variant's files to DIR/runs/")),
    ("--max-variants", dict(type=int, metavar="N", help="refuse larger sweeps (default "
                            "ppp_pin.sweep.MAX_VARIANTS, 10000)")),
    ("--out", dict(metavar="DIR", help=f"output folder (default {DEFAULT_OUT}/sweep-NAME)")),
    ("--no-progress", dict(action="store_true", help="no progress bar")),
)
"""The options of ``sweep``, in the order ``--help`` gives them."""


def add_parsers(commands: argparse._SubParsersAction) -> None:
    """The commands of this module, each with its handler (``args.handler``)."""
    sweep = commands.add_parser(
        "sweep",
        help="run one experiment over a grid of overrides: DIR/sweep.csv, sweep.json, figures",
        description="Values: --set Kp=100,200 gives two scalars; list values are separated "
        "by ';': --set 'Kp=[500,400,300];[250,200,150]' gives two vector gains. The grid is "
        "the product of every --set; --random draws --samples uniform values per grid point.",
    )
    sweep.add_argument("name", metavar="NAME", help=NAME_HELP)
    robot_options(sweep)
    for option, settings in _SWEEP_OPTIONS:
        sweep.add_argument(option, **settings)  # type: ignore[arg-type]
    sweep.set_defaults(handler=_sweep)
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
    compare.set_defaults(handler=_compare)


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


def _sweep(args: argparse.Namespace) -> int:
    from ppp_pin import experiments, sweep

    chosen = one(args.name)
    name = experiments.get(chosen).name
    grid = {key: sweep.parse_values(text) for key, text in _sweep_keys(args.set, "--set").items()}
    random = {
        key: sweep.parse_range(text, key)
        for key, text in _sweep_keys(args.random, "--random").items()
    }
    for key, value in robot_options_of(args).items():  # the robot: a key of every variant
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


def _compare(args: argparse.Namespace) -> int:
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
