"""Record every experiment's arrays and compare them with a recorded baseline.

    python benchmarks/results.py --save DIR      # baseline, before a change
    python benchmarks/results.py --compare DIR   # after it: bits or rounding?
    python benchmarks/results.py --robot rrp --save DIR   # the set-ups derived on robot rrp

For each registered experiment, ``--save`` writes ``DIR/NAME.npz`` (every array of the
result's npz) and ``DIR/NAME.json`` (the result's summary: metrics, gains, limit events).
``--compare`` reruns them and prints, per experiment, ``identical arrays`` (same bytes), or the
worst absolute difference of any array (SI units), and the worst relative difference of any
number of the JSON summary. Exit status 1 when an array differs by more than ``--atol``
(default 1e-9), a summary number by more than ``--rtol`` (default 1e-9) relative to its size
(sizes below 1e-3 count as 1e-3: the metrics of a converged run — final errors of 1e-12 —
are rounding residues), or any other summary entry changed. Not timed, not a test.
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


def _run(name: str, robot: str | None) -> experiments.ExperimentResult:
    return experiments.run(name) if robot is None else experiments.run(name, robot=robot)


def save(directory: Path, names: list[str], robot: str | None = None) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name in names:
        result = _run(name, robot)
        np.savez(directory / f"{name}.npz", **result.npz_arrays())
        (directory / f"{name}.json").write_text(_summary(result) + "\n")
        print(f"saved {name}")


def _numbers(value: object, path: str = "") -> dict[str, object]:
    """Every leaf of a JSON value by its path (``metrics.final_error[2]``)."""
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for key, item in value.items():
            out.update(_numbers(item, f"{path}.{key}" if path else str(key)))
        return out
    if isinstance(value, list):
        out = {}
        for index, item in enumerate(value):
            out.update(_numbers(item, f"{path}[{index}]"))
        return out
    return {path: value}


#: Summary numbers are compared relatively, |a − b| ≤ rtol |b|, above this size; at or below it
#: (a final error of 1e-12 m, a force error of 3e-10 N: rounding residues of the simulation)
#: |a − b| is compared with rtol × this floor instead.
SUMMARY_FLOOR = 1e-3


def _summary_difference(current: dict, baseline: dict) -> tuple[float, str, list[str]]:
    """The worst relative difference of the numbers of two summaries, |a − b| / max(|b|,
    :data:`SUMMARY_FLOOR`), where, and the non-numeric leaves that differ."""
    now, then = _numbers(current), _numbers(baseline)
    changed = sorted(set(now) ^ set(then))
    worst, where = 0.0, ""
    for key in set(now) & set(then):
        a, b = now[key], then[key]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b))
        if not numeric:
            if a != b:
                changed.append(key)
            continue
        difference = abs(float(a) - float(b)) / max(abs(float(b)), SUMMARY_FLOOR)  # type: ignore[arg-type]
        if difference > worst:
            worst, where = difference, key
    return worst, where, changed


def compare(
    directory: Path, names: list[str], atol: float, rtol: float, robot: str | None = None
) -> int:
    """Rerun ``names`` and compare them with the baseline in ``directory``: every array within
    ``atol`` (absolute, SI units), every number of the JSON summary within ``rtol`` (relative),
    every other JSON value equal. Returns the exit status (1 if anything is beyond)."""
    status = 0
    for name in names:
        result = _run(name, robot)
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
            diff = float(np.max(np.abs(value - old)))
            if diff > worst:
                worst, where = diff, key
        summary = json.loads(_summary(result))
        stored_summary = json.loads((directory / f"{name}.json").read_text())
        json_worst, json_where, changed = _summary_difference(summary, stored_summary)
        if identical:
            verdict = "identical arrays"
        elif worst == 0.0:
            verdict = "equal values, different bytes (signs of zero)"
        else:
            verdict = f"max absolute difference {worst:.3g} (in {where})"
        verdict += (
            "; summary identical"
            if json_worst == 0.0 and not changed
            else f"; summary max relative difference {json_worst:.3g} (in {json_where})"
        )
        if changed:
            verdict += f"; CHANGED entries {changed[:5]}"
        if worst > atol or json_worst > rtol or changed:
            status = 1
            verdict += "  <-- beyond tolerance"
        print(f"{name}: {verdict}")
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path, metavar="DIR")
    group.add_argument("--compare", type=Path, metavar="DIR")
    parser.add_argument("--atol", type=float, default=1e-9, help="arrays: absolute, SI units")
    parser.add_argument("--rtol", type=float, default=1e-9, help="summary numbers: relative")
    parser.add_argument(
        "--robot",
        help="run the set-ups derived on this robot (default: every experiment's own set-up)",
    )
    parser.add_argument("names", nargs="*", help="experiments (default: all)")
    args = parser.parse_args(argv)
    if args.names:
        names = args.names
    elif args.robot is None:
        names = list(experiments.names())
    else:
        from ppp_pin.experiments import derived

        names = list(derived.families())
    if args.save is not None:
        save(args.save, names, args.robot)
        return 0
    return compare(args.compare, names, args.atol, args.rtol, args.robot)


if __name__ == "__main__":
    sys.exit(main())
