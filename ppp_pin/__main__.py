"""``python -m ppp_pin``: the ``ppp-pin`` command."""

import sys

from ppp_pin.cli import main

sys.exit(main())
