"""A sweep's variants: the grid's product with the random samples, each variant's
configuration built (and checked) before anything runs; ``--set`` and ``--random`` texts."""

from __future__ import annotations

import itertools
import json
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ppp_pin.errors import ExperimentError, FrameNotFoundError, URDFError
from ppp_pin.jsonable import jsonable

__all__ = ["MAX_VARIANTS", "parse_range", "parse_values", "variants"]

MAX_VARIANTS = 10_000
"""The largest sweep :func:`sweep` accepts unless ``max_variants`` says otherwise."""

def parse_values(text: str) -> list[Any]:
    """The values of ``--set KEY=TEXT``: ``100,200`` is two scalars; values that are lists are
    separated by ``;``: ``[1,2,3];[4,5,6]`` is two 3-vectors and ``[1,2,3]`` one.

    The rule: the values are separated by ``;`` when the text holds a ``;`` or a ``[``, else
    by ``,``. Each value is read as JSON (numbers, lists, ``true``/``false``, ``null``) and,
    when it is not JSON, kept as the string (``integrator=euler,rk4``).

    Raises:
        ExperimentError: an empty value list or an empty value.
    """
    separator = ";" if (";" in text or "[" in text) else ","
    values = []
    for piece in text.split(separator):
        piece = piece.strip()
        if not piece:
            raise ExperimentError(
                f"empty value in {text!r} (values are separated by {separator!r})"
            )
        try:
            values.append(json.loads(piece))
        except json.JSONDecodeError:
            if piece.startswith("["):
                raise ExperimentError(f"{piece!r} in {text!r} is not a JSON list") from None
            values.append(piece)
    return values


def parse_range(text: str, key: str = "random") -> tuple[float, float]:
    """``LOW:HIGH`` of ``--random KEY=LOW:HIGH`` as two finite numbers, low <= high, whose
    difference is finite too (the message names ``key``)."""
    low, sep, high = text.partition(":")
    try:
        bounds = (float(low), float(high))
    except ValueError:
        bounds = None
    if not sep or bounds is None:
        raise ExperimentError(f"a random range is LOW:HIGH (two numbers), got {text!r}")
    return check_range(key, bounds)


def check_range(key: str, bounds: Any) -> tuple[float, float]:
    if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
        raise ExperimentError(f"random range of {key} must be (low, high), got {bounds!r}")
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        message = f"random range of {key} must be two numbers, got {bounds!r}"
        raise ExperimentError(message) from None
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise ExperimentError(
            f"random range of {key} must be finite numbers with low <= high, got {bounds!r}"
        )
    if not math.isfinite(high - low):  # numpy draws low + (high - low) u
        raise ExperimentError(
            f"random range of {key} is too wide: high - low = {high:g} - ({low:g}) overflows "
            f"a float (at most {sys.float_info.max:.4g}); narrow it"
        )
    return low, high


Grid = Mapping[str, Sequence[Any]]
"""``{KEY: [value, ...]}``: the values of each swept key."""

Ranges = Mapping[str, Sequence[float]]
"""``{KEY: (low, high)}``: the range of each randomly drawn key."""


def variants(name: str, grid: Grid | None = None, random: Ranges | None = None,
             samples: int | None = None, seed: int = 0,
             max_variants: int = MAX_VARIANTS) -> list[dict[str, Any]]:
    """Every variant's overrides, each checked with :func:`ppp_pin.experiments.config`.

    Args:
        name: the experiment.
        grid: ``{KEY: [value, ...]}``; the variants are the product of the lists (the last
            key fastest). A value may itself be a list (a vector gain).
        random: ``{KEY: (low, high)}``: ``samples`` uniform draws of each key, combined with
            every grid point (``len(grid product) * samples`` variants).
        samples: the number of random draws (required with ``random``, refused without).
        seed: the seed of ``numpy.random.default_rng``.
        max_variants: the largest number of variants accepted.

    Raises:
        ExperimentError: an unknown experiment or key, a value the configuration refuses
            (naming the variant), an empty value list, a key both in the grid and random, or
            more variants than ``max_variants``.
    """
    return variants_and_configs(name, grid, random, samples, seed, max_variants)[0]


def variants_and_configs(
    name: str, grid: Grid | None, random: Ranges | None, samples: int | None, seed: int,
    max_variants: int,
) -> tuple[list[dict[str, Any]], list[Any]]:
    """:func:`variants` and each variant's configuration."""
    from ppp_pin import experiments

    experiments.get(name)
    grid = {key: jsonable(v) if isinstance(v, np.ndarray) else v for key, v in (grid or {}).items()}
    random = dict(random or {})
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise ExperimentError(
                f"grid values of {key} must be a non-empty list of values, got {values!r}"
            )
    both = sorted(set(grid) & set(random))
    if both:
        raise ExperimentError(f"key(s) {both} are both in the grid and random")
    bounds = {key: check_range(key, value) for key, value in random.items()}
    if random and (not isinstance(samples, int) or isinstance(samples, bool) or samples < 1):
        raise ExperimentError(f"random keys need samples, a whole number >= 1, got {samples!r}")
    if not random and samples is not None:
        raise ExperimentError("samples is given without any random key")
    if isinstance(max_variants, bool) or not isinstance(max_variants, int) or max_variants < 1:
        raise ExperimentError(f"max_variants must be a whole number >= 1, got {max_variants!r}")
    draws = int(samples) if random else 1
    total = math.prod(len(values) for values in grid.values()) * draws
    if total > max_variants:
        sizes = " x ".join([str(len(v)) for v in grid.values()] + ([str(draws)] if random else []))
        raise ExperimentError(
            f"the sweep has {total} variants ({sizes}), more than the limit {max_variants}; "
            "use fewer values or raise max_variants (--max-variants)"
        )
    rng = np.random.default_rng(seed)
    random_draws = {key: rng.uniform(low, high, draws).tolist() for key, (low, high) in
                    bounds.items()}
    out = []
    for point in itertools.product(*grid.values()):
        for k in range(draws):
            overrides = dict(zip(grid, point))
            overrides.update({key: values[k] for key, values in random_draws.items()})
            out.append(overrides)
    return out, _configs(name, out)


def _configs(name: str, overrides: Sequence[dict[str, Any]]) -> list[Any]:
    """Each variant's configuration (:func:`ppp_pin.experiments.config`); a refused one raises
    ExperimentError naming the variant."""
    from ppp_pin import experiments

    configs = []
    for index, values in enumerate(overrides):
        try:
            configs.append(experiments.config(name, **values))
        except (ExperimentError, FrameNotFoundError, URDFError) as exc:  # a robot key's too
            raise ExperimentError(
                f"variant {variant_id(index, len(overrides))} ({_describe(values)}) refused: {exc}"
            ) from exc
    return configs


def variant_id(index: int, total: int) -> str:
    """``v0007``: the variant's index, as many digits as the sweep's largest (at least 4)."""
    return f"v{index:0{max(4, len(str(max(total - 1, 0))))}d}"


def _describe(overrides: Mapping[str, Any]) -> str:
    described = (f"{key}={json.dumps(jsonable(v))}" for key, v in overrides.items())
    return ", ".join(described) or "defaults"


# --- one variant, in a worker ----------------------------------------------------------------
