"""Two checkouts' simulation speed side by side: CPU time per step, interleaved subprocesses.

    git worktree add ../before <commit>                 # the code to compare with
    python benchmarks/ab.py ../before . [NAME ...] [--rounds 3]

For every experiment (or the NAMEs), each checkout's own ``experiments`` and ``sim`` are
imported in a subprocess (``PYTHONPATH`` set to that checkout) that replays the experiment's
recorded ``simulate`` call 3 times and reports its best CPU time (``time.process_time``: time
the process waited for a core does not count, which makes the ratio usable on a shared
machine); the two checkouts alternate, ``--rounds`` times, and the best of each is kept.
Prints µs/step for both and their ratio. Not a test; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import gc, json, sys, time
sys.path.insert(0, "benchmarks")
import floors
from ppp_pin import experiments
from ppp_pin.sim import simulate
out = {}
for name in sys.argv[1].split(","):
    experiments.run(name)  # imports the experiment's modules and warms load_robot's cache
    args, kwargs = floors.captured_simulation(name)
    config = experiments.config(name)
    steps = round(config.duration / config.dt)
    best = float("inf")
    for _ in range(3):
        gc.collect()
        start = time.process_time()
        simulate(*args, **kwargs)
        best = min(best, time.process_time() - start)
    out[name] = best / steps * 1e6
print(json.dumps(out))
"""


def _names(root: Path) -> list[str]:
    code = "import json; from ppp_pin import experiments; print(json.dumps(experiments.names()))"
    env = dict(os.environ, PYTHONPATH=str(root))
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=root, env=env, check=True
    )
    return json.loads(done.stdout)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the checkout to compare with")
    parser.add_argument("after", type=Path, help="the checkout measured")
    parser.add_argument("names", nargs="*", help="experiments (default: those of both)")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    roots = {"before": args.before.resolve(), "after": args.after.resolve()}
    names = args.names or [n for n in _names(roots["after"]) if n in _names(roots["before"])]
    best: dict[str, dict[str, float]] = {"before": {}, "after": {}}
    for _ in range(args.rounds):
        for label, root in roots.items():
            env = dict(os.environ, PYTHONPATH=str(root))
            done = subprocess.run(
                [sys.executable, "-c", CHILD, ",".join(names)],
                capture_output=True,
                text=True,
                cwd=root,
                env=env,
            )
            if done.returncode:
                print(done.stderr[-3000:], file=sys.stderr)
                return 1
            for name, value in json.loads(done.stdout).items():
                best[label][name] = min(best[label].get(name, float("inf")), value)
    print(f"{'experiment':36s} {'before':>8s} {'after':>8s}  after/before  (CPU µs/step)")
    for name in names:
        before, after = best["before"][name], best["after"][name]
        print(f"{name:36s} {before:8.2f} {after:8.2f}  {after / before:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
