"""The ``speedratio-pin`` command line: lamina, track, scenario, view, sweep, campaign.

- :mod:`.main`: the parser and :func:`~.main.main`; :mod:`.commands`: the run commands;
- :mod:`.output`: tables, JSON and files; :mod:`.text`: the help texts; :mod:`.help`: the
  help formatter; :mod:`.checks`: options checked before a run;
- :mod:`.sweep`: the ``sweep`` and ``campaign`` commands (``python -m speedratio_pin.sweep``).

May import: every layer (it is the top one, below the package's façade only).
"""

from .main import main

__all__ = ["main"]
