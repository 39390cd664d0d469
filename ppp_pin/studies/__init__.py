"""Studies: parameter sweeps: one experiment run over a grid (and random samples) of its overrides.

>>> from ppp_pin import sweep               # = ppp_pin.studies
>>> table = sweep.sweep("joint_pd_gravity", grid={"Kp": [100, 400], "Kd": [20, 80]},
...                     out="out/sweep")                                 # doctest: +SKIP
>>> [row["final_error_norm"] for row in table.rows]                     # doctest: +SKIP

The variants are the product of the grid's value lists, in the order the keys are given (the
last key changes fastest), each combined with every random sample (``random={KEY: (low,
high)}``: ``samples`` draws of every key, uniform in [low, high), from
``numpy.random.default_rng(seed)``, keys in the given order). Every variant's configuration
is built with :func:`ppp_pin.experiments.config` before anything runs, so an unknown key, a
refused value or too many variants (more than ``max_variants``, default
:data:`MAX_VARIANTS`) raise :class:`~ppp_pin.errors.ExperimentError` and nothing is run or
written.

The variants then run in parallel: in local worker processes (``workers``, all cores by
default; ``workers=1`` runs them one after another in this process) or on a Dask distributed
cluster (``client``, a ``dask.distributed.Client``; ``pip install "ppp-pin[cluster]"``). The
rows are the same whatever the worker count or the scheduler: each variant is one
deterministic simulation and the rows are ordered by variant, not by completion. A worker
sends back only the summary's scalar metrics and the main signal decimated to at most
:data:`SIGNAL_POINTS` samples (``save_runs`` writes each variant's full result files under
``out/runs/<variant>/`` on the worker's file system).

Each row holds the variant's id, its override values, ``status`` (``"ok"`` or the error of
a variant that diverged or was refused while running: one bad variant never ends the sweep),
``settled``, ``saturated``, ``limit_events`` (the number of joint-limit events) and every
scalar metric of ``NAME.json``, a vector metric flattened to ``KEY[i]`` columns.

``settled``: the result's metric of that name, the one rule of :func:`ppp_pin.envelope.settled`
(:func:`ppp_pin.settling.at_rest` on q and q̇ over the last 10 % of the run).

The main signal (:func:`main_signal`): the contact force along the normal, n·h_e [N], for
the force-control experiments (a desired force ``f_d``); else the norm of the task-space
error |x_d − x_e| [m] where there is a task reference ``x_d``; else the norm of the joint
error |q_d − q| [m or rad]; else |x_e| [m].

The package: :mod:`.variants` (the variants and their configurations), :mod:`.rows` (one
variant in a worker, the table), :mod:`.execution` (local and Dask execution, :func:`sweep`),
:mod:`.files` (the four files and figures) and :mod:`.compare` (saved runs side by side).
``ppp_pin.sweep`` and ``ppp_pin.compare`` re-export them.
"""

from ppp_pin.studies.execution import HANDSHAKE_BYTES, SCHEDULER_TIMEOUT, check_scheduler, sweep
from ppp_pin.studies.files import FILES, metrics_figure, overlay_figure, write
from ppp_pin.studies.rows import SIGNAL_POINTS, SweepTable, flatten_metrics, main_signal
from ppp_pin.studies.variants import MAX_VARIANTS, parse_range, parse_values, variants

__all__ = [
    "FILES",
    "HANDSHAKE_BYTES",
    "MAX_VARIANTS",
    "SCHEDULER_TIMEOUT",
    "SIGNAL_POINTS",
    "SweepTable",
    "check_scheduler",
    "flatten_metrics",
    "main_signal",
    "metrics_figure",
    "overlay_figure",
    "parse_range",
    "parse_values",
    "sweep",
    "variants",
    "write",
]
