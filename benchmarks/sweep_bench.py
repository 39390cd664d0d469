"""Sweep throughput (issue 16): local workers and a Dask LocalCluster against one process.

    python benchmarks/sweep_bench.py                 # 1,000 variants (Kp 40 x Kd 25), 2 workers
    python benchmarks/sweep_bench.py --variants 100  # a quick check (Kp 10 x Kd 10)
    python benchmarks/sweep_bench.py --rounds 3      # the cases interleaved, each one's best round

Cases, each on the same variants of ``joint_pd_gravity`` (its default 3 s, 3,000 steps):
1. ``experiments.run`` + ``summary()`` of every variant one after another in this process
   (what a worker does, without the pool);
2. ``sweep.sweep(workers=2, out=DIR)``: the whole sweep, pool start, table and both figures
   included, and its run phase alone;
3. the same on a ``LocalCluster(n_workers=2, threads_per_worker=1)`` (started before the
   clock; loopback, no dashboard), run phase alone, against case 2's run phase.
The rows of 2 and 3 are checked to be equal. Beside the wall-clock times, the CPU time per
variant (``time.process_time`` around each run, in whichever process runs it) shows what the
parallel paths cost per variant independently of other load on the machine. With
``--rounds R`` the three cases run in turn R times and each case's best round counts (the
machine is shared: the best round is the one least disturbed). Prints a Markdown table and
the load average.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np

from ppp_pin import experiments, sweep

NAME = "joint_pd_gravity"


def _grid(variants: int) -> dict[str, list[float]]:
    kp, kd = (40, 25) if variants >= 1000 else (int(np.sqrt(variants)),) * 2
    return {
        "Kp": np.linspace(100.0, 1000.0, kp).round(6).tolist(),
        "Kd": np.linspace(10.0, 200.0, kd).round(6).tolist(),
    }


def _load() -> str:
    return " / ".join(f"{value:.2f}" for value in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    grid = _grid(args.variants)
    variants = sweep.variants(NAME, grid)
    count = len(variants)
    print(f"machine: nproc {os.cpu_count()}, Python {platform.python_version()}; "
          f"{count} variants of {NAME}; load average at start {_load()}")

    experiments.run(NAME)  # the robot's cache warm, as a long-running process has it
    cluster = client = None
    if not args.no_dask:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    best: dict[str, float] = {}

    def keep(case: str, seconds: float) -> None:
        best[case] = min(seconds, best.get(case, float("inf")))

    try:
        for round_ in range(1, args.rounds + 1):
            start, cpu_start = time.perf_counter(), time.process_time()
            for overrides in variants:
                experiments.run(NAME, **overrides).summary()
            keep("sequential", time.perf_counter() - start)
            keep("sequential_cpu", time.process_time() - cpu_start)
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                local = sweep.sweep(NAME, grid=grid, workers=args.workers, out=out,
                                    progress=False)
                keep("whole", time.perf_counter() - start)
            keep("local", local.elapsed["run"])
            keep("local_cpu", local.elapsed["variants_cpu"])
            line = (f"round {round_}: one process {best['sequential']:.2f} s (best so far), "
                    f"local run {local.elapsed['run']:.2f} s + write "
                    f"{local.elapsed['write']:.2f} s")
            if client is not None:
                table = sweep.sweep(NAME, grid=grid, client=client, progress=False)
                keep("dask", table.elapsed["run"])
                keep("dask_cpu", table.elapsed["variants_cpu"])
                if table.rows != local.rows:
                    raise SystemExit("the Dask rows differ from the local rows")
                line += f", dask run {table.elapsed['run']:.2f} s (rows equal to local)"
            print(f"{line}; load {_load()}", flush=True)
    finally:
        if client is not None:
            client.close()
            cluster.close()
    sequential, whole, local_run = best["sequential"], best["whole"], best["local"]
    dask_run = best.get("dask")

    cpu = {case: 1e3 * best[f"{case}_cpu"] / count for case in ("sequential", "local", "dask")
           if f"{case}_cpu" in best}
    rows = [
        ("variants one after another, one process", f"{sequential:.2f} s",
         f"{1e3 * sequential / count:.1f} ms", f"{cpu['sequential']:.1f} ms", "1.00x", ""),
        (f"sweep, {args.workers} local workers: run phase", f"{local_run:.2f} s",
         f"{1e3 * local_run / count:.1f} ms", f"{cpu['local']:.1f} ms",
         f"{sequential / local_run:.2f}x", ">= 1.7x"),
        (f"sweep, {args.workers} local workers: whole (validate, run, csv/json, 2 figures)",
         f"{whole:.2f} s", f"{1e3 * whole / count:.1f} ms", "", f"{sequential / whole:.2f}x",
         "<= 40 s"),
    ]
    if dask_run is not None:
        rows.append((f"sweep, Dask LocalCluster {args.workers} workers: run phase",
                     f"{dask_run:.2f} s", f"{1e3 * dask_run / count:.1f} ms",
                     f"{cpu['dask']:.1f} ms", f"{sequential / dask_run:.2f}x",
                     f"<= 1.3x local: {dask_run / local_run:.2f}x"))
    print()
    print("| case | wall (best round) | wall per variant | CPU per variant (in the runs) "
          "| throughput vs one process | goal |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print(f"\nload average at the end {_load()}")


if __name__ == "__main__":
    main()
