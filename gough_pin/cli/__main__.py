"""``python -m gough_pin.cli``: the ``gough-pin`` command (:mod:`gough_pin.entry`)."""

import sys

from gough_pin.entry import main

sys.exit(main())
