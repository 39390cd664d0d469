"""ppp-pin: kinematics, dynamics and control of URDF robots on Pinocchio.

Its first robot is the PPP manipulator of an Advanced Control Systems report (University of
Verona); every model and control experiment of that report is reproduced and checked.

Submodules (``kinematics``, ``dynamics``, ``experiments``, ...) load on first use, so that
``import ppp_pin`` stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ppp_pin import _shown
from ppp_pin.errors import (
    DimensionError,
    ExperimentError,
    FrameNotFoundError,
    GainError,
    InvalidArgumentError,
    NonFiniteError,
    PppPinError,
    ReachabilityError,
    ResultFileError,
    SimulationError,
    URDFError,
)
from ppp_pin.robot import Robot, load_robot

__version__ = "0.1.0"

_SUBMODULES = {
    "control",
    "display",
    "dynamics",
    "environment",
    "experiments",
    "kinematics",
    "plotting",
    "sim",
    "symbolic",
    "trajectory",
    "viewer",
}

__all__ = [
    "DimensionError",
    "ExperimentError",
    "FrameNotFoundError",
    "GainError",
    "InvalidArgumentError",
    "NonFiniteError",
    "PppPinError",
    "ReachabilityError",
    "ResultFileError",
    "Robot",
    "SimulationError",
    "Experiment",
    "URDFError",
    "__version__",
    "load_robot",
    *sorted(_SUBMODULES),
]

if TYPE_CHECKING:
    from ppp_pin import dynamics, experiments, kinematics  # noqa: F401


def _result_of(sim: Any) -> Any:
    """A bare simulation shown as the experiments' result of it (``simulate``)."""
    from ppp_pin.experiments.result import result_of

    return result_of(sim)


_shown.show_with(_result_of)


def __getattr__(name: str) -> Any:
    if name == "Experiment":  # your own experiment (ppp_pin.experiments.experiment)
        return importlib.import_module("ppp_pin.experiments.experiment").Experiment
    if name in _SUBMODULES:
        return importlib.import_module(f"ppp_pin.{name}")
    raise AttributeError(f"module 'ppp_pin' has no attribute {name!r}")
