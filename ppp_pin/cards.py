"""Robot cards, by their old name: :mod:`ppp_pin.robot.cards` (reading a card) and
:mod:`ppp_pin.robot.card_urdf` (its kinematics, inertias and URDF)."""

from ppp_pin.robot import card_urdf
from ppp_pin.robot import cards as _cards
from ppp_pin.robot.card_urdf import *  # noqa: F403
from ppp_pin.robot.cards import *  # noqa: F403

__all__ = [*_cards.__all__, *card_urdf.__all__]
