"""Peak memory of a run against the logged arrays: the overhead factor of ppp_pin.resources.

For each experiment, in a fresh process: run it once briefly (imports, caches), then run it for
``--duration`` seconds and save it (with its PNG, as ``ppp-pin run`` does), and compare the
growth of the peak resident set size with the bytes of its logged arrays (rows × columns × 8).
The largest ratio bounds ``ppp_pin.resources.OVERHEAD``.

    PYTHONPATH=. python benchmarks/memory.py --duration 100
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile

_CHILD = """
import json, resource, sys, tempfile
from ppp_pin import experiments, resources
name, duration = sys.argv[1], float(sys.argv[2])
experiments.run(name, duration=0.01)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
config = experiments.config(name, duration=duration)
result = experiments.run(name, duration=duration, max_memory=2**40)
with tempfile.TemporaryDirectory() as out:
    result.save(out)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
rows = len(result.sim.t)
logged = sum(a.nbytes for a in result.npz_arrays().values() if a.ndim and a.shape[0] == rows)
print(json.dumps({"name": name, "rows": rows, "logged": logged, "growth": peak - base,
                  "estimate": resources.estimate(name, config,
                                                experiments.logged_columns).bytes}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=100.0, help="simulated time [s]")
    parser.add_argument("names", nargs="*", help="experiments (default: all)")
    args = parser.parse_args()
    from ppp_pin import experiments

    worst = 0.0
    for name in args.names or experiments.names():
        with tempfile.TemporaryDirectory():
            out = subprocess.run(
                [sys.executable, "-c", _CHILD, name, str(args.duration)],
                check=True, capture_output=True, text=True,
            ).stdout
        row = json.loads(out)
        ratio = row["growth"] / row["logged"]
        worst = max(worst, ratio)
        print(
            f"{name:36s} rows {row['rows']:8d}  logged {row['logged'] / 1e6:8.1f} MB  "
            f"peak growth {row['growth'] / 1e6:8.1f} MB  ratio {ratio:5.2f}  "
            f"estimate {row['estimate'] / 1e6:8.1f} MB  "
            f"{'ok' if row['estimate'] >= row['growth'] else 'UNDER'}",
            flush=True,
        )
    print(f"largest ratio of peak growth to logged bytes: {worst:.2f}")


if __name__ == "__main__":
    main()
