"""``python -m speedratio_pin.sweep``: the sweep and campaign commands."""

import sys

from ..cli.sweep import main

if __name__ == "__main__":
    sys.exit(main())
