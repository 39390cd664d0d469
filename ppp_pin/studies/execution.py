"""Parameter sweeps: one experiment run over a grid (and random samples) of its overrides.

>>> from ppp_pin import sweep
>>> table = sweep.sweep("joint_pd_gravity", grid={"Kp": [100, 400], "Kd": [20, 80]},
...                     out="out/sweep")                                 # doctest: +SKIP
>>> [row["final_error_norm"] for row in table.rows]                     # doctest: +SKIP

The variants are the product of the grid's value lists, in the order the keys are given (the
last key changes fastest), each combined with every random sample (``random={KEY: (low,
high)}``: ``samples`` draws of every key, uniform in [low, high), from
``numpy.random.default_rng(seed)``, keys in the given order). Every variant's configuration
is built with :func:`ppp_pin.experiments.config` before anything runs, so an unknown key, a
refused value or too many variants (more than ``max_variants``, default
:data:`MAX_VARIANTS`) raise :class:`~ppp_pin.errors.ExperimentError` and nothing is run or
written.

The variants then run in parallel: in local worker processes (``workers``, all cores by
default; ``workers=1`` runs them one after another in this process) or on a Dask distributed
cluster (``client``, a ``dask.distributed.Client``; ``pip install "ppp-pin[cluster]"``). The
rows are the same whatever the worker count or the scheduler: each variant is one
deterministic simulation and the rows are ordered by variant, not by completion. A worker
sends back only the summary's scalar metrics and the main signal decimated to at most
:data:`SIGNAL_POINTS` samples (``save_runs`` writes each variant's full result files under
``out/runs/<variant>/`` on the worker's file system).

Each row holds the variant's id, its override values, ``status`` (``"ok"`` or the error of
a variant that diverged or was refused while running: one bad variant never ends the sweep),
``settled``, ``saturated``, ``limit_events`` (the number of joint-limit events) and every
scalar metric of ``NAME.json``, a vector metric flattened to ``KEY[i]`` columns.

``settled``: the result's metric of that name, the one rule of :func:`ppp_pin.envelope.settled`
(:func:`ppp_pin.settling.at_rest` on q and q̇ over the last 10 % of the run).

The main signal (:func:`main_signal`): the contact force along the normal, n·h_e [N], for
the force-control experiments (a desired force ``f_d``); else the norm of the task-space
error |x_d − x_e| [m] where there is a task reference ``x_d``; else the norm of the joint
error |q_d − q| [m or rad]; else |x_e| [m].
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin import settling
from ppp_pin.errors import (
    ExperimentError,
    FrameNotFoundError,
    InvalidArgumentError,
    SimulationError,
    URDFError,
)
from ppp_pin.jsonable import jsonable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "HANDSHAKE_BYTES",
    "MAX_VARIANTS",
    "SCHEDULER_TIMEOUT",
    "SIGNAL_POINTS",
    "SweepTable",
    "check_scheduler",
    "flatten_metrics",
    "main_signal",
    "parse_range",
    "parse_values",
    "sweep",
    "variants",
]

MAX_VARIANTS = 10_000
"""The largest sweep :func:`sweep` accepts unless ``max_variants`` says otherwise."""

SIGNAL_POINTS = 400
"""At most this many samples of each variant's main signal come back for the overlay."""

SCHEDULER_TIMEOUT = 10.0
"""[s] the longest wait for a Dask scheduler: to connect, and for its handshake."""

HANDSHAKE_BYTES = 65536
"""The largest handshake a Dask scheduler sends first (its comm options: about 60 bytes)."""

FILES = ("sweep.csv", "sweep.json", "sweep_overlay.png", "sweep_metrics.png")

_FIXED_COLUMNS = ("status", "settled", "saturated", "limit_events")


# --- the variants --------------------------------------------------------------------------


def parse_values(text: str) -> list[Any]:
    """The values of ``--set KEY=TEXT``: ``100,200`` is two scalars; values that are lists are
    separated by ``;``: ``[1,2,3];[4,5,6]`` is two 3-vectors and ``[1,2,3]`` one.

    The rule: the values are separated by ``;`` when the text holds a ``;`` or a ``[``, else
    by ``,``. Each value is read as JSON (numbers, lists, ``true``/``false``, ``null``) and,
    when it is not JSON, kept as the string (``integrator=euler,rk4``).

    Raises:
        ExperimentError: an empty value list or an empty value.
    """
    separator = ";" if (";" in text or "[" in text) else ","
    values = []
    for piece in text.split(separator):
        piece = piece.strip()
        if not piece:
            raise ExperimentError(
                f"empty value in {text!r} (values are separated by {separator!r})"
            )
        try:
            values.append(json.loads(piece))
        except json.JSONDecodeError:
            if piece.startswith("["):
                raise ExperimentError(f"{piece!r} in {text!r} is not a JSON list") from None
            values.append(piece)
    return values


def parse_range(text: str, key: str = "random") -> tuple[float, float]:
    """``LOW:HIGH`` of ``--random KEY=LOW:HIGH`` as two finite numbers, low <= high, whose
    difference is finite too (the message names ``key``)."""
    low, sep, high = text.partition(":")
    try:
        bounds = (float(low), float(high))
    except ValueError:
        bounds = None
    if not sep or bounds is None:
        raise ExperimentError(f"a random range is LOW:HIGH (two numbers), got {text!r}")
    return _check_range(key, bounds)


def _check_range(key: str, bounds: Any) -> tuple[float, float]:
    if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
        raise ExperimentError(f"random range of {key} must be (low, high), got {bounds!r}")
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        message = f"random range of {key} must be two numbers, got {bounds!r}"
        raise ExperimentError(message) from None
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise ExperimentError(
            f"random range of {key} must be finite numbers with low <= high, got {bounds!r}"
        )
    if not math.isfinite(high - low):  # numpy draws low + (high - low) u
        raise ExperimentError(
            f"random range of {key} is too wide: high - low = {high:g} - ({low:g}) overflows "
            f"a float (at most {sys.float_info.max:.4g}); narrow it"
        )
    return low, high


def variants(
    name: str,
    grid: Mapping[str, Sequence[Any]] | None = None,
    random: Mapping[str, Sequence[float]] | None = None,
    samples: int | None = None,
    seed: int = 0,
    max_variants: int = MAX_VARIANTS,
) -> list[dict[str, Any]]:
    """Every variant's overrides, each checked with :func:`ppp_pin.experiments.config`.

    Args:
        name: the experiment.
        grid: ``{KEY: [value, ...]}``; the variants are the product of the lists (the last
            key fastest). A value may itself be a list (a vector gain).
        random: ``{KEY: (low, high)}``: ``samples`` uniform draws of each key, combined with
            every grid point (``len(grid product) * samples`` variants).
        samples: the number of random draws (required with ``random``, refused without).
        seed: the seed of ``numpy.random.default_rng``.
        max_variants: the largest number of variants accepted.

    Raises:
        ExperimentError: an unknown experiment or key, a value the configuration refuses
            (naming the variant), an empty value list, a key both in the grid and random, or
            more variants than ``max_variants``.
    """
    return _variants(name, grid, random, samples, seed, max_variants)[0]


def _variants(
    name: str,
    grid: Mapping[str, Sequence[Any]] | None,
    random: Mapping[str, Sequence[float]] | None,
    samples: int | None,
    seed: int,
    max_variants: int,
) -> tuple[list[dict[str, Any]], list[Any]]:
    """:func:`variants` and each variant's configuration."""
    from ppp_pin import experiments

    experiments.get(name)
    grid = {key: jsonable(v) if isinstance(v, np.ndarray) else v for key, v in (grid or {}).items()}
    random = dict(random or {})
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise ExperimentError(
                f"grid values of {key} must be a non-empty list of values, got {values!r}"
            )
    both = sorted(set(grid) & set(random))
    if both:
        raise ExperimentError(f"key(s) {both} are both in the grid and random")
    bounds = {key: _check_range(key, value) for key, value in random.items()}
    if random and (not isinstance(samples, int) or isinstance(samples, bool) or samples < 1):
        raise ExperimentError(f"random keys need samples, a whole number >= 1, got {samples!r}")
    if not random and samples is not None:
        raise ExperimentError("samples is given without any random key")
    if isinstance(max_variants, bool) or not isinstance(max_variants, int) or max_variants < 1:
        raise ExperimentError(f"max_variants must be a whole number >= 1, got {max_variants!r}")
    draws = int(samples) if random else 1
    total = math.prod(len(values) for values in grid.values()) * draws
    if total > max_variants:
        sizes = " x ".join([str(len(v)) for v in grid.values()] + ([str(draws)] if random else []))
        raise ExperimentError(
            f"the sweep has {total} variants ({sizes}), more than the limit {max_variants}; "
            "use fewer values or raise max_variants (--max-variants)"
        )
    rng = np.random.default_rng(seed)
    random_draws = {key: rng.uniform(low, high, draws).tolist() for key, (low, high) in
                    bounds.items()}
    out = []
    for point in itertools.product(*grid.values()):
        for k in range(draws):
            overrides = dict(zip(grid, point))
            overrides.update({key: values[k] for key, values in random_draws.items()})
            out.append(overrides)
    return out, _configs(name, out)


def _configs(name: str, overrides: Sequence[dict[str, Any]]) -> list[Any]:
    """Each variant's configuration (:func:`ppp_pin.experiments.config`); a refused one raises
    ExperimentError naming the variant."""
    from ppp_pin import experiments

    width = _id_width(len(overrides))
    configs = []
    for index, values in enumerate(overrides):
        try:
            configs.append(experiments.config(name, **values))
        except (ExperimentError, FrameNotFoundError, URDFError) as exc:  # a robot key's too
            raise ExperimentError(
                f"variant {_variant_id(index, width)} ({_describe(values)}) refused: {exc}"
            ) from exc
    return configs


def _id_width(total: int) -> int:
    return max(4, len(str(max(total - 1, 0))))


def _variant_id(index: int, width: int) -> str:
    return f"v{index:0{width}d}"


def _describe(overrides: Mapping[str, Any]) -> str:
    described = (f"{key}={json.dumps(jsonable(v))}" for key, v in overrides.items())
    return ", ".join(described) or "defaults"


# --- one variant, in a worker ----------------------------------------------------------------


def flatten_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """Scalar metrics by name, a list metric as ``KEY[i]`` (``KEY[i][j]`` for a matrix).

    Numbers, booleans and None (a metric that does not apply) are kept; text metrics (a
    description of an identity, say) are not metrics to tabulate and are left out. The JSON
    strings ``"inf"``/``"-inf"`` become ±∞.
    """
    flat: dict[str, Any] = {}

    def visit(key: str, value: Any) -> None:
        if isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                visit(f"{key}[{i}]", item)
        elif value in ("inf", "-inf"):
            flat[key] = float(value)
        elif value is None or isinstance(value, (bool, int, float)):
            flat[key] = value

    for key, value in metrics.items():
        visit(key, value)
    return flat


def main_signal(
    arrays: Mapping[str, np.ndarray], normal: Sequence[float] | None = None
) -> tuple[str, np.ndarray]:
    """The one signal that shows how a run went, and its label with unit.

    Args:
        arrays: the result's arrays (``ExperimentResult.npz_arrays()`` or a loaded
            ``NAME.npz``).
        normal: the contact normal n (any length, it is normalised), or None without an
            environment.

    Returns:
        (label, s) with s (N,): n·h_e [N] where there is a desired force ``f_d`` and a
        normal; |x_d − x_e| [m] where there is ``x_d``; |q_d − q| where there is ``q_d``;
        else |x_e| [m].
    """
    if "f_d" in arrays and normal is not None:
        n = np.asarray(normal, dtype=float)
        return "n·h_e [N]", np.asarray(arrays["h_e"]) @ (n / np.linalg.norm(n))
    if "x_d" in arrays:
        return "|x_d − x_e| [m]", np.linalg.norm(arrays["x_d"] - arrays["x"], axis=1)
    if "q_d" in arrays:
        return "|q_d − q| [m or rad]", np.linalg.norm(arrays["q_d"] - arrays["q"], axis=1)
    return "|x_e| [m]", np.linalg.norm(arrays["x"], axis=1)


def _decimate(t: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most SIGNAL_POINTS samples, evenly spread, the first and the last included."""
    index = np.unique(np.linspace(0, t.size - 1, min(t.size, SIGNAL_POINTS)).round().astype(int))
    return t[index].copy(), s[index].copy()


def _run_variant(
    name: str, overrides: dict[str, Any], runs_dir: str | None, max_memory: int | None = None
) -> dict[str, Any]:
    """Run one variant; what comes back is small: its flags, scalar metrics, decimated signal."""
    import time

    from ppp_pin import experiments

    cpu_start = time.process_time()
    try:
        result = experiments.run(name, max_memory=max_memory, **overrides)
        if runs_dir is not None:
            result.save(runs_dir, plot=False)
        summary = result.summary()
        environment = summary["environment"]  # NAME.json's: the same normal compare reads
        label, s = main_signal(result.npz_arrays(), None if environment is None else
                               environment["normal"])
    except Exception as exc:  # any failure: the row reports it, the sweep goes on
        return {"status": f"{type(exc).__name__}: {exc}",
                "cpu_s": time.process_time() - cpu_start}
    metrics = flatten_metrics(summary["metrics"])
    t = result.sim.t
    flag = metrics.pop("settled")  # every NAME.json has it (ExperimentResult.summary)
    t_small, s_small = _decimate(t, s)
    return {
        "status": "ok",
        "settled": bool(flag),
        "saturated": bool(summary["saturated"]),
        "limit_events": len(summary["limit_events"]),
        "metrics": metrics,
        "signal_label": label,
        "trace": (t_small, s_small),
        "cpu_s": time.process_time() - cpu_start,
    }


def _run_batch(
    name: str,
    batch: Sequence[tuple[int, str, dict[str, Any]]],
    runs_dir: str | None,
    max_memory: int | None = None,
) -> list[tuple[int, dict[str, Any]]]:
    """The variants of one task: ``(index, variant id, overrides)`` each."""
    return [
        (index, _run_variant(name, overrides, None if runs_dir is None else
                             os.path.join(runs_dir, variant_id), max_memory))
        for index, variant_id, overrides in batch
    ]


# --- the table -----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SweepTable:
    """A sweep's outcome: one row per variant that ran, in variant order.

    Attributes:
        name: the experiment.
        parameters: the swept keys (grid keys, then random keys).
        spec: ``{KEY: {"grid": [values]} or {"random": [low, high]}}``, plus ``samples`` and
            ``seed`` as given.
        columns: the table's columns: ``variant``, the parameters, ``status``, ``settled``,
            ``saturated``, ``limit_events``, then every metric column in first-seen order.
        rows: ``{column: value}`` per variant (a missing metric is None).
        total: the number of variants of the sweep.
        complete: False when the sweep was interrupted (rows then has fewer than total).
        signal_label: the main signal's name and unit.
        traces: per row, (t [s], s) the main signal decimated, or None for a failed variant.
        elapsed: seconds: ``validate``, ``run`` and ``write`` (wall clock, this process),
            ``variants_cpu`` (the CPU time of the variants themselves, summed over workers).
        sweep_id: the sweep's id (a uuid4 in hex), written into each of its files: the
            ``sweep_id`` of sweep.json, the last column of sweep.csv and the ``sweep_id``
            text chunk of both PNGs, so a file of another sweep is told apart.
        parallel: how the variants ran: ``workers`` (at once), ``asked`` (the ``workers``
            given, None for the default), ``cores``, ``run_bytes`` (the largest run's memory
            estimate), ``max_memory`` [B], ``limited_by`` (``"variants"``, ``"cores"``,
            ``"max_memory"``: what lowered the workers) and ``reason`` (the same in words).
    """

    name: str
    parameters: tuple[str, ...]
    spec: Mapping[str, Any]
    columns: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    total: int
    complete: bool
    signal_label: str
    traces: tuple[tuple[np.ndarray, np.ndarray] | None, ...]
    elapsed: Mapping[str, float]
    sweep_id: str = ""
    parallel: Mapping[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        """The number of rows whose status is not ``ok``."""
        return sum(row["status"] != "ok" for row in self.rows)

    def summary(self) -> dict[str, Any]:
        """The content of ``sweep.json`` (strict JSON: NaN as null, ±∞ as "inf"/"-inf")."""
        return jsonable(
            {
                "name": self.name,
                "sweep_id": self.sweep_id,
                "parameters": list(self.parameters),
                "spec": dict(self.spec),
                "variants": self.total,
                "done": len(self.rows),
                "failed": self.failed,
                "complete": self.complete,
                "signal": self.signal_label,
                "settled_rule": (
                    f"the run's metric 'settled': q and dq at rest over the last "
                    f"{settling.WINDOW:.0%} of the run (ppp_pin.settling.at_rest)"
                ),
                "columns": list(self.columns),
                "rows": list(self.rows),
                "elapsed_s": dict(self.elapsed),
                "parallel": dict(self.parallel),
            }
        )

    def csv_text(self) -> str:
        """The table as CSV: a header of :attr:`columns` and ``sweep_id``, one line per row;
        lists as JSON, None as an empty cell, booleans as true/false, the sweep's id last."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([*self.columns, "sweep_id"])
        for row in self.rows:
            writer.writerow([*(_cell(row.get(column)) for column in self.columns),
                             self.sweep_id])
        return buffer.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return json.dumps(jsonable(value))


def _table(
    name: str,
    overrides: Sequence[dict[str, Any]],
    outcomes: Mapping[int, dict[str, Any]],
    spec: Mapping[str, Any],
    parameters: tuple[str, ...],
    complete: bool,
    elapsed: Mapping[str, float],
) -> SweepTable:
    width = _id_width(len(overrides))
    metric_columns: dict[str, None] = {}
    for index in sorted(outcomes):
        metric_columns.update(dict.fromkeys(outcomes[index].get("metrics", {})))
    columns = ("variant", *parameters, *_FIXED_COLUMNS, *metric_columns)
    rows, traces = [], []
    label = next((o["signal_label"] for o in outcomes.values() if "signal_label" in o), "")
    for index in sorted(outcomes):
        outcome = outcomes[index]
        row = {"variant": _variant_id(index, width), **jsonable(overrides[index])}
        row.update({key: outcome.get(key) for key in _FIXED_COLUMNS})
        metrics = outcome.get("metrics", {})
        row.update({key: metrics.get(key) for key in metric_columns})
        rows.append(row)
        traces.append(outcome.get("trace"))
    return SweepTable(
        name=name,
        parameters=parameters,
        spec=spec,
        columns=columns,
        rows=tuple(rows),
        total=len(overrides),
        complete=complete,
        signal_label=label,
        traces=tuple(traces),
        elapsed=dict(elapsed),
    )


# --- running -------------------------------------------------------------------------------


def _batches(
    overrides: Sequence[dict[str, Any]], workers: int
) -> list[list[tuple[int, str, dict[str, Any]]]]:
    """Variants grouped into tasks: at least 8 tasks per worker, at most 8 variants a task."""
    width = _id_width(len(overrides))
    size = max(1, min(8, len(overrides) // (8 * max(workers, 1))))
    items = [(i, _variant_id(i, width), o) for i, o in enumerate(overrides)]
    return [items[i : i + size] for i in range(0, len(items), size)]


def _run_local(
    name: str,
    batches: list[list[tuple[int, str, dict[str, Any]]]],
    runs_dir: str | None,
    workers: int,
    collect: Callable[[list[tuple[int, dict[str, Any]]]], None],
    max_memory: int | None = None,
) -> None:
    """Run the batches here (one worker) or in ``workers`` processes started by "spawn", so
    that each is this process's child and gets the report's set-up
    (:func:`ppp_pin._signals.init_worker`): Ctrl-C is left to this process, SIGTERM ends a
    worker at once, and Linux ends every worker when this process dies, even by SIGKILL."""
    workers = min(workers, len(batches))
    if workers <= 1:
        for batch in batches:
            collect(_run_batch(name, batch, runs_dir, max_memory))
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    from ppp_pin._signals import init_worker, interrupt_blocked

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(),))
    try:
        with interrupt_blocked():  # the workers are started by the first submissions
            pending = {pool.submit(_run_batch, name, batch, runs_dir, max_memory)
                       for batch in batches}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                collect(future.result())
    except BrokenProcessPool as exc:
        _terminate(pool)
        raise SimulationError(f"a sweep worker process ended abruptly ({exc})") from exc
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


def _terminate(pool: Any) -> None:
    """Cancel the queued tasks and end the running workers now (Ctrl-C, or a failure)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public way
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5)


def _run_dask(
    name: str,
    batches: list[list[tuple[int, str, dict[str, Any]]]],
    runs_dir: str | None,
    client: Any,
    collect: Callable[[list[tuple[int, dict[str, Any]]]], None],
    max_memory: int | None = None,
) -> None:
    from distributed import as_completed

    futures = [client.submit(_run_batch, name, batch, runs_dir, max_memory, pure=False)
               for batch in batches]
    try:
        for future in as_completed(futures):
            collect(future.result())
    except Exception as exc:  # the variants catch their own errors: this is the cluster's
        client.cancel(futures)
        raise SimulationError(f"the Dask cluster failed to run the sweep: {exc!r}") from exc
    except BaseException:
        client.cancel(futures)
        raise


def sweep(
    name: str,
    grid: Mapping[str, Sequence[Any]] | None = None,
    random: Mapping[str, Sequence[float]] | None = None,
    samples: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    client: Any = None,
    out: str | os.PathLike[str] | None = None,
    save_runs: bool = False,
    max_variants: int = MAX_VARIANTS,
    progress: bool | None = None,
    on_variant: Callable[[int, int], None] | None = None,
    max_memory: int | str | None = None,
    oversubscribe: bool = False,
) -> SweepTable:
    """Run experiment ``name`` (a catalogue name or an :class:`~ppp_pin.Experiment` of your
    own, whose fields the keys then name) over a grid and random samples of its overrides.

    Args:
        name, grid, random, samples, seed, max_variants: the variants, see :func:`variants`.
        workers: local worker processes (default: all cores this process may run on); 1 runs
            the variants one after another in this process. Never more than the variants,
            nor (unless ``oversubscribe``) than the cores, nor than ``max_memory`` holds.
            Ignored with ``client``.
        client: a ``dask.distributed.Client``: run the variants on its cluster instead.
        out: the folder for ``sweep.csv``, ``sweep.json``, ``sweep_overlay.png`` and
            ``sweep_metrics.png`` (each written whole or not at all); None writes nothing.
        save_runs: also write each variant's ``NAME.npz`` and ``NAME.json`` (no scope PNG)
            under ``out/runs/<variant>/``.
        progress: a progress bar on stderr; None shows it when stderr is a terminal.
        on_variant: called as ``on_variant(done, total)`` in this process after each
            finished variant.
        max_memory: the memory [B] (or ``"8G"``) the local sweep may take, default
            :data:`ppp_pin.resources.DEFAULT_MAX_MEMORY`: the workers that run at once times
            the largest run's estimate (:func:`ppp_pin.resources.check_sweep`); fewer workers
            run when more do not fit, and each run is held to it as well.
        oversubscribe: allow more workers than cores (variants that wait rather than compute,
            a measurement of the pool itself); the default caps them at the cores, since
            more only share the same cores and take more memory.

    Returns:
        The :class:`SweepTable`.

    Raises:
        ExperimentError: a refused sweep (see :func:`variants`), or one run alone above
            ``max_memory``, before anything runs.
        InvalidArgumentError: ``workers`` < 1, or ``save_runs`` without ``out``.
        OutputTargetError: one of the four files in ``out`` exists and is not a regular file
            (before anything runs).
        KeyboardInterrupt: Ctrl-C: every worker is cancelled and, with ``out``, the files
            hold the variants finished so far with ``"complete": false`` in sweep.json.
        SimulationError: a worker process died (not a variant's error, which its row
            reports) or the Dask cluster failed; the files are written as for Ctrl-C.

    The four files are one set (:func:`write`): a Ctrl-C while they are being written leaves
    the folder as it was.
    """
    import time
    import uuid

    from ppp_pin import resources

    start = time.perf_counter()
    asked = workers
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidArgumentError(f"workers must be a whole number >= 1, got {workers!r}")
    if save_runs and out is None:
        raise InvalidArgumentError("save_runs needs an output folder (out)")
    limit = resources.DEFAULT_MAX_MEMORY if max_memory is None else resources.parse_size(
        max_memory)
    from ppp_pin import experiments

    label = experiments.get(name).name
    overrides, configs = _variants(name, grid, random, samples, seed, max_variants)
    parallel = _parallel(name, configs, asked, limit, oversubscribe)
    workers = parallel["workers"]
    grid, random = dict(grid or {}), dict(random or {})
    parameters = (*grid, *random)
    spec: dict[str, Any] = {key: {"grid": list(values)} for key, values in grid.items()}
    spec.update({key: {"random": list(_check_range(key, b))} for key, b in random.items()})
    if random:
        spec.update(samples=samples, seed=seed)
    directory = None
    if out is not None:
        from ppp_pin._files import check_targets, output_directory

        directory = output_directory(out)
        check_targets(directory, FILES)  # before the run, not after it
    runs_dir = str(directory / "runs") if save_runs and directory is not None else None
    elapsed = {"validate": time.perf_counter() - start}

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=len(overrides), desc=label, unit="run", disable=not show)
    outcomes: dict[int, dict[str, Any]] = {}

    def collect(finished: list[tuple[int, dict[str, Any]]]) -> None:
        for index, outcome in finished:
            outcomes[index] = outcome
            bar.update()
            if on_variant is not None:
                on_variant(len(outcomes), len(overrides))

    complete = False
    sweep_id = uuid.uuid4().hex
    run_start = time.perf_counter()
    try:
        if client is not None:
            _run_dask(name, _batches(overrides, _dask_workers(client)), runs_dir, client, collect,
                      limit)
        else:
            _run_local(name, _batches(overrides, workers), runs_dir, workers, collect, limit)
        complete = True
    finally:
        bar.close()
        elapsed["run"] = time.perf_counter() - run_start
        elapsed["variants_cpu"] = sum(outcome.get("cpu_s", 0.0) for outcome in outcomes.values())
        table = dataclasses.replace(
            _table(label, overrides, outcomes, spec, parameters, complete, elapsed),
            sweep_id=sweep_id, parallel=parallel if client is None else {"dask": True},
        )
        if directory is not None:
            write_start = time.perf_counter()
            write(table, directory)
            elapsed["write"] = time.perf_counter() - write_start
    return dataclasses.replace(table, elapsed=dict(elapsed))


def _cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # no affinity on this platform
        return os.cpu_count() or 1


def _parallel(
    name: str,
    configs: Sequence[Any],
    asked: int | None,
    limit: int,
    oversubscribe: bool,
) -> dict[str, Any]:
    """The local workers: the asked number (default the cores), at most the variants, the
    cores (unless ``oversubscribe``) and what ``limit`` holds of the largest run."""
    from ppp_pin import experiments, resources

    cores = _cores()
    workers = cores if asked is None else asked
    reasons: dict[str, str] = {}
    if workers > len(configs):
        workers = len(configs)
        reasons["variants"] = f"{len(configs)} variant(s)"
    if workers > cores and not oversubscribe:
        workers = cores
        reasons["cores"] = f"{cores} core(s) (oversubscribe=True, --oversubscribe, for more)"
    fit, run = resources.check_sweep(
        name, configs, workers, limit,
        group=lambda config: (getattr(config, "robot", None), getattr(config, "ee", None)),
        count=experiments.logged_columns,
    )
    if fit < workers:
        reasons["max_memory"] = (
            f"max_memory = {resources.format_size(limit)}, which holds {fit} run(s) of "
            f"{resources.format_size(run.bytes)} at once"
        )
        workers = fit
    return {"workers": workers, "asked": asked, "cores": cores, "run_bytes": run.bytes,
            "max_memory": limit, "limited_by": list(reasons), "reason": "; ".join(
                reasons.values())}


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """Check, before any work is sent, that a Dask scheduler answers at ``address``.

    A TCP address (``tcp://HOST:PORT``, ``HOST:PORT`` or ``HOST``, port 8786 by default) is
    connected to within ``timeout`` [s] (default :data:`SCHEDULER_TIMEOUT`), and the first
    message, which a Dask scheduler sends unasked (its comm handshake: a length, then msgpack
    frames, about 60 bytes), must arrive
    within ``timeout`` too, be at most :data:`HANDSHAKE_BYTES` long and decode to Dask's
    handshake (a mapping with ``compression`` and ``pickle-protocol``). So a server that
    answers junk is refused without allocating what its first bytes claim, and one that
    accepts and never answers is refused after ``timeout``. Other schemes (``tls://``, ...)
    are left to Dask's own connection, with the same time-out.

    Raises:
        InvalidArgumentError: an empty address, or a peer that is not a Dask scheduler
            (naming what it did).
        OSError: no connection within ``timeout`` (refused, unreachable, timed out).
    """
    import socket
    import struct

    from distributed.comm.addressing import parse_address, parse_host_port

    timeout = SCHEDULER_TIMEOUT if timeout is None else timeout
    if not isinstance(address, str) or not address.strip():
        raise InvalidArgumentError(
            f"a Dask scheduler address is tcp://HOST:PORT, got {address!r}"
        )
    try:
        scheme, location = parse_address(address.strip())
        if scheme != "tcp":
            return
        host, port = parse_host_port(location, default_port=8786)
    except ValueError as exc:
        raise InvalidArgumentError(f"{address!r} is not a Dask scheduler address: {exc}") from exc

    def refuse(what: str) -> InvalidArgumentError:
        return InvalidArgumentError(f"{address} is not a Dask scheduler: {what}")

    with socket.create_connection((host, port), timeout=timeout) as connection:
        connection.settimeout(timeout)

        def receive(size: int) -> bytes:
            data = b""
            while len(data) < size:
                try:
                    chunk = connection.recv(size - len(data))
                except TimeoutError:
                    raise refuse(f"no handshake within {timeout:g} s") from None
                if not chunk:
                    raise refuse(f"it closed the connection after {len(data)} byte(s)")
                data += chunk
            return data

        (size,) = struct.unpack("Q", receive(8))  # as distributed.comm.tcp reads it
        if not 0 < size <= HANDSHAKE_BYTES:
            raise refuse(f"its first message claims {size:,} bytes (a Dask handshake is about "
                         f"60, at most {HANDSHAKE_BYTES:,})")
        body = receive(size)
    try:
        from distributed.protocol import loads
        from distributed.protocol.utils import unpack_frames

        frames, more = unpack_frames(body, partial=True)
        handshake = loads(frames) if not more else None
    except Exception as exc:  # whatever junk makes the decoder raise
        raise refuse(f"its first message does not decode ({type(exc).__name__})") from None
    if not isinstance(handshake, Mapping) or not {"compression", "pickle-protocol"} <= set(
        handshake
    ):
        raise refuse("its first message is not a Dask handshake")


def _dask_workers(client: Any) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # only the task size depends on it
        return 1


# --- files and figures ---------------------------------------------------------------------


def write(table: SweepTable, directory: str | os.PathLike[str]) -> dict[str, Path]:
    """Write the sweep's four files into ``directory`` as one set, as a run's files are
    (:func:`ppp_pin._files.publish_set`: staged, then published under the folder's lock and
    journal): two sweeps into one folder leave the four files of one of them, and a failure
    or a Ctrl-C before the publication leaves the folder as it was. Each file carries
    ``table.sweep_id``.

    Raises:
        OutputTargetError: a target exists and is not a regular file.
        ResultFileError: the folder cannot be written (it then holds what it held).
    """
    from ppp_pin._files import check_targets, output_directory, publish_set, staging
    from ppp_pin.errors import ResultFileError

    folder = output_directory(directory)
    check_targets(folder, FILES)
    metadata = {"sweep_id": table.sweep_id, "Software": "ppp-pin"}
    try:
        with staging(folder) as stage:
            staged = {file: stage / file for file in FILES}
            staged["sweep.csv"].write_text(table.csv_text(), encoding="utf-8")
            staged["sweep.json"].write_text(
                json.dumps(table.summary(), indent=2, allow_nan=False) + "\n", encoding="utf-8"
            )
            for file, draw in (("sweep_overlay.png", overlay_figure),
                               ("sweep_metrics.png", metrics_figure)):
                draw(table).savefig(staged[file], format="png", dpi=100, metadata=metadata)
            return publish_set(folder, stage, staged)
    except ResultFileError:
        raise
    except OSError as exc:
        raise ResultFileError(f"cannot write the sweep's files to {folder}: {exc}") from exc


def _varying(table: SweepTable) -> list[str]:
    """The swept keys that take more than one value among the rows."""
    return [key for key in table.parameters
            if len({json.dumps(row[key]) for row in table.rows}) > 1]


def _axis_values(table: SweepTable, key: str) -> tuple[np.ndarray, list[str] | None]:
    """Each row's value of ``key`` as a number, with tick labels when the values are not
    scalar numbers (then the number is the value's rank in order of appearance)."""
    values = [row[key] for row in table.rows]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    labels = list(dict.fromkeys(json.dumps(v) for v in values))
    return np.array([labels.index(json.dumps(v)) for v in values], dtype=float), labels


def overlay_figure(table: SweepTable) -> Figure:
    """Every variant's main signal over time, coloured by the first swept key (colorbar)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import BoundaryNorm, Normalize
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, 5), layout="constrained")
    axis = figure.add_subplot()
    state = "" if table.complete else f" (interrupted: {len(table.rows)} of {table.total})"
    axis.set_title(f"{table.name}: {len(table.rows)} variants{state}")
    ran = [i for i, trace in enumerate(table.traces) if trace is not None]
    varying = _varying(table)
    key = varying[0] if varying else None
    if key is None:
        colour, labels, name = np.arange(len(table.rows), dtype=float), None, "variant"
    else:
        colour, labels = _axis_values(table, key)
        name = key
    if labels is None:
        low, high = (float(colour.min()), float(colour.max())) if colour.size else (0.0, 1.0)
        norm = Normalize(low, high if high > low else low + 1.0)
    else:
        norm = BoundaryNorm(np.arange(len(labels) + 1) - 0.5, len(labels))
    cmap = colormaps["viridis"] if labels is None else colormaps["viridis"].resampled(len(labels))
    if ran:
        lines = LineCollection(
            [np.column_stack(table.traces[i]) for i in ran],
            colors=cmap(norm(colour[ran])),
            linewidths=0.8,
            alpha=0.7,
        )
        axis.add_collection(lines)
        axis.autoscale_view()
    bar = figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axis, label=name)
    if labels is not None:
        bar.set_ticks(range(len(labels)), labels=[_short(label) for label in labels])
    axis.set_xlabel("t [s]")
    axis.set_ylabel(table.signal_label)
    axis.grid(alpha=0.3)
    return figure


def _short(text: str, size: int = 24) -> str:
    return text if len(text) <= size else text[: size - 1] + "…"


def _metric_groups(table: SweepTable) -> dict[str, list[str]]:
    """Numeric metric columns grouped by metric (``KEY[i]`` under ``KEY``)."""
    groups: dict[str, list[str]] = {}
    for column in table.columns[1 + len(table.parameters) + len(_FIXED_COLUMNS):]:
        values = [row[column] for row in table.rows if row["status"] == "ok"]
        if any(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            groups.setdefault(column.split("[")[0], []).append(column)
    return groups


def metrics_figure(table: SweepTable) -> Figure:
    """Each metric (rows of panels) against each swept key (columns), the variants that ran."""
    from matplotlib.figure import Figure

    keys = _varying(table) or list(table.parameters[:1])
    groups = _metric_groups(table)
    rows, cols = max(len(groups), 1), max(len(keys), 1)
    figure = Figure(figsize=(3.6 * cols + 1, 1.9 * rows + 0.8), layout="constrained")
    state = "" if table.complete else " (interrupted)"
    figure.suptitle(f"{table.name}: metrics against the swept parameters{state}")
    if not groups or not keys:
        figure.add_subplot().text(0.5, 0.5, "no metric to draw", ha="center", va="center")
        return figure
    ok = [i for i, row in enumerate(table.rows) if row["status"] == "ok"]
    for r, (metric, columns) in enumerate(groups.items()):
        for c, key in enumerate(keys):
            axis = figure.add_subplot(rows, cols, r * cols + c + 1)
            x, labels = _axis_values(table, key)
            for j, column in enumerate(columns):
                y = np.array([_number(table.rows[i][column]) for i in ok])
                axis.plot(x[ok], y, ".", ms=3, color=f"C{j % 10}",
                          label=column[len(metric):] or None)
            if labels is not None:
                axis.set_xticks(range(len(labels)), labels=[_short(s, 20) for s in labels],
                                fontsize=6, rotation=15)
            if len(columns) > 1:
                axis.legend(fontsize=6, loc="best")
            if c == 0:
                axis.set_ylabel(metric, fontsize=7)
            if r == rows - 1:
                axis.set_xlabel(key)
            axis.tick_params(labelsize=7)
            axis.grid(alpha=0.3)
    return figure


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else math.nan

