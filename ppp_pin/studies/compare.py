"""Saved runs side by side: overlay their signals, tabulate and draw their metric differences.

>>> from ppp_pin import compare
>>> runs = compare.load(["out/a/joint_pd_gravity.npz", "out/b"])          # doctest: +SKIP
>>> print(compare.render_table(compare.metric_table(runs)))              # doctest: +SKIP
>>> compare.figure(runs).savefig("compare.png")                          # doctest: +SKIP

A run is a ``NAME.npz`` with the ``NAME.json`` beside it (``ExperimentResult.save``, or
``ppp-pin sweep --save-runs``); a folder stands for every ``*.npz`` under it. Runs are
compared only within one experiment family: the same report section (the json's
``section``) on the same robot (its ``robot``), so the arrays have the same meaning and
shape. The differences are each run's metric minus the first run's.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin.errors import ExperimentError
from ppp_pin.studies.rows import flatten_metrics, main_signal

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MetricRow", "SavedRun", "figure", "load", "metric_table", "render_table"]


@dataclass(frozen=True, eq=False)
class SavedRun:
    """One saved run: its label, files, summary (``NAME.json``) and arrays (``NAME.npz``)."""

    label: str
    npz: Path
    summary: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def family(self) -> tuple[Any, Any]:
        """(report section, robot): runs of one family can be overlaid and compared."""
        return self.summary.get("section"), self.summary.get("robot")


@dataclass(frozen=True)
class MetricRow:
    """A metric's value in every run (None where a run lacks it) and each run's difference
    from the first (None where either value is missing or not a number)."""

    metric: str
    values: tuple[Any, ...]
    differences: tuple[float | None, ...]


def _npz_files(paths: Iterable[str | os.PathLike[str]]) -> list[Path]:
    files: list[Path] = []
    for item in paths:
        path = Path(item)
        if path.is_dir():
            found = sorted(path.rglob("*.npz"))
            if not found:
                raise ExperimentError(f"no saved run (NAME.npz) in the folder {path}")
            files.extend(found)
        elif path.is_file() and path.suffix == ".npz":
            files.append(path)
        else:
            raise ExperimentError(
                f"{path} is not a saved run: give NAME.npz files or folders holding them"
            )
    return files


def _labels(files: Sequence[Path]) -> list[str]:
    """Short names that tell the runs apart: the file stems; where the stems are all the same
    (one experiment saved in several folders), the shortest folder path endings."""
    stems = [f.stem for f in files]
    if len(set(stems)) == len(stems):
        return stems
    folders = [f.resolve().parent.parts for f in files]
    for depth in range(1, max(len(parts) for parts in folders) + 1):
        labels = ["/".join(parts[-depth:]) for parts in folders]
        if len(set(stems)) == 1 and len(set(labels)) == len(labels):
            return labels
        labels = [f"{label}/{stem}" for label, stem in zip(labels, stems)]
        if len(set(labels)) == len(labels):
            return labels
    return [str(f) for f in files]


def load(paths: Iterable[str | os.PathLike[str]]) -> list[SavedRun]:
    """The saved runs at ``paths`` (files ``NAME.npz`` or folders holding them).

    Raises:
        ExperimentError: fewer than two runs, a path that is not a run, an npz without its
            json, an unreadable file, or runs of different families (naming each family).
    """
    files = _npz_files(paths)
    if len(files) < 2:
        raise ExperimentError(f"compare needs at least two saved runs, got {len(files)}")
    runs = []
    for file, label in zip(files, _labels(files)):
        beside = file.with_suffix(".json")
        if not beside.is_file():
            raise ExperimentError(f"{file} has no {beside.name} beside it (its metrics)")
        try:
            summary = json.loads(beside.read_text(encoding="utf-8"))
            with np.load(file, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # truncated, not npz
            raise ExperimentError(
                f"cannot read the saved run {file}: {type(exc).__name__}: {exc}"
            ) from exc
        if not isinstance(summary, dict) or not _shaped(arrays):
            raise ExperimentError(
                f"{file} and {beside.name} are not a ppp-pin result (an npz with t (N,) and "
                "q, tau (N, n) beside its json)"
            )
        _same_run(file, beside, summary, arrays)
        runs.append(SavedRun(label, file, summary, arrays))
    joints = {run.arrays["q"].shape[1] for run in runs}
    if len(joints) > 1:
        listing = "; ".join(f"{run.label}: {run.arrays['q'].shape[1]}" for run in runs)
        raise ExperimentError(
            f"compare overlays runs with the same number of joints, got {sorted(joints)} "
            f"({listing})"
        )
    families = {run.family for run in runs}
    if len(families) > 1:
        listing = "; ".join(
            f"{run.label}: {run.summary.get('name')} (section {run.family[0]}, "
            f"robot {run.family[1]})"
            for run in runs
        )
        raise ExperimentError(
            "compare overlays runs of one experiment family (same report section and robot), "
            f"got {len(families)} families: {listing}"
        )
    return runs


def _shaped(arrays: dict[str, np.ndarray]) -> bool:
    """t (N,), and q and tau (N, n) with n >= 1: what the overlay draws."""
    t = arrays.get("t")
    if t is None or t.ndim != 1:
        return False
    return all(
        key in arrays and arrays[key].ndim == 2 and arrays[key].shape[0] == t.shape[0]
        and arrays[key].shape[1] >= 1
        for key in ("q", "tau")
    )


def _same_run(file: Path, beside: Path, summary: dict[str, Any], arrays: dict[str, Any]) -> None:
    """Refuse a json and an npz of two different saves (their ``run_id`` differ or only one
    has one): one run's metrics would be compared with another's curves."""
    json_id = summary.get("run_id")
    npz_id = str(arrays["run_id"]) if "run_id" in arrays else None
    if json_id != npz_id:
        raise ExperimentError(
            f"{file.name} (run_id {npz_id}) and {beside.name} (run_id {json_id}) are not one "
            f"run's files: save the run again, or compare the files of one save ({file.parent})"
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def metric_table(runs: Sequence[SavedRun]) -> list[MetricRow]:
    """Every scalar metric (vector metrics as ``KEY[i]``) of any run, in first-seen order."""
    flat = [flatten_metrics(run.summary.get("metrics", {})) for run in runs]
    keys = list(dict.fromkeys(key for metrics in flat for key in metrics))
    rows = []
    for key in keys:
        values = tuple(metrics.get(key) for metrics in flat)
        first = values[0]
        differences = tuple(
            float(value) - float(first) if _is_number(value) and _is_number(first) else None
            for value in values[1:]
        )
        rows.append(MetricRow(key, values, differences))
    return rows


def _format(value: Any) -> str:
    if value is None:
        return "-"
    if _is_number(value):
        return f"{value:.6g}"
    return str(value)


def render_table(rows: Sequence[MetricRow], labels: Sequence[str]) -> str:
    """The metric table as aligned text: one line per metric, each run's value, then each
    later run's difference from the first (``B − A``)."""
    header = ["metric", *labels, *(f"{label} − {labels[0]}" for label in labels[1:])]
    body = [[row.metric, *map(_format, row.values), *map(_format, row.differences)]
            for row in rows]
    widths = [max(len(line[i]) for line in (header, *body)) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(width) if i == 0 else cell.rjust(width)
                       for i, (cell, width) in enumerate(zip(line, widths)))
             for line in (header, *body)]
    lines.insert(1, "  ".join("-" * width for width in widths))
    return "\n".join(lines)


def _normal(run: SavedRun) -> list[float] | None:
    environment = run.summary.get("environment")
    return environment.get("normal") if isinstance(environment, dict) else None


def figure(runs: Sequence[SavedRun], rows: Sequence[MetricRow] | None = None) -> Figure:
    """The runs overlaid (main signal, each joint position, each joint torque) and a bar
    chart of each metric's difference from the first run, relative to |first| in %."""
    from matplotlib.figure import Figure

    rows = metric_table(runs) if rows is None else rows
    nv = runs[0].arrays["q"].shape[1]
    drawn = [row for row in rows if any(d is not None for d in row.differences)]
    panels = 1 + nv
    fig = Figure(figsize=(12, 2.1 * panels + 1.2), layout="constrained")
    grid = fig.add_gridspec(panels, 3)
    name = runs[0].summary.get("name")
    fig.suptitle(f"compare: {len(runs)} runs of {name} (section {runs[0].family[0]})")
    label, _ = main_signal(runs[0].arrays, _normal(runs[0]))
    signal_axis = fig.add_subplot(grid[0, :2])
    for k, run in enumerate(runs):
        _, s = main_signal(run.arrays, _normal(run))
        signal_axis.plot(run.arrays["t"], s, color=f"C{k % 10}", label=run.label)
    signal_axis.set_ylabel(label)
    signal_axis.legend(fontsize=7, loc="best")
    for j in range(nv):
        q_axis = fig.add_subplot(grid[1 + j, 0])
        tau_axis = fig.add_subplot(grid[1 + j, 1])
        for k, run in enumerate(runs):
            q_axis.plot(run.arrays["t"], run.arrays["q"][:, j], color=f"C{k % 10}", lw=1)
            tau_axis.plot(run.arrays["t"], run.arrays["tau"][:, j], color=f"C{k % 10}", lw=1)
        q_axis.set_ylabel(f"q{j + 1}")
        tau_axis.set_ylabel(f"τ{j + 1}")
        if j == nv - 1:
            q_axis.set_xlabel("t [s]")
            tau_axis.set_xlabel("t [s]")
    for axis in fig.axes:
        axis.grid(alpha=0.3)
    bars = fig.add_subplot(grid[:, 2])
    height = 0.8 / max(len(runs) - 1, 1)
    y = np.arange(len(drawn))
    for k in range(1, len(runs)):
        relative = [_relative(row.differences[k - 1], row.values[0]) for row in drawn]
        bars.barh(y + (k - 1) * height, relative, height=height, color=f"C{k % 10}",
                  label=f"{runs[k].label} − {runs[0].label}")
    bars.set_yticks(y + 0.4 - height / 2, labels=[row.metric for row in drawn], fontsize=6)
    bars.invert_yaxis()
    bars.axvline(0.0, color="k", lw=0.8)
    bars.set_xlabel("difference from the first run [% of |first|]")
    bars.legend(fontsize=7, loc="best")
    bars.grid(alpha=0.3, axis="x")
    return fig


def _relative(difference: float | None, first: Any) -> float:
    """100 (B − A) / |A|; 0 for equal values, NaN where it is undefined (missing, A = 0)."""
    if difference is None:
        return math.nan
    if difference == 0.0:
        return 0.0
    return 100.0 * difference / abs(first) if first else math.nan
