"""One variant run in a worker, and the table of their rows: what a worker sends back (the
summary's scalar metrics and the main signal decimated) and :class:`SweepTable`."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppp_pin import settling
from ppp_pin.jsonable import jsonable
from ppp_pin.studies.variants import variant_id

__all__ = ["SIGNAL_POINTS", "SweepTable", "flatten_metrics", "main_signal"]

SIGNAL_POINTS = 400
"""At most this many samples of each variant's main signal come back for the overlay."""

FIXED_COLUMNS = ("status", "settled", "saturated", "limit_events")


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


Batch = list[tuple[int, str, dict[str, Any]]]
"""One worker's task: ``(index, variant id, overrides)`` per variant."""


@dataclass(frozen=True)
class Job:
    """What every variant of one sweep shares: the experiment, the folder of the runs' files
    (None: not saved) and the memory limit [B] each run is held to."""

    name: str
    runs_dir: str | None = None
    max_memory: int | None = None


def run_batch(job: Job, batch: Batch) -> list[tuple[int, dict[str, Any]]]:
    """Run the variants of one task (in a worker); ``(index, outcome)`` each."""
    return [
        (index, _run_variant(job.name, overrides, None if job.runs_dir is None else
                             os.path.join(job.runs_dir, vid), job.max_memory))
        for index, vid, overrides in batch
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

    @classmethod
    def of(
        cls,
        name: str,
        overrides: Sequence[dict[str, Any]],
        outcomes: Mapping[int, dict[str, Any]],
        spec: Mapping[str, Any],
        parameters: tuple[str, ...],
        complete: bool,
        elapsed: Mapping[str, float],
    ) -> SweepTable:
        """The table of the finished ``outcomes`` (by variant index) of ``overrides``."""
        metric_columns: dict[str, None] = {}
        for index in sorted(outcomes):
            metric_columns.update(dict.fromkeys(outcomes[index].get("metrics", {})))
        columns = ("variant", *parameters, *FIXED_COLUMNS, *metric_columns)
        rows, traces = [], []
        label = next((o["signal_label"] for o in outcomes.values() if "signal_label" in o), "")
        for index in sorted(outcomes):
            outcome = outcomes[index]
            row = {"variant": variant_id(index, len(overrides)), **jsonable(overrides[index])}
            row.update({key: outcome.get(key) for key in FIXED_COLUMNS})
            metrics = outcome.get("metrics", {})
            row.update({key: metrics.get(key) for key in metric_columns})
            rows.append(row)
            traces.append(outcome.get("trace"))
        return cls(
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


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return json.dumps(jsonable(value))
