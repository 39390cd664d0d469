"""Importing meshcat without its DeprecationWarning.

meshcat 0.3.2's server module imports ``zmq.eventloop.ioloop``, which pyzmq ≥ 17 deprecates
with a DeprecationWarning on every first import. The viewer imports meshcat only through
:func:`load`, where that one warning is silenced; nothing else is filtered.
"""

from __future__ import annotations

import importlib
import warnings

__all__ = ["load"]


def load() -> None:
    """Import meshcat's client, server and Pinocchio's meshcat viewer (once; cheap after)."""
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning
        )
        for module in ("meshcat.servers.zmqserver", "meshcat.visualizer", "pinocchio.visualize"):
            importlib.import_module(module)
