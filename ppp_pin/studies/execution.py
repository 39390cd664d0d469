"""Running a sweep: :func:`sweep`, its variants in local worker processes or on a Dask
cluster (:func:`check_scheduler` first), the number of workers that fit."""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ppp_pin.errors import InvalidArgumentError, SimulationError
from ppp_pin.studies.files import FILES, write
from ppp_pin.studies.rows import Batch, Job, SweepTable, run_batch
from ppp_pin.studies.variants import MAX_VARIANTS, check_range, variant_id, variants_and_configs

__all__ = ["HANDSHAKE_BYTES", "SCHEDULER_TIMEOUT", "check_scheduler", "sweep"]

SCHEDULER_TIMEOUT = 10.0
"""[s] the longest wait for a Dask scheduler: to connect, and for its handshake."""

HANDSHAKE_BYTES = 65536
"""The largest handshake a Dask scheduler sends first (its comm options: about 60 bytes)."""


Collect = Callable[[list[tuple[int, dict[str, Any]]]], None]
"""Called in this process with each finished task's ``(index, outcome)`` pairs."""


def _batches(overrides: Sequence[dict[str, Any]], workers: int) -> list[Batch]:
    """Variants grouped into tasks: at least 8 tasks per worker, at most 8 variants a task."""
    size = max(1, min(8, len(overrides) // (8 * max(workers, 1))))
    items = [(i, variant_id(i, len(overrides)), o) for i, o in enumerate(overrides)]
    return [items[i : i + size] for i in range(0, len(items), size)]


def _run_local(job: Job, batches: list[Batch], workers: int, collect: Collect) -> None:
    """Run the batches here (one worker) or in ``workers`` processes started by "spawn", so
    that each is this process's child and gets the report's set-up
    (:func:`ppp_pin._signals.init_worker`): Ctrl-C is left to this process, SIGTERM ends a
    worker at once, and Linux ends every worker when this process dies, even by SIGKILL."""
    workers = min(workers, len(batches))
    if workers <= 1:
        for batch in batches:
            collect(run_batch(job, batch))
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    from ppp_pin._signals import init_worker, interrupt_blocked

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(),))
    try:
        with interrupt_blocked():  # the workers are started by the first submissions
            pending = {pool.submit(run_batch, job, batch) for batch in batches}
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


def _run_dask(job: Job, batches: list[Batch], client: Any, collect: Collect) -> None:
    """Run the batches on the Dask cluster of ``client``; a cluster failure cancels them all."""
    from distributed import as_completed

    futures = [client.submit(run_batch, job, batch, pure=False) for batch in batches]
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
    overrides, configs = variants_and_configs(name, grid, random, samples, seed, max_variants)
    parallel = _parallel(name, configs, asked, limit, oversubscribe)
    workers = parallel["workers"]
    grid, random = dict(grid or {}), dict(random or {})
    parameters = (*grid, *random)
    spec: dict[str, Any] = {key: {"grid": list(values)} for key, values in grid.items()}
    spec.update({key: {"random": list(check_range(key, b))} for key, b in random.items()})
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
        job = Job(name, runs_dir, limit)
        if client is not None:
            _run_dask(job, _batches(overrides, _dask_workers(client)), client, collect)
        else:
            _run_local(job, _batches(overrides, workers), workers, collect)
        complete = True
    finally:
        bar.close()
        elapsed["run"] = time.perf_counter() - run_start
        elapsed["variants_cpu"] = sum(outcome.get("cpu_s", 0.0) for outcome in outcomes.values())
        table = dataclasses.replace(
            SweepTable.of(label, overrides, outcomes, spec, parameters, complete, elapsed),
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
