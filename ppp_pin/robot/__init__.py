"""What the robot is: a loaded URDF (:mod:`.model`), the checks of its file
(:mod:`.urdf_checks`), robot cards (:mod:`.cards`, :mod:`.card_urdf`) and the built-in
robots (:mod:`.catalog`, the one catalogue). ``ppp_pin.robot`` re-exports the model's names."""

from ppp_pin.robot import model
from ppp_pin.robot.model import *  # noqa: F403

__all__ = model.__all__
