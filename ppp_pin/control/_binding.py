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
