"""What a run will cost, checked before it starts: memory, step size, duration, frame rate, port.

A run logs one row per sample (N = duration / dt + 1 rows) of ``t``, ``q``, ``dq``, ``tau``,
``tau_command``, ``x``, ``h_e`` and the signals its law logs (``q_d``, ``x_d``, ``theta_hat``,
...), all float64. Its memory is estimated as

.. math:: \\text{bytes} = N \\cdot c \\cdot 8 \\cdot k

with c the columns of one logged row and k = :data:`OVERHEAD` the measured ratio of a
run's peak memory growth (simulation, the law's signals computed over the whole log, metrics,
the npz, the PNG) to its logged bytes (``benchmarks/memory.py``: 3.2 to 9.0 over the
experiments, the most for ``adaptive_1dof``). A run whose
estimate exceeds the limit, :data:`DEFAULT_MAX_MEMORY` (2 GiB) unless given
(``experiments.run(name, max_memory=...)``, ``ppp-pin run --max-memory 8G``), is refused with
an :class:`~ppp_pin.errors.ExperimentError` (exit status 2) naming duration and dt, the
estimate and the limit.

The columns c are counted by the caller's ``count(name, config)``
(:func:`ppp_pin.experiments.logged_columns` runs the experiment for :data:`PROBE_STEPS`
steps): this guard runs nothing itself, and without a count it takes the lower bound of the
columns every run logs.
"""

from __future__ import annotations

import contextlib
import math
import re
import sys
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from ppp_pin.errors import ExperimentError

__all__ = [
    "DEFAULT_MAX_MEMORY",
    "MAX_DURATION",
    "MIN_DT",
    "OVERHEAD",
    "MemoryEstimate",
    "check_fps",
    "check_port",
    "check_run",
    "check_sweep",
    "estimate",
    "format_size",
    "parse_size",
    "progress",
]

DEFAULT_MAX_MEMORY = 2 * 1024**3  # [B], 2 GiB
MIN_DT = 1e-6  # [s]; below it float64 time stamps lose their digits over a long run
MAX_DURATION = 1e5  # [s] simulated, about 28 hours
OVERHEAD = 10.0  # peak memory growth / logged bytes; measured 3.2 to 9.0 (benchmarks/memory.py)
PROBE_STEPS = 4
BYTES_PER_VALUE = 8  # float64
_MIN_COLUMNS = 11  # t, x (3), h_e (3) and q, dq, tau, tau_command of at least one joint
PROGRESS_AFTER = 1.0  # [s] of running before a progress line appears on a terminal
_UNITS = {"": 1, "K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}


@dataclass(frozen=True)
class MemoryEstimate:
    """The memory a run will take.

    Attributes:
        rows: logged samples, duration / dt + 1.
        columns: float64 values per row (every logged array's row, flattened); a lower
            bound when ``exact`` is False.
        logged: rows × columns × 8 [B], the arrays of the result.
        bytes: ``logged`` × :data:`OVERHEAD` [B], the estimated peak growth of the process.
        exact: whether ``columns`` was counted on the experiment (False: the probe failed).
    """

    rows: int
    columns: int
    logged: int
    bytes: int
    exact: bool = True


def parse_size(text: str | int | float) -> int:
    """A memory size in bytes from ``2147483648``, ``"2G"``, ``"512M"``, ``"1.5GiB"`` (binary
    units, K/M/G/T); raises ExperimentError on anything else or a size ≤ 0."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value = float(text)
    else:
        match = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([KMGT]?)(?:i?B)?\s*", str(text))
        if match is None:
            raise ExperimentError(
                f"max_memory must be a size like 2147483648, 512M or 4G, got {text!r}"
            )
        value = float(match.group(1)) * _UNITS[match.group(2)]
    if not math.isfinite(value) or value <= 0:
        raise ExperimentError(f"max_memory must be a finite size > 0, got {text!r}")
    return int(value)


def format_size(n: float) -> str:
    """A size in bytes as text in binary units: ``512 B``, ``1.5 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} PiB"


#: More float64 values per logged row than any experiment logs (q, q̇, τ, τ_command: 4 nv;
#: t, x, h_e: 7; its references and diagnostics: a few tens): below this bound times the rows,
#: a run is far from the limit and its columns need not be counted by a probe run.
_MAX_COLUMNS = 512


def _check_steps(config: Any) -> None:
    dt, duration = config.dt, config.duration
    if dt < MIN_DT:
        raise ExperimentError(f"dt = {dt!r} s is below the smallest step {MIN_DT:g} s")
    if duration > MAX_DURATION:
        raise ExperimentError(
            f"duration = {duration!r} s is above the longest run {MAX_DURATION:g} s"
        )


#: ``count(name, config)``: the float64 values in one logged row of a run of experiment
#: ``name`` with ``config``, or None when they cannot be counted (the caller's probe).
Count = Callable[[str, Any], int | None]


def estimate(name: str, config: Any, count: Count | None = None) -> MemoryEstimate:
    """The memory experiment ``name`` will take with ``config`` (a RunConfig), its columns
    counted by ``count``; without it (or if it gives None) a lower bound from the columns
    every run logs."""
    _check_steps(config)
    rows = round(config.duration / config.dt) + 1
    columns = count(name, config) if count is not None else None
    exact = columns is not None
    columns = columns if columns is not None else _MIN_COLUMNS
    logged = rows * columns * BYTES_PER_VALUE
    return MemoryEstimate(rows, columns, logged, math.ceil(logged * OVERHEAD), exact)


def check_run(
    name: str,
    config: Any,
    max_memory: int | float | str | None = None,
    count: Count | None = None,
) -> MemoryEstimate:
    """Refuse, before it starts, a run of ``name`` with ``config`` that is too big (its
    columns counted by ``count`` where the bound that needs no count does not fit).

    Raises:
        ExperimentError: dt below :data:`MIN_DT`, duration above :data:`MAX_DURATION`, or a
            memory estimate above ``max_memory`` [B] (default :data:`DEFAULT_MAX_MEMORY`).
    """
    limit = DEFAULT_MAX_MEMORY if max_memory is None else parse_size(max_memory)
    _check_steps(config)
    rows = round(config.duration / config.dt) + 1
    upper = rows * _MAX_COLUMNS * BYTES_PER_VALUE
    if upper * OVERHEAD <= limit:  # far below the limit: no need to count the columns
        return MemoryEstimate(rows, _MAX_COLUMNS, upper, math.ceil(upper * OVERHEAD), False)
    needed = estimate(name, config)
    if needed.bytes <= limit and count is not None:  # the lower bound fits: count the columns
        needed = estimate(name, config, count)
    if needed.bytes > limit:
        bound = "at least " if not needed.exact else ""
        raise ExperimentError(
            f"{name}: duration = {config.duration:g} s at dt = {config.dt:g} s logs "
            f"{needed.rows:,} rows × {bound}{needed.columns} values × 8 B = "
            f"{format_size(needed.logged)}; with the run's overhead (×{OVERHEAD:g}) the "
            f"estimate is {bound}{format_size(needed.bytes)}, above the limit max_memory = "
            f"{format_size(limit)}; "
            f"shorten duration, raise dt, or raise the limit (--max-memory)"
        )
    return needed


def check_sweep(
    name: str,
    configs: Sequence[Any],
    workers: int,
    max_memory: int | float | str | None = None,
    group: Callable[[Any], Hashable] = lambda config: None,
    count: Count | None = None,
) -> tuple[int, MemoryEstimate]:
    """How many runs of a sweep may go at once within ``max_memory``: the sweep's peak is
    the workers that run at once times the largest run's estimate,

    .. math:: \\text{workers} \\cdot \\max_v \\text{bytes}_v \\le \\text{max\\_memory},

    so the workers are lowered to ``max_memory // max bytes`` when more do not fit.

    The run estimate is the cheap bound of :func:`check_run` (rows × the most columns any
    experiment logs) when it fits ``workers`` times; else the columns are counted by ``count``
    (one probe per ``group`` of configurations, e.g. per robot, on the longest of the group).

    Returns:
        (workers, the largest run's estimate).

    Raises:
        ExperimentError: one run alone does not fit (the message of :func:`check_run`, with
            the numbers), or a variant's dt or duration is out of range.
    """
    limit = DEFAULT_MAX_MEMORY if max_memory is None else parse_size(max_memory)
    longest: dict[Hashable, Any] = {}
    for config in configs:
        _check_steps(config)
        key = group(config)
        if key not in longest or config.duration / config.dt > (
            longest[key].duration / longest[key].dt
        ):
            longest[key] = config
    needed = max((check_run(name, config, limit, count) for config in longest.values()),
                 key=lambda e: e.bytes)
    if needed.bytes * workers > limit and not needed.exact and count is not None:  # count
        needed = max((estimate(name, config, count) for config in longest.values()),
                     key=lambda e: e.bytes)
    return max(1, min(workers, limit // max(needed.bytes, 1))), needed


def check_fps(fps: float, dt: float) -> float:
    """A frame rate [1/s] for an animation of data sampled every ``dt`` [s]: finite, > 0 and
    at most the data's own rate 1/dt (a higher one would only repeat samples)."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps):
        raise ExperimentError(f"fps must be a finite number, got {fps!r}")
    if fps <= 0:
        raise ExperimentError(f"fps must be > 0, got {fps!r}")
    if fps > 1.0 / dt * (1 + 1e-9):
        raise ExperimentError(
            f"fps = {fps:g} is above the data's sample rate 1/dt = {1.0 / dt:g} frames/s "
            f"(dt = {dt:g} s); use --fps {min(30.0, 1.0 / dt):g} or less"
        )
    return float(fps)


def check_port(port: int) -> int:
    """A TCP port number: an integer in 1..65535."""
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ExperimentError(f"port must be an integer in 1..65535, got {port!r}")
    return port


@contextlib.contextmanager
def progress(label: str, steps: int, stream: TextIO | None = None) -> Iterator[None]:
    """While the block runs, after :data:`PROGRESS_AFTER` s, a line on ``stream`` (default
    stderr) says how long ``label`` has been running; only when the stream is a terminal.

    The simulator reports no fraction done, so the line shows the elapsed time and the steps
    of the whole run, refreshed twice a second, and is erased at the end.
    """
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    if not (callable(isatty) and isatty()):
        yield
        return
    done = threading.Event()
    start = time.monotonic()
    shown = threading.Event()

    def show() -> None:
        if done.wait(PROGRESS_AFTER):
            return
        while True:
            seconds = time.monotonic() - start
            stream.write(f"\r{label}: running {steps:,} steps, {seconds:.0f} s ")
            stream.flush()
            shown.set()
            if done.wait(0.5):
                return

    thread = threading.Thread(target=show, name="ppp-pin-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        if shown.is_set():
            stream.write("\r\033[K")
            stream.flush()
