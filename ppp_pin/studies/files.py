"""A sweep's files: ``sweep.csv``, ``sweep.json`` and the two figures, written as one set."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin.studies.rows import FIXED_COLUMNS, SweepTable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FILES", "metrics_figure", "overlay_figure", "write"]

FILES = ("sweep.csv", "sweep.json", "sweep_overlay.png", "sweep_metrics.png")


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
    for column in table.columns[1 + len(table.parameters) + len(FIXED_COLUMNS):]:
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

