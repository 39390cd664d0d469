"""How the binders call a law: its unvalidated kernel if it is one of ppp-pin's laws."""

from __future__ import annotations

from typing import Any


def law_kernel(law: Any) -> Any:
    """The law's unvalidated ``_torque`` if its ``torque`` is a packaged one, else ``torque``.

    For the binders: the simulator's q, q̇, h_e and a trajectory's references are valid
    already. A law class outside ppp_pin that overrides ``torque`` keeps its own.
    """
    kernel = getattr(law, "_torque", None)
    public = getattr(type(law), "torque", None)
    if kernel is not None and getattr(public, "__module__", "").startswith("ppp_pin."):
        return kernel
    return law.torque
