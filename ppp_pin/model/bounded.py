"""A derivation bounded in time: its stages run in a forked child killed at the deadline.

sympy cannot be interrupted safely within a process, so :class:`Within` runs a generator of
``(stage, {field: value})`` in a child process for at most ``budget`` seconds and collects
the stages finished by then (:func:`ppp_pin.model.symbolic.chain_derivation` uses it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["NO_FORK", "Within", "can_fork", "checked_budget"]

#: What the note of a derivation that could not be bounded says
#: (:func:`ppp_pin.model.symbolic.chain_derivation`).
NO_FORK = "no fork() for the bounded derivation's child process"


def can_fork() -> bool:
    """Whether multiprocessing has the ``fork`` start method the budget's child needs."""
    import multiprocessing

    try:
        multiprocessing.get_context("fork")
    except ValueError:  # Windows, or a platform without fork()
        return False
    return True


def checked_budget(budget: Any) -> float:
    """``budget`` [s] as a float; raises InvalidArgumentError unless a finite number > 0."""
    from ppp_pin.errors import InvalidArgumentError

    if not isinstance(budget, (int, float)) or not budget > 0 or not np.isfinite(budget):
        raise InvalidArgumentError(f"the symbolic budget must be a number of seconds > 0, "
                                   f"got {budget!r}")  # fmt: skip
    return float(budget)


class Within:
    """The generator ``stages`` (of the stages ``names``, in order) run in a forked child for
    at most ``budget`` seconds.

    The child sends each finished stage through a pipe; :meth:`collect` receives them until
    the deadline, :meth:`close` kills and reaps the child, so no process outlives the
    derivation; the child also dies with its parent (:func:`ppp_pin._signals.init_worker`).
    """

    def __init__(self, stages: Any, budget: float, names: Sequence[str]) -> None:
        import multiprocessing
        import os
        import time

        self.budget = checked_budget(budget)
        self.names = tuple(names)
        context = multiprocessing.get_context("fork")
        self.receive, send = context.Pipe(duplex=False)
        self.child = context.Process(
            target=_stage_child, args=(stages, send, os.getpid()), daemon=True
        )
        self.deadline = time.monotonic() + self.budget
        self.child.start()
        send.close()

    def collect(self) -> tuple[dict[str, Any], dict[str, str]]:
        """The stages received by the deadline and, for the others, why they are missing."""
        import time

        derived: dict[str, Any] = {}
        failure = None
        while True:
            remaining = self.deadline - time.monotonic()
            if remaining <= 0 or not self.receive.poll(remaining):
                break
            try:
                name, values = self.receive.recv()
            except EOFError:
                failure = f"stopped: the derivation process ended (exit {self.child.exitcode})"
                break
            if name == "done":
                break
            if name == "error":
                failure = f"failed: {values}"
                break
            derived[name] = values
        self.close()
        budget = self.budget
        reason = failure or f"skipped: beyond the symbolic time budget of {budget:g} s"
        skipped = {stage: reason for stage in self.names if stage not in derived}
        if failure is None and skipped:
            first = next(iter(skipped))
            skipped = {
                stage: (f"{reason} (the {first} stage did not finish in time)"
                        if stage == first else f"skipped: after the {first} stage, which did "
                        f"not finish within the symbolic time budget of {budget:g} s")
                for stage in skipped
            }  # fmt: skip
        return derived, skipped

    def close(self) -> None:
        """Kill and reap the child (again: harmless)."""
        if self.child.pid is not None and self.child.exitcode is None:
            self.child.kill()
        self.child.join()
        self.receive.close()


def _stage_child(stages: Any, send: Any, parent: int) -> None:
    """The child of :class:`_Within`: each stage sent as it ends, then ``("done", None)``."""
    from ppp_pin._signals import init_worker

    init_worker(parent)
    try:
        for name, values in stages:
            send.send((name, values))
        send.send(("done", None))
    except Exception as exc:  # reported by the parent as the reason of the missing stages
        send.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        send.close()


