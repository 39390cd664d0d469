"""``python -m ppp_pin.cli``: the ``ppp-pin`` command, as ``python -m ppp_pin``."""

import sys

from ppp_pin.cli import main

sys.exit(main())
