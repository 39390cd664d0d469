"""The exception tree of ppp-pin.

Every error is also a builtin exception, so ``except ValueError`` keeps working for callers
who do not know this package, and every message names what was given and what is valid.
"""

from __future__ import annotations

import numpy as np


class PppPinError(Exception):
    """Base class of every error raised by ppp-pin."""


class InvalidArgumentError(PppPinError, ValueError):
    """An argument outside its set of valid values (an unknown task name, a bad branch)."""


class DimensionError(PppPinError, ValueError):
    """An array has the wrong shape."""


class NonFiniteError(PppPinError, ValueError):
    """An input holds NaN or infinity."""


class FrameNotFoundError(PppPinError, KeyError):
    """A frame name that the model does not have."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class URDFError(PppPinError, ValueError):
    """A URDF file that is missing or cannot be parsed."""


class ReachabilityError(PppPinError, ValueError):
    """An inverse-kinematics target outside the workspace or the joint limits."""


class GainError(PppPinError, ValueError):
    """A controller gain that is not a valid (symmetric, non-negative) matrix."""


class SimulationError(PppPinError, RuntimeError):
    """A simulation that cannot go on (divergence, a joint limit under the 'error' policy)."""


class ExperimentError(PppPinError, ValueError):
    """An unknown experiment name or an invalid override."""


class ExperimentFileError(ExperimentError):
    """A Python file of experiments of one's own that cannot be used
    (:func:`ppp_pin.experiments.experiment.load`): the message is one line naming the file and
    the line; ``exit_status`` 2 for a file that is missing or defines none, 1 for one that
    raises."""

    def __init__(self, message: str, exit_status: int) -> None:
        super().__init__(message)
        self.exit_status = exit_status


class ResultFileError(PppPinError, OSError):
    """A result that cannot be written where asked."""


class ViewerError(PppPinError, RuntimeError):
    """The meshcat viewer cannot start (no free loopback port) or cannot draw what it was given."""


class MissingExtraError(PppPinError, ImportError):
    """An optional dependency that is not installed; the message names the extra that has it."""


class OutputTargetError(ResultFileError, InvalidArgumentError):
    """An output path that names something other than a regular file (a folder, a symlink, a
    fifo, a device): ppp-pin replaces only regular files, and writes through nothing."""


class SingularMatrixError(PppPinError, np.linalg.LinAlgError):
    """A law met a singular matrix (J_A at a singular configuration, ...): the message names
    the matrix, q, its smallest singular value and what to change (and, from the simulator,
    the law and the time)."""
