"""Record every experiment's arrays and compare them with a recorded baseline (issue 7).

    /work/venv/bin/python benchmarks/results.py --save DIR      # baseline, before a change
    /work/venv/bin/python benchmarks/results.py --compare DIR   # after it: bits or rounding?

For each registered experiment, ``--save`` writes ``DIR/NAME.npz`` (every array of the
result's npz) and ``DIR/NAME.json`` (the result's summary: metrics, gains, limit events).
``--compare`` reruns them and prints, per experiment, ``identical`` (same bytes: same values
and the same signs of zero), or the worst difference of any array relative to that array's
largest magnitude, and whether the JSON summary is unchanged. Exit status 1 when anything
differs by more than ``--rtol`` (default 1e-12) or a summary changed. Not timed, not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ppp_pin import experiments


def _summary(result: experiments.ExperimentResult) -> str:
    return json.dumps(result.summary(), sort_keys=True, default=str)


def save(directory: Path, names: list[str]) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name in names:
        result = experiments.run(name)
        np.savez(directory / f"{name}.npz", **result.npz_arrays())
        (directory / f"{name}.json").write_text(_summary(result) + "\n")
        print(f"saved {name}")


def compare(directory: Path, names: list[str], rtol: float) -> int:
    status = 0
    for name in names:
        result = experiments.run(name)
        current = result.npz_arrays()
        with np.load(directory / f"{name}.npz") as stored:
            baseline = {key: stored[key] for key in stored.files}
        if set(current) != set(baseline):
            print(f"{name}: DIFFERENT array names {sorted(set(current) ^ set(baseline))}")
            status = 1
            continue
        worst, where, identical = 0.0, "", True
        for key, value in current.items():
            value = np.asarray(value)
            old = baseline[key]
            if value.shape != old.shape or value.dtype != old.dtype:
                print(f"{name}: {key} {old.shape} {old.dtype} -> {value.shape} {value.dtype}")
                status, identical = 1, False
                continue
            if value.tobytes() == old.tobytes():
                continue
            identical = False
            if value.dtype.kind != "f":
                print(f"{name}: {key} differs (non-float)")
                status = 1
                continue
            scale = max(float(np.max(np.abs(old))), 1e-300)
            diff = float(np.max(np.abs(value - old))) / scale
            if diff > worst:
                worst, where = diff, key
        same_summary = _summary(result) == (directory / f"{name}.json").read_text().strip()
        if identical:
            verdict = "identical"
        elif worst == 0.0:
            verdict = "equal values, different bytes (signs of zero)"
        else:
            verdict = f"max relative difference {worst:.3g} (in {where})"
        if worst > rtol or not same_summary:
            status = 1
        print(f"{name}: {verdict}; summary {'same' if same_summary else 'CHANGED'}")
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path, metavar="DIR")
    group.add_argument("--compare", type=Path, metavar="DIR")
    parser.add_argument("--rtol", type=float, default=1e-12)
    parser.add_argument("names", nargs="*", help="experiments (default: all)")
    args = parser.parse_args(argv)
    names = args.names or list(experiments.names())
    if args.save is not None:
        save(args.save, names)
        return 0
    return compare(args.compare, names, args.rtol)


if __name__ == "__main__":
    sys.exit(main())
