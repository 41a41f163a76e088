"""``python -m speedratio_pin``: the ``speedratio-pin`` command."""

import sys

from .cli import main

sys.exit(main())
