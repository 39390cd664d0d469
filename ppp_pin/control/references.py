"""What a control law is asked to follow at one instant: small immutable reference types.

Each is a named tuple checked when built (finite float vectors of one size): a law's
``torque(state, reference)`` trusts it. A controller that follows a trajectory samples it once
for every sample time of a run (:class:`SampledReference`) and hands the law the reference of
each sample.

- :class:`JointReference`: q_d, q̇_d, q̈_d [m or rad, /s, /s²], (nv,) each (report §6-8).
- :class:`TaskReference`: x_d, ẋ_d, ẍ_d of an end-effector task, (m,) each (§9-13).
- :class:`ForceReference`: the desired force f_d [N], the force loop's position reference x_F
  [m] and, for parallel force/position control, x_d [m], (m,) each (§14-15).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ppp_pin import _validate
from ppp_pin.errors import DimensionError
from ppp_pin.trajectory import Trajectory

__all__ = ["ForceReference", "JointReference", "SampledReference", "TaskReference"]


def _vectors(kind: str, first: str, values: dict[str, Any]) -> list[np.ndarray | None]:
    """``values`` as finite float vectors of the size of ``first`` (None stays None only for
    optional entries the caller fills)."""
    size = np.size(values[first])
    out = []
    for name, value in values.items():
        if value is None:
            out.append(None)
            continue
        array = _validate.vector(f"{kind}.{name}", value, size)
        array = array.copy()
        array.setflags(write=False)
        out.append(array)
    return out


def _with_rates(cls: type, kind: str, values: dict[str, Any]) -> Any:
    """A position reference of ``cls`` from ``values`` = {position, rate, second rate}: the
    vectors checked (:func:`_vectors`), a rate not given zero (read-only)."""
    position, rate, second = _vectors(kind, next(iter(values)), values)
    zero = np.zeros_like(position)
    zero.setflags(write=False)
    return tuple.__new__(
        cls, (position, zero if rate is None else rate, zero if second is None else second)
    )


class _JointFields(NamedTuple):
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


class JointReference(_JointFields):
    """A joint-space reference: q_d [m or rad], q̇_d [m/s or rad/s], q̈_d [m/s² or rad/s²].

    ``JointReference(q_d)`` is a set point (zero rates). Checked when built: finite vectors of
    one size; the arrays are read-only copies.
    """

    __slots__ = ()

    def __new__(cls, q: Any, dq: Any | None = None, ddq: Any | None = None) -> JointReference:
        return _with_rates(cls, "JointReference", {"q": q, "dq": dq, "ddq": ddq})


class _TaskFields(NamedTuple):
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray


class TaskReference(_TaskFields):
    """A task-space reference: x_d, ẋ_d, ẍ_d, (m,) each (m = 3 position [m], m = 6 pose with
    ZYZ angles [rad]). ``TaskReference(x_d)`` is a set point. Checked when built."""

    __slots__ = ()

    def __new__(cls, x: Any, dx: Any | None = None, ddx: Any | None = None) -> TaskReference:
        return _with_rates(cls, "TaskReference", {"x": x, "dx": dx, "ddx": ddx})


class _ForceFields(NamedTuple):
    f: np.ndarray
    x_F: np.ndarray
    x: np.ndarray | None


class ForceReference(_ForceFields):
    """The references of force control (report §14-15), (m,) each: the desired force f_d [N],
    the force loop's output x_F = C_F (f_d − f_e) [m], and x_d [m] for the parallel scheme
    (None for §14). Checked when built."""

    __slots__ = ()

    def __new__(cls, f: Any, x_F: Any, x: Any | None = None) -> ForceReference:
        f, x_F, x = _vectors("ForceReference", "f", {"f": f, "x_F": x_F, "x": x})
        return super().__new__(cls, f, x_F, x)


class _ByTime(dict):  # type: ignore[type-arg]
    """References by sample time; a time that is not a sample time is evaluated on its own."""

    def __init__(self, references: dict[float, Any], trajectory: Trajectory, kind: type) -> None:
        super().__init__(references)
        self.trajectory = trajectory
        self.kind = kind

    def __missing__(self, t: float) -> Any:
        return self.kind(*self.trajectory(t))


class SampledReference:
    """A trajectory sampled at a run's sample times, handing out one reference per sample.

    Built by a controller's ``reset(sample_times)``: :meth:`Trajectory.sample` evaluates the
    trajectory at every time at once; ``at(t)`` gives the reference of one of those times
    (any other time is evaluated on its own). ``table`` holds the sampled (position,
    velocity, acceleration), (N, m) each, for the controller's logged signals. A trajectory
    that is constant over the run (a set point) gives the same reference object at every time.

    Args:
        trajectory: the reference trajectory, ``trajectory(t) -> (position, velocity,
            acceleration)``.
        kind: :class:`JointReference` or :class:`TaskReference`.
        sample_times: the run's sample times [s], (N,).
        size: the dimension the law needs (nv or m): a trajectory of another dimension is
            refused.
    """

    def __init__(
        self, trajectory: Trajectory, kind: type, sample_times: np.ndarray, size: int
    ) -> None:
        dim = getattr(trajectory, "dim", size)
        if dim != size:
            raise DimensionError(
                f"the reference trajectory has {dim} components; the law needs {size}"
            )
        self.trajectory = trajectory
        self.kind = kind
        times = np.ravel(np.asarray(sample_times, dtype=float)).tolist()
        self.table = tuple(np.asarray(v, dtype=float) for v in trajectory.sample(times))
        constant = all(bool((column == column[:1]).all()) for column in self.table)
        if constant and times:
            references = dict.fromkeys(times, kind(*(column[0] for column in self.table)))
        else:
            # Rows of a sampled trajectory are finite and of one size: built as they are
            # (namedtuple's ``_make``), not checked again.
            rows = (kind._make(row) for row in zip(*self.table))  # type: ignore[attr-defined]
            references = dict(zip(times, rows))
        #: ``at(t)``: the reference at time t [s].
        self.at: Callable[[float], Any] = _ByTime(references, trajectory, kind).__getitem__
