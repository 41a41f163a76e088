"""``python -m speedratio_pin``: the ``speedratio-pin`` command."""

import sys

from .cli.main import main

sys.exit(main())
