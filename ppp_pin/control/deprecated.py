"""The 0.1 call signatures of the laws, kept for one release (they warn).

``law.torque(q, dq, q_d, ...)`` became ``law.torque(state, reference)`` with a
:class:`~ppp_pin.state.RobotState` and a reference of :mod:`ppp_pin.control.references`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

from ppp_pin.errors import InvalidArgumentError

__all__ = ["old_arguments"]


def old_arguments(
    law: Any,
    names: Sequence[str],
    values: Sequence[Any],
    required: int,
    new: str,
) -> dict[str, Any]:
    """The arguments of a 0.1-style call of ``law.torque`` by name, after a DeprecationWarning.

    Args:
        law: the law called (or the function, for a free function).
        names: the old signature's argument names, in order.
        values: the positional values given.
        required: how many of ``names`` must be given.
        new: the new call, for the message.

    Raises:
        InvalidArgumentError: too few or too many arguments (naming the old signature).
    """
    where = getattr(law, "__qualname__", None) or f"{type(law).__name__}.torque"
    signature = f"{where}({', '.join(names)})"
    if not required <= len(values) <= len(names):
        raise InvalidArgumentError(
            f"{signature} takes {required} to {len(names)} arguments, got {len(values)}; "
            f"the current form is {where}({new})"
        )
    warnings.warn(
        f"{signature} is deprecated since ppp-pin 0.2 and goes in 0.3; call {where}({new})",
        DeprecationWarning,
        stacklevel=3,
    )
    given = dict(zip(names, values))
    return {name: given.get(name) for name in names}
