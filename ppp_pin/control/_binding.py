"""How the binders call a law: its unvalidated kernel if it is one of ppp-pin's laws."""

from __future__ import annotations

from typing import Any


def law_kernel(law: Any, name: str = "torque") -> Any:
    """The law's unvalidated ``_<name>`` (``_torque``) if its ``<name>`` is a packaged one
    (not overridden outside ppp_pin), else its ``<name>``.

    For the binders: the simulator's q, q̇, h_e and a trajectory's references have their
    shapes already (and are finite until a runaway, which the simulator reports). A law class
    outside ppp_pin that overrides ``torque`` (or ``name``) keeps its own.
    """
    kernel = getattr(law, f"_{name}", None)
    public = getattr(type(law), name, None)
    if kernel is not None and getattr(public, "__module__", "").startswith("ppp_pin."):
        return kernel
    return getattr(law, name)


class ReferenceBinding:
    """What a stateless binder of a law to a reference shares (``JointTracking``,
    ``TaskTracking``): the law's kernel (:func:`law_kernel`) and the reference read per sample
    (its shared values, tabulated for the run's sample times by ``prepare``). For frozen
    dataclasses with the fields ``law`` and ``reference``."""

    law: Any
    reference: Any

    def __post_init__(self) -> None:
        object.__setattr__(self, "_law_torque", law_kernel(self.law))
        object.__setattr__(self, "_reference_at", self.reference._shared)

    def reset(self) -> None:
        """No internal state."""

    def prepare(self, t: Any) -> None:
        """Tabulate the reference at the run's sample times ``t`` (``Controller.prepare``)."""
        object.__setattr__(self, "_reference_at", self.reference._tabulated(t))
